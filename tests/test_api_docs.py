"""docs/api.md is the reference of the public API and cannot drift from the code.

The rule the doc follows: a name is *documented* by an **entry**, a heading or a bullet whose
text starts with a code span naming it, ``rc.name`` or ``rc.name(<parameters>)`` or
``rc.name(<parameters>) -> <return annotation>`` (also ``rc.Class.method(...)`` and
``rpm_casadi.sub.name(...)`` for names of a subpackage).

- (a) every name in ``rc.__all__`` has an entry; every callable one (functions and classes, but
  not the exceptions without a signature of their own nor the protocol ``MotionLike``) has an
  entry with its parameter list;
- (b) every parameter list written in an entry matches ``inspect.signature`` of what it names:
  parameter names, order and kind (``/``, ``*``, ``*args``, ``**kwargs``); a default where the
  code has one and none where it has none, equal to the code's when written as a literal (``...``
  abbreviates a long default); an annotation or a return annotation, where written, equal to the
  code's; ``self`` of a method is not written;
- (c) the python blocks of docs/api.md run: tests/test_readme.py runs every block of docs/*.md,
  so this file only checks that api.md is among them and has examples.

The checks are functions of the text, so the tests below also feed them doctored copies of the
doc and see them fail.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pathlib
import re
from typing import Any

import pytest

import rpm_casadi as rc

ROOT = pathlib.Path(__file__).resolve().parents[1]
API = ROOT / "docs" / "api.md"

#: A heading or a bullet that starts with a code span: the entry's code span.
_ENTRY = re.compile(r"^(?:#{2,6}[ \t]+|[ \t]*[-*][ \t]+)`([^`\n]+)`", re.M)
_FENCE = re.compile(r"^```.*?^```[ \t]*$", re.S | re.M)


class Entry:
    """One entry: the dotted name, its parameter list (None if not written) and its return text."""

    def __init__(self, line: int, name: str, params: str | None, returns: str | None) -> None:
        self.line, self.name, self.params, self.returns = line, name, params, returns

    def __repr__(self) -> str:
        return f"api.md:{self.line}: {self.name}"


def _closing(text: str) -> int:
    """The index of the bracket that closes the one ``text`` starts with (or its length)."""
    depth = 0
    for k, ch in enumerate(text):
        depth += ch in "([{"
        depth -= ch in ")]}"
        if depth == 0:
            return k
    return len(text)


def entries(text: str) -> list[Entry]:
    """The entries of a doc, outside its fenced code blocks."""
    text = _FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), text)
    found = []
    for m in _ENTRY.finditer(text):
        span = m.group(1).strip()
        head = re.match(r"(?:rc|rpm_casadi)(?:\.\w+)+", span)
        if not head:
            continue
        line = text.count("\n", 0, m.start()) + 1
        name, rest = head.group(0), span[head.end():]
        params = returns = None
        if rest.startswith("("):
            k = _closing(rest)
            params, rest = rest[1:k], rest[k + 1:]
        rest = rest.strip()
        if rest.startswith("->"):
            returns = rest[2:].strip()
        elif rest:
            continue                      # `rc.x.y == 3`, an expression: not an entry
        found.append(Entry(line, name, params, returns))
    return found


def resolve(name: str) -> tuple[Any, bool]:
    """The object a dotted name gives, and whether it is a method whose ``self`` the doc omits."""
    parts = name.split(".")
    if parts[0] == "rc":
        obj: Any = rc
        rest = parts[1:]
    else:                   # rpm_casadi.<module>...<name>: the longest module prefix, then attributes
        for k in range(len(parts) - 1, 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:k]))
            except ImportError:
                continue
            rest = parts[k:]
            break
    owner = None
    for part in rest:
        owner, obj = obj, getattr(obj, part)
    bound = inspect.isclass(owner) and inspect.isfunction(inspect.getattr_static(owner, parts[-1]))
    return obj, bound


def _norm(annotation: str) -> str:
    return ast.unparse(ast.parse(annotation, mode="eval"))


def _default_matches(doc: ast.expr, actual: Any) -> bool:
    if isinstance(doc, ast.Constant) and doc.value is Ellipsis:
        return True
    try:
        value = ast.literal_eval(doc)
    except ValueError:
        return False
    return bool(type(value) is type(actual) and value == actual) or (
        isinstance(value, float | int) and isinstance(actual, float | int) and value == actual
        and not isinstance(actual, bool))


def _doc_parameters(a: ast.arguments) -> list[tuple[str, Any, ast.arg, ast.expr | None]]:
    """(name, kind, arg, default or None) of each parameter of a parsed parameter list."""
    P = inspect.Parameter
    doc: list[tuple[str, Any, ast.arg, ast.expr | None]] = []
    positional = a.posonlyargs + a.args
    pos_defaults = [None] * (len(positional) - len(a.defaults)) + list(a.defaults)
    for k, arg in enumerate(positional):
        kind = P.POSITIONAL_ONLY if k < len(a.posonlyargs) else P.POSITIONAL_OR_KEYWORD
        doc.append((arg.arg, kind, arg, pos_defaults[k]))
    if a.vararg:
        doc.append((a.vararg.arg, P.VAR_POSITIONAL, a.vararg, None))
    for arg, default in zip(a.kwonlyargs, a.kw_defaults, strict=True):
        doc.append((arg.arg, P.KEYWORD_ONLY, arg, default))
    if a.kwarg:
        doc.append((a.kwarg.arg, P.VAR_KEYWORD, a.kwarg, None))
    return doc


def _parameter_problems(where: str, doc: list[tuple[str, Any, ast.arg, ast.expr | None]],
                        actual: list[inspect.Parameter]) -> list[str]:
    """Defaults and annotations of parameters whose names and kinds already match."""
    problems = []
    for (name, _, arg, default), p in zip(doc, actual, strict=True):
        if (default is None) != (p.default is p.empty):
            problems.append(f"{where}: {name} is {'optional' if default is not None else 'required'} in the doc, "
                            f"not in the code (default {p.default!r})")
        elif default is not None and not _default_matches(default, p.default):
            problems.append(f"{where}: {name}={ast.unparse(default)} but the code's default is {p.default!r}")
        if arg.annotation is not None and p.annotation is not p.empty:
            if ast.unparse(arg.annotation) != _norm(str(p.annotation)):
                problems.append(f"{where}: {name}: {ast.unparse(arg.annotation)} but the code says {p.annotation}")
    return problems


def signature_problems(entry: Entry) -> list[str]:
    """Where the entry's parameter list and return differ from the code's signature."""
    where = f"{entry!r}"
    try:
        obj, bound = resolve(entry.name)
    except AttributeError as exc:
        return [f"{where}: no such name ({exc})"]
    if entry.params is None:
        return []
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return [f"{where}: written with parameters, but the code has no signature"]
    actual = list(sig.parameters.values())[1 if bound else 0:]
    try:
        fn = ast.parse(f"def _({entry.params}): pass").body[0]
    except SyntaxError as exc:
        return [f"{where}: the parameter list does not parse ({exc.msg})"]
    assert isinstance(fn, ast.FunctionDef)
    doc = _doc_parameters(fn.args)
    doc_view = [(n, k.description) for n, k, _, _ in doc]
    code_view = [(p.name, p.kind.description) for p in actual]
    if doc_view != code_view:
        pairs = enumerate(zip(doc_view, code_view, strict=False))
        k = next((k for k, (d, c) in pairs if d != c), min(len(doc_view), len(code_view)))
        said = " ".join(doc_view[k]) if k < len(doc_view) else "nothing"
        is_ = " ".join(code_view[k]) if k < len(code_view) else "nothing"
        return [f"{where}: parameter {k + 1} is {said} in the doc but {is_} in the code "
                f"(parameters: doc {[n for n, _ in doc_view]}, code {[n for n, _ in code_view]})"]
    problems = _parameter_problems(where, doc, actual)
    if entry.returns is not None:
        code = sig.return_annotation
        if code is sig.empty or _norm(entry.returns) != _norm(str(code)):
            problems.append(f"{where}: returns {entry.returns} but the code's annotation is {code}")
    return problems


def _needs_parameters(obj: Any) -> bool:
    if not callable(obj) or obj is rc.MotionLike:
        return False
    try:
        inspect.signature(obj)
    except (TypeError, ValueError):
        return False
    return not (inspect.isclass(obj) and issubclass(obj, BaseException))


def coverage_problems(text: str) -> list[str]:
    """The names of ``rc.__all__`` without an entry, or callable ones without a parameter list."""
    found = entries(text)
    named = {e.name for e in found}
    with_params = {e.name for e in found if e.params is not None}
    problems = []
    for name in rc.__all__:
        if f"rc.{name}" not in named:
            problems.append(f"rc.{name} has no entry in docs/api.md")
        elif _needs_parameters(getattr(rc, name)) and f"rc.{name}" not in with_params:
            problems.append(f"rc.{name} is documented without its parameters")
    for name in sorted(named):
        top = name.split(".")
        if top[0] == "rc" and top[1] not in rc.__all__:
            problems.append(f"{name}: {top[1]} is not in rc.__all__")
    return problems


def all_problems(text: str) -> list[str]:
    return coverage_problems(text) + [p for e in entries(text) for p in signature_problems(e)]


# -- the doc as it is -------------------------------------------------------------------------

def test_every_public_name_is_documented():
    problems = coverage_problems(API.read_text())
    assert not problems, "\n".join(problems)


def test_every_documented_signature_is_the_codes():
    found = entries(API.read_text())
    assert len([e for e in found if e.params is not None]) >= len(rc.__all__) // 2
    problems = [p for e in found for p in signature_problems(e)]
    assert not problems, "\n".join(problems)


def test_the_api_examples_run_in_test_readme():
    from test_readme import DOCS, code_blocks

    assert API in DOCS
    assert len(code_blocks(API, ("python",))) >= 10


# -- the checks can fail: doctored copies of the doc ------------------------------------------

def _doctored(old: str, new: str) -> str:
    text = API.read_text()
    assert old in text, old
    return text.replace(old, new, 1)


def test_a_missing_name_is_found():
    text = "\n".join(line for line in API.read_text().splitlines() if "`rc.get_mode(" not in line)
    assert "rc.get_mode has no entry in docs/api.md" in coverage_problems(text)


def test_a_name_without_parameters_is_found():
    text = _doctored("`rc.load_parameters(path) -> Parameters`", "`rc.load_parameters`")
    assert "rc.load_parameters is documented without its parameters" in coverage_problems(text)


@pytest.mark.parametrize(("old", "new", "says"), [
    # a renamed parameter
    ("`rc.distribute(J, tau, *, split=None, compiled=None)", "`rc.distribute(J, tau, *, method=None, compiled=None)",
     "parameter 3 is method keyword-only in the doc but split keyword-only"),
    # a keyword-only parameter written as positional
    ("`rc.capability(mech, q, *, split,", "`rc.capability(mech, q, split, *,",
     "parameter 3 is split positional or keyword in the doc but split keyword-only"),
    # two parameters swapped
    ("`rc.paper_motion(mode, duration=5.0, t0=0.0)", "`rc.paper_motion(mode, t0=0.0, duration=5.0)",
     "parameter 2 is t0"),
    # a wrong default
    ("`rc.paper_scenario(duration=5.0)", "`rc.paper_scenario(duration=1.0)", "default"),
    # a required parameter written with a default
    ("`rc.min_duration(build, *, split,", "`rc.min_duration(build, *, split=None,", "optional in the doc"),
    # a wrong return annotation
    ("`rc.to_mjcf(mech, *, params=None, settings=None) -> str`",
     "`rc.to_mjcf(mech, *, params=None, settings=None) -> bytes`", "returns"),
    # a method with a stale keyword
    ("`rc.Mechanism.forces(q, qd, qdd, *, split=None)", "`rc.Mechanism.forces(q, qd, qdd, weights=None)",
     "parameter 4 is weights"),
    # a wrong annotation, where one is written
    ("`rc.get_mode(mode) -> Mode`", "`rc.get_mode(mode: str) -> Mode`", "mode: str but the code says str | Mode"),
    # a name that does not exist
    ("`rc.get_mode(mode) -> Mode`", "`rc.get_mode(mode) -> Mode`\n- `rc.get_modes(mode)`", "get_modes"),
])
def test_a_drifted_signature_is_found(old, new, says):
    problems = all_problems(_doctored(old, new))
    assert any(says in p for p in problems), problems


def test_the_entry_rule():
    text = ("## `rc.a(x, *, y=1) -> int`\n- `rc.b`: text\n  - `rc.c.d(q)`\n"
            "text `rc.e(z)` in prose\n```python\n- `rc.f(1)`\n```\n- `rc.g == 3`\n")
    got = [(e.name, e.params, e.returns) for e in entries(text)]
    assert got == [("rc.a", "x, *, y=1", "int"), ("rc.b", None, None), ("rc.c.d", "q", None)]
