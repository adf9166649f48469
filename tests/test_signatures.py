"""The public signatures follow the API rules of issue 17, for every callable in ``rc.__all__``.

- at most three positional parameters (``self``/``cls`` not counted) in every function, class
  constructor and public method;
- the same names for the same things: ``split`` (never ``method``/``weights``/``fmin``/``fmax``/
  ``cond_max`` beside it), ``params``, ``compiled``, ``grid``, ``rate``, ``progress`` (a bool,
  default False), ``integrator`` in ``simulate``; a Mechanism first (``mech``) wherever the
  mechanism matters, and no ``mode=`` after it;
- every entry point that splits forces takes ``split=`` as a keyword.

``KNOWN_PENDING`` lists the names whose branch had not converted them when this test was
written (issue 17 is done by several branches at once); the lead empties it after the merge.
Each entry is ``"qualified name: rule"``, so that a name that starts to pass, or one that
breaks another rule, shows up.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Iterator

import pytest

import rpm_casadi as rc

#: Checks that fail today on names other branches own ("name: rule"); the lead empties this after the merge.
KNOWN_PENDING: set[str] = {
    # api-topp: time_optimal, the motion types
    # api-optimal: optimize, OptimalMotion, OptimalPhase
    "OptimalPhase.__init__: positional",
    # hardening (description/): Parameters, a dataclass of 16 fields with defaults, built by keyword
    "Parameters.__init__: positional",
}

#: Entry points that split forces: they take ``split=`` (keyword-only).
SPLITTERS = ("Mechanism.forces", "Mechanism.distribute", "distribute", "distribute_state", "solve_trajectory",
             "solve_trajectories", "time_optimal", "optimize", "capability", "capability_map", "sweep")
#: Entry points where the mechanism matters: a Mechanism (or a mode name) first, named ``mech``.
MECH_FIRST = ("capability", "capability_map", "dme_indices", "dme_map", "simulate", "optimize")
#: Keywords that a ForceSplit replaces.
SPLIT_KEYWORDS = ("method", "weights", "fmin", "fmax", "cond_max")
#: Names for the same things that the rules spell otherwise: wrong name -> the right one.
SYNONYMS = {"mechanism": "mech", "parameters": "params", "use_compiled": "compiled", "sample_rate": "rate",
            "hz": "rate", "show_progress": "progress", "verbose": "progress", "n_grid": "grid",
            "grid_size": "grid", "force_split": "split"}


def _methods(name: str, cls: type) -> Iterator[tuple[str, Callable]]:
    if "__init__" in vars(cls) or hasattr(cls, "__dataclass_fields__"):
        yield f"{name}.__init__", cls.__init__
    for attr, value in vars(cls).items():
        if not attr.startswith("_") and (isinstance(value, (staticmethod, classmethod)) or inspect.isfunction(value)):
            yield f"{name}.{attr}", getattr(cls, attr)


def public_callables() -> Iterator[tuple[str, Callable]]:
    """(qualified name, callable) for every function, class constructor and public method in rc.__all__."""
    for name in sorted(rc.__all__):
        obj = getattr(rc, name)
        if inspect.isclass(obj) and not issubclass(obj, BaseException):  # the error tree: built by the package
            yield from _methods(name, obj)
        elif inspect.isfunction(obj):
            yield name, obj


def parameters(fn: Callable) -> list[inspect.Parameter]:
    params = list(inspect.signature(fn).parameters.values())
    if params and params[0].name in ("self", "cls"):
        params = params[1:]
    return params


POSITIONAL = (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)


def _kind(ps: list[inspect.Parameter], name: str) -> object:
    return next((p.kind for p in ps if p.name == name), None)


def violations(qualname: str, fn: Callable) -> set[str]:
    """The rules ``fn`` breaks, as ``"qualname: rule"``."""
    ps = parameters(fn)
    names = [p.name for p in ps]
    kw = inspect.Parameter.KEYWORD_ONLY
    after_mech = names[names.index("mech") + 1:] if "mech" in names else []
    rules = {
        "positional": sum(p.kind in POSITIONAL for p in ps) > 3,
        "names": any(n in SYNONYMS for n in names),
        "progress": any(p.name == "progress" and (p.default is not False or p.kind is not kw) for p in ps),
        "split": qualname in SPLITTERS and _kind(ps, "split") is not kw,
        "split keywords": ("split" in names or qualname in SPLITTERS) and any(n in SPLIT_KEYWORDS for n in names),
        "mech first": qualname in MECH_FIRST and names[:1] != ["mech"],
        "no mode after mech": "mode" in after_mech,
        "params keyword": "params" in after_mech and _kind(ps, "params") is not kw,
        "integrator": qualname == "simulate" and ("integrator" not in names or "method" in names),
    }
    return {f"{qualname}: {rule}" for rule, broken in rules.items() if broken}


ALL = list(public_callables())


def test_every_public_name_is_seen():
    seen = {q.split(".")[0] for q, _ in ALL}
    functions = {n for n in rc.__all__ if inspect.isfunction(getattr(rc, n))}
    assert functions <= seen and {"Mechanism", "ForceSplit", "SimulatedMotion", "CapabilityMap"} <= seen


@pytest.mark.parametrize("qualname, fn", ALL, ids=[q for q, _ in ALL])
def test_signature_follows_the_rules(qualname, fn):
    broken = violations(qualname, fn)
    pending = {v for v in KNOWN_PENDING if v.startswith(qualname + ": ")}
    assert broken - pending == set(), f"{inspect.signature(fn)}"
    # A pending entry that now passes must leave KNOWN_PENDING (so the list stays exact).
    assert pending - broken == set(), f"fixed, remove from KNOWN_PENDING: {sorted(pending - broken)}"


def test_known_pending_names_exist():
    names = {q for q, _ in ALL}
    assert {v.split(": ")[0] for v in KNOWN_PENDING} <= names


def test_the_rules_can_fail():
    """The checker sees a breach of each rule (on small functions written to break them)."""
    def five(a, b, c, d, e): ...
    def old_split(mech, q, *, split=None, fmin=None): ...
    def named(mechanism, *, parameters=None): ...
    def loud(mech, *, progress=True): ...
    def mode_after(mech, *, mode=None, params=None): ...
    def simulate(mech, q0, forces, *, method="rk4"): ...

    assert violations("x", five) == {"x: positional"}
    assert violations("x", old_split) == {"x: split keywords"}
    assert violations("x", named) == {"x: names"}
    assert violations("x", loud) == {"x: progress"}
    assert violations("x", mode_after) == {"x: no mode after mech"}
    assert violations("simulate", simulate) == {"simulate: integrator"}
    assert violations("capability", five) >= {"capability: mech first", "capability: split"}
