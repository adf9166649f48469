"""The package's layers import only downwards: every import of every module, those inside functions included.

``LAYERS`` is the order, bottom to top. A module may import its own subpackage and any
lower layer; subpackages in the same layer are peers and do not import each other; the
root ``rpm_casadi/__init__.py`` sits above everything. Every relative import must
resolve to a module or package that exists, and no chain of imports may lead back to
where it started.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import textwrap

ROOT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "rpm_casadi")
PKG = "rpm_casadi"

#: Bottom to top; the subpackages (or top-level modules) of one layer are peers.
LAYERS: list[tuple[str, ...]] = [
    ("_version", "errors", "logs"),
    ("io",),
    ("description",),
    ("trajectories", "drives"),
    ("model",),
    ("distribution",),
    ("codegen",),
    ("backend",),
    ("mechanism",),
    ("simulation", "export"),
    ("analysis", "control", "identification", "topp", "verification"),
    ("force_capability",),
    ("optimal",),
    ("sweep",),
    ("plotting",),
    ("visualization",),
    ("cli",),
    ("__main__",),
]

#: Extra contracts: modules under the key may import only these parts of rpm_casadi (and themselves).
ONLY = {
    # The independent models share nothing with the model under test but its description.
    "rpm_casadi.verification.independent": ("rpm_casadi.errors", "rpm_casadi.io", "rpm_casadi.description"),
}

#: Modules that must import without CasADi.
CASADI_FREE = ("rpm_casadi.errors", "rpm_casadi.logs", "rpm_casadi.io", "rpm_casadi.description",
               "rpm_casadi.trajectories", "rpm_casadi.drives")


def package_sources(root: str = ROOT, pkg: str = PKG) -> dict[str, tuple[str, bool]]:
    """Module name -> (source text, is a package ``__init__``) for every .py file under ``root``."""
    out = {}
    for folder, dirs, files in os.walk(root):
        dirs[:] = [d for d in dirs if d != "__pycache__"]
        rel = os.path.relpath(folder, root)
        parts = [pkg] + ([] if rel == "." else rel.split(os.sep))
        for name in files:
            if name.endswith(".py"):
                is_pkg = name == "__init__.py"
                mod = ".".join(parts if is_pkg else parts + [name[:-3]])
                with open(os.path.join(folder, name), encoding="utf-8") as fh:
                    out[mod] = (fh.read(), is_pkg)
    return out


def _targets(node: ast.AST, package: str) -> list[tuple[str, str | None]] | None:
    """(module, imported name or None) of an import statement, relative names made absolute; None if too many dots."""
    if isinstance(node, ast.Import):
        return [(a.name, None) for a in node.names]
    if not isinstance(node, ast.ImportFrom):
        return []
    target = node.module or ""
    if node.level:
        base = package.split(".")
        if node.level > len(base):
            return None
        base = base[: len(base) - (node.level - 1)]
        target = ".".join(base + ([node.module] if node.module else []))
    return [(target, a.name) for a in node.names]


def imports_of(module: str, source: str, is_pkg: bool, known: set[str]) -> tuple[list[tuple[int, str]], list[str]]:
    """Every rpm_casadi module imported anywhere in ``source`` (line, target), and the imports that do not resolve."""
    package = module if is_pkg else module.rpartition(".")[0]
    found: list[tuple[int, str]] = []
    broken: list[str] = []
    for node in ast.walk(ast.parse(source)):
        targets = _targets(node, package)
        if targets is None:
            broken.append(f"{module}:{node.lineno}: relative import beyond the top of the package")
            continue
        for target, attr in targets:
            if target != PKG and not target.startswith(PKG + "."):
                continue
            if attr is not None and f"{target}.{attr}" in known:
                target = f"{target}.{attr}"  # `from pkg import submodule`
            if target not in known:
                broken.append(f"{module}:{node.lineno}: {target} does not exist")
            elif (node.lineno, target) not in found:
                found.append((node.lineno, target))
    return found, broken


def _part(module: str) -> str:
    """The top-level part of rpm_casadi a module belongs to ('' for the root package)."""
    rest = module[len(PKG) + 1:] if module != PKG else ""
    return rest.split(".")[0]


def violations(sources: dict[str, tuple[str, bool]], layers=LAYERS, only=ONLY) -> list[str]:
    """Every upward or sideways import, broken import, broken contract and import cycle in ``sources``."""
    rank = {part: i for i, layer in enumerate(layers) for part in layer}
    known = set(sources)
    problems, graph = [], {}
    for module, (text, is_pkg) in sorted(sources.items()):
        found, broken = imports_of(module, text, is_pkg, known)
        problems += broken
        graph[module] = {t for _, t in found}
        src = _part(module)
        for line, target in found:
            dst = _part(target)
            if src == "" or dst == src:
                continue
            if dst == "":
                problems.append(f"{module}:{line}: imports the root package {PKG}, the top layer")
            elif src not in rank or dst not in rank:
                problems.append(f"{module}:{line}: {target}: {src if src not in rank else dst!r} is not in LAYERS")
            elif rank[dst] >= rank[src]:
                what = "a peer" if rank[dst] == rank[src] else "a higher layer"
                problems.append(f"{module}:{line}: imports {target}, {what} ({dst} over {src})")
        problems += _contracts(module, found, only)
    problems += _cycles(graph)
    return problems


def _within(module: str, scope: str) -> bool:
    return module == scope or module.startswith(scope + ".")


def _contracts(module: str, found: list[tuple[int, str]], only: dict[str, tuple[str, ...]]) -> list[str]:
    """The imports of ``module`` that break a contract of ``ONLY``."""
    out = []
    for scope, allowed in only.items():
        if _within(module, scope):
            out += [f"{module}:{line}: imports {target}; {scope} may import only {', '.join(allowed)}"
                    for line, target in found if not any(_within(target, a) for a in (scope, *allowed))]
    return out


def _cycles(graph: dict[str, set[str]]) -> list[str]:
    """One message per import cycle found by depth-first search."""
    state, stack, out = {}, [], []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                out.append("import cycle: " + " -> ".join(stack[stack.index(nxt):] + [nxt]))
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node)
    return out


def test_every_import_goes_down():
    sources = package_sources()
    assert len(sources) > 50 and f"{PKG}.mechanism.mechanism" in sources
    parts = {_part(m) for m in sources} - {""}
    assert parts == {p for layer in LAYERS for p in layer}, "LAYERS must name every part of the package"
    assert violations(sources) == []


def _fake(**modules: str) -> dict[str, tuple[str, bool]]:
    """A small synthetic package: dotted names below rpm_casadi -> source; names ending in __init__ are packages."""
    out = {PKG: ("", True)}
    for name, text in modules.items():
        name = name.replace("__", ".")
        is_pkg = name.endswith(".init")
        mod = f"{PKG}.{name[:-5] if is_pkg else name}"
        out[mod] = (textwrap.dedent(text), is_pkg)
    return out


def test_the_check_catches_what_it_should():
    base = dict(model__init="", model__graphs="x = 1\n", mechanism__init="", mechanism__api="y = 2\n",
                errors="", description__init="", verification__init="", verification__independent__init="",
                verification__independent__bodies="")
    assert violations(_fake(**base)) == []
    # An upward import, even inside a function.
    bad = violations(_fake(**dict(base, model__graphs="def f():\n    from ..mechanism.api import y\n")))
    assert len(bad) == 1 and "higher layer" in bad[0] and "rpm_casadi.model.graphs:2" in bad[0]
    # A sideways import between peers of one layer.
    bad = violations(_fake(**dict(base, analysis="import rpm_casadi.verification\n")))
    assert any("a peer" in p for p in bad)
    # A relative import that does not resolve (one dot too few: rpm_casadi.model.mechanism does not exist).
    bad = violations(_fake(**dict(base, model__graphs="from .mechanism import api\n")))
    assert len(bad) == 1 and "does not exist" in bad[0]
    # The contract of the independent models.
    bad = violations(_fake(**dict(base, verification__independent__bodies="from ...model import graphs\n")))
    assert len(bad) == 1 and "may import only" in bad[0]
    # A cycle inside one subpackage.
    cyclic = dict(base, mechanism__api="from . import other\n", mechanism__other="from .api import y\n")
    bad = violations(_fake(**cyclic))
    assert len(bad) == 1 and bad[0].startswith("import cycle")


_BLOCK_CASADI = """
import sys

class Block:
    def find_spec(self, name, path=None, target=None):
        if name == "casadi" or name.startswith("casadi."):
            raise ImportError("casadi is blocked in this test")
        return None

sys.meta_path.insert(0, Block())
import importlib
for name in {names!r}:
    importlib.import_module(name)
from rpm_casadi.trajectories import paper_scenario
traj = paper_scenario(1.0)[1].sample(100.0)
assert traj.q.shape == (101, 3)
assert "casadi" not in sys.modules
print("ok")
"""


def test_lower_layers_import_without_casadi():
    code = _BLOCK_CASADI.format(names=CASADI_FREE)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, PYTHONPATH=os.path.dirname(ROOT)))
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def test_the_blocker_does_block():
    code = _BLOCK_CASADI.format(names=("rpm_casadi.model",))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, PYTHONPATH=os.path.dirname(ROOT)))
    assert r.returncode != 0 and "casadi is blocked" in r.stderr
