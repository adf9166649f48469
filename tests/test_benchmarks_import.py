"""The benchmark scripts name only what the package has: every ``from rpm_casadi... import X`` in them
(those inside functions included) resolves, so a rename in the package cannot leave a benchmark broken
until someone runs it. (The benchmarks themselves are run by hand; speed is not asserted in tests.)"""

from __future__ import annotations

import ast
import importlib
import pathlib

import pytest

BENCH = pathlib.Path(__file__).resolve().parent.parent / "benchmarks"
SCRIPTS = sorted(BENCH.glob("*.py"))


def _imports(path: pathlib.Path) -> list[tuple[str, str]]:
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "rpm_casadi":
            out += [(node.module, a.name) for a in node.names]
        elif isinstance(node, ast.Import):
            out += [(a.name, "") for a in node.names if a.name.split(".")[0] == "rpm_casadi"]
    return out


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.name for p in SCRIPTS])
def test_benchmark_imports_resolve(script):
    missing = []
    for module, name in _imports(script):
        mod = importlib.import_module(module)
        if name and not hasattr(mod, name):
            try:
                importlib.import_module(f"{module}.{name}")
            except ImportError:
                missing.append(f"{module}.{name}")
    assert not missing, f"{script.name} imports names the package does not have: {missing}"


def test_the_check_can_fail(tmp_path):
    bad = tmp_path / "bench_bad.py"
    bad.write_text("def run():\n    from rpm_casadi.model.batch import NoSuchName\n", encoding="utf-8")
    with pytest.raises(AssertionError, match="NoSuchName"):
        test_benchmark_imports_resolve(bad)
