"""No typing or lint debt hidden in pyproject.toml: no override that switches a check off for a package module.

Third-party modules may have ``ignore_missing_imports``; a package module (``rpm_casadi``
or ``rpm_casadi.*``) may have no mypy override with ``disallow_untyped_defs = false``,
``disallow_incomplete_defs = false``, ``check_untyped_defs = false``, ``ignore_errors`` or
``disable_error_code``, and no package file a ruff ``per-file-ignores`` entry. The test names
every offender.
"""

import os
import sys

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: mypy settings that, in an override, switch a check off.
_LOOSENING = {"disallow_untyped_defs": False, "disallow_incomplete_defs": False, "check_untyped_defs": False,
              "ignore_errors": True}


def _is_package_module(pattern: str) -> bool:
    return pattern == "rpm_casadi" or pattern.startswith("rpm_casadi.")


def offenders(config: dict) -> list[str]:
    """Every mypy override and ruff per-file ignore of ``config`` (a parsed pyproject.toml) for the package."""
    out = []
    for ov in config.get("tool", {}).get("mypy", {}).get("overrides", []):
        modules = ov.get("module", [])
        modules = [modules] if isinstance(modules, str) else modules
        ours = [m for m in modules if _is_package_module(m)]
        if not ours:
            continue
        loosened = [f"{k} = {str(v).lower()}" for k, v in _LOOSENING.items() if ov.get(k) == v]
        if ov.get("disable_error_code"):
            loosened.append(f"disable_error_code = {ov['disable_error_code']}")
        out += [f"mypy override for {m}: {', '.join(loosened)}" for m in ours if loosened]
    ignores = config.get("tool", {}).get("ruff", {}).get("lint", {}).get("per-file-ignores", {})
    out += [f"ruff per-file-ignores for {path}: {codes}" for path, codes in ignores.items()
            if path.replace("\\", "/").lstrip("./").startswith("rpm_casadi")]
    return out


def test_no_override_hides_debt_in_the_package():
    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as fh:
        config = tomllib.load(fh)
    found = offenders(config)
    assert found == [], "pyproject.toml switches checks off for package modules:\n  " + "\n  ".join(found)


def test_the_check_finds_what_it_should():
    config = tomllib.loads('''
[[tool.mypy.overrides]]
module = ["scipy.*", "tomli"]
ignore_missing_imports = true

[[tool.mypy.overrides]]
module = ["rpm_casadi.a", "numpy"]
disallow_untyped_defs = false

[[tool.mypy.overrides]]
module = "rpm_casadi.b.*"
disable_error_code = ["attr-defined"]

[[tool.mypy.overrides]]
module = ["rpm_casadi.c"]
ignore_missing_imports = true

[tool.ruff.lint.per-file-ignores]
"rpm_casadi/x.py" = ["B905"]
"tests/test_x.py" = ["E501"]
''')
    assert offenders(config) == [
        "mypy override for rpm_casadi.a: disallow_untyped_defs = false",
        "mypy override for rpm_casadi.b.*: disable_error_code = ['attr-defined']",
        "ruff per-file-ignores for rpm_casadi/x.py: ['B905']",
    ]
