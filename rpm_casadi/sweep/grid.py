"""What a sweep varies: axes over parameter keys, the full grid or a Latin hypercube of designs.

An axis names a key of the parameters file and its values:

- ``a=0.08:0.10:5``: ``lo:hi:n``, n values from lo to hi (both included);
- ``a=0.08,0.09,0.1``: a list;
- ``m_links=0.2:0.3:3``: a vector-valued key without an index sets every element to the value;
- ``m_links[2]=0.2:0.3:3``: one element (1-based, as the limbs); ``I_platform[1,1]=...`` one
  entry of a tensor (a tensor key needs its indices).

Values are SI numbers; a string value may carry a unit if a ``quantity`` reader is given
(the command line reads ``80mm:100mm:5`` so). The keys are read from
:class:`~rpm_casadi.description.Parameters` (``dataclasses.fields``), never listed here.

A design is one value per axis, in axis order. The **full grid** is every combination
(the last axis varying fastest); ``samples=N`` draws a **Latin hypercube** instead
(:class:`scipy.stats.qmc.LatinHypercube`, seeded): each axis's range is cut in N
strata and every stratum is used once (a list axis picks its values by stratum).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..description import parameters as _parameters_module
from ..description.parameters import DEFAULT_PARAMETERS, Parameters
from ..errors import InputError, ParameterError

__all__ = ["Axis", "designs", "parameter_keys", "parse_axis", "parse_vary", "apply_design", "explicit_values"]

#: Largest number of designs a sweep accepts (a guard against a typo such as 1:2:100000).
MAX_DESIGNS = 1_000_000

_KEY = re.compile(r"^\s*([A-Za-z_]\w*)\s*(?:\[\s*(\d+)\s*(?:,\s*(\d+)\s*)?\])?\s*$")

Quantity = Callable[[str, str, str], float]


def parameter_keys() -> dict[str, Any]:
    """Every key of the parameters file with its default value (fields of :class:`Parameters`, in order)."""
    return {f.name: getattr(DEFAULT_PARAMETERS, f.name) for f in dataclasses.fields(Parameters)}


def _unit(field: str) -> str:
    return getattr(_parameters_module, "_FIELDS", {}).get(field, ("", ""))[0]


def _number(text: str, unit: str, name: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{name}: cannot read {text!r} as a number (SI units, {unit or 'no unit'})") from None
    return v


@dataclass(frozen=True)
class Axis:
    """One varied key.

    Attributes
    ----------
    name : str            the column name (the key as given: ``a``, ``m_links``, ``m_links[2]``)
    field : str           the :class:`Parameters` field
    element : tuple|None  0-based element indices; None sets every element of a vector
    values : tuple        the grid values (SI)
    span : (lo, hi)|None  the range of a ``lo:hi:n`` axis (for a Latin hypercube); None for a list
    unit : str
    """

    name: str
    field: str
    element: tuple | None
    values: tuple
    span: tuple | None
    unit: str


def _resolve_key(key: str) -> tuple[str, str, tuple | None]:
    m = _KEY.match(key)
    keys = parameter_keys()
    if not m:
        raise InputError(f"--vary: cannot read the key {key!r}; write KEY=VALUES, e.g. a=0.08:0.10:5 or "
                         "m_links[2]=0.2,0.3")
    field, i, j = m.group(1), m.group(2), m.group(3)
    if field not in keys:
        raise InputError(f"--vary: unknown key {field!r}; valid keys are {', '.join(keys)}")
    default = keys[field]
    depth = 0 if not isinstance(default, tuple) else (2 if isinstance(default[0], tuple) else 1)
    if default is None or (depth == 0 and not isinstance(default, (int, float))):
        raise InputError(f"--vary: {field} is not a number and cannot be swept")
    idx = tuple(int(x) - 1 for x in (i, j) if x is not None)
    element: tuple | None
    if not idx:
        if depth == 2:
            raise InputError(f"--vary: {field} is a 3x3 tensor; vary one entry, e.g. {field}[1,1]=...")
        name = field
        element = None if depth == 1 else ()
    else:
        if len(idx) != depth:
            raise InputError(f"--vary: {field} takes {depth} index(es), got {key!r}")
        shape = (len(default),) if depth == 1 else (len(default), len(default[0]))
        if any(not 0 <= k < n for k, n in zip(idx, shape, strict=True)):
            raise InputError(f"--vary: index out of range in {key!r} (indices are 1-based, up to "
                             f"{'x'.join(map(str, shape))})")
        name = f"{field}[{','.join(str(k + 1) for k in idx)}]"
        element = idx
    return name, field, element


def _range(text: str, read: Quantity, unit: str, name: str) -> tuple[list[float], tuple[float, float]]:
    """The values of ``lo:hi:n`` and (lo, hi)."""
    parts = text.split(":")
    if len(parts) != 3:
        raise InputError(f"--vary {name}: a range is lo:hi:n, got {text!r}")
    lo, hi = (read(p.strip(), unit, name) for p in parts[:2])
    try:
        n = int(parts[2])
    except ValueError:
        raise InputError(f"--vary {name}: n in lo:hi:n must be a whole number, got {parts[2]!r}") from None
    if n < 1 or (n == 1 and lo != hi):
        raise InputError(f"--vary {name}: n in lo:hi:n must be at least 2 (1 only if lo = hi), got {n}")
    if n > MAX_DESIGNS:  # before the values are made
        raise InputError(f"--vary {name}: n in lo:hi:n is {n}, more than the {MAX_DESIGNS} designs a sweep accepts")
    if not lo <= hi:
        raise InputError(f"--vary {name}: lo must not exceed hi in lo:hi:n, got {text!r}")
    return [float(v) for v in np.linspace(lo, hi, n)], (lo, hi)


def parse_axis(key: str, values: Any, quantity: Quantity | None = None) -> Axis:
    """An axis from a key and its values: a string ``lo:hi:n`` or ``v1,v2,...``, a sequence of numbers,
    or a (lo, hi, n) tuple given as the string form."""
    name, field, element = _resolve_key(key)
    unit = _unit(field)
    read = quantity or _number
    span = None
    if isinstance(values, str):
        text = values.strip()
        if ":" in text:
            vals, span = _range(text, read, unit, name)
        else:
            vals = [read(p.strip(), unit, name) for p in text.split(",") if p.strip()]
    else:
        try:
            vals = [float(v) for v in np.atleast_1d(np.asarray(values, dtype=float))]
        except (TypeError, ValueError):
            raise InputError(f"--vary {name}: values must be numbers, got {values!r}") from None
    if not vals:
        raise InputError(f"--vary {name}: no values given")
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"--vary {name}: values must be finite, got {vals}")
    if len(set(vals)) != len(vals):
        raise InputError(f"--vary {name}: a value is listed twice in {vals}")
    return Axis(name=name, field=field, element=element, values=tuple(vals), span=span, unit=unit)


def parse_vary(vary: Mapping[str, Any] | list, quantity: Quantity | None = None) -> list[Axis]:
    """Axes from ``{key: values}`` or a list of ``"key=values"`` strings; no field element twice."""
    items: list[tuple[str, Any]] = []
    if isinstance(vary, Mapping):
        items = list(vary.items())
    else:
        for text in vary:
            if "=" not in text:
                raise InputError(f"--vary: expected KEY=VALUES (e.g. a=0.08:0.10:5), got {text!r}")
            k, v = text.split("=", 1)
            items.append((k, v))
    if not items:
        raise InputError("vary: name at least one parameter to sweep, e.g. a=0.08:0.10:5")
    axes = [parse_axis(k, v, quantity) for k, v in items]
    seen: dict[tuple, str] = {}
    for ax in axes:
        for el in _touched(ax):
            if (ax.field, el) in seen:
                raise InputError(f"--vary: {ax.name} and {seen[(ax.field, el)]} both set {ax.field}")
            seen[(ax.field, el)] = ax.name
    return axes


def _touched(ax: Axis) -> list[tuple]:
    if ax.element is not None:
        return [ax.element]
    return [(i,) for i in range(len(parameter_keys()[ax.field]))]


def designs(axes: list[Axis], samples: int | None = None, seed: int = 0) -> np.ndarray:
    """The designs, shape (N, len(axes)) [SI]: the full grid, or ``samples`` Latin-hypercube points."""
    if samples is None:
        n = math.prod(len(ax.values) for ax in axes)  # a Python int: no overflow however many axes
        if n > MAX_DESIGNS:
            raise InputError(f"the grid has {n} designs, more than {MAX_DESIGNS}; use fewer values or --samples")
        return np.array(list(itertools.product(*(ax.values for ax in axes))), dtype=float).reshape(n, len(axes))
    if not (isinstance(samples, (int, np.integer)) and 1 <= samples <= MAX_DESIGNS):
        raise InputError(f"samples must be a whole number from 1 to {MAX_DESIGNS}, got {samples!r}")
    from scipy.stats import qmc

    u = qmc.LatinHypercube(d=len(axes), seed=seed).random(int(samples))
    cols = []
    for k, ax in enumerate(axes):
        if ax.span is not None:
            lo, hi = ax.span
            cols.append(lo + u[:, k] * (hi - lo))
        else:
            idx = np.minimum((u[:, k] * len(ax.values)).astype(int), len(ax.values) - 1)
            cols.append(np.asarray(ax.values)[idx])
    return np.column_stack(cols)


def explicit_values(base: Parameters | Mapping[str, Any] | None) -> dict[str, Any]:
    """The keys a design inherits from ``base``; keys left out are derived again for each design.

    A mapping (a parameters file's keys) is taken as it is. For a :class:`Parameters`,
    a field is left out when omitting it gives the same value (a default, or an inertia
    derived from masses and lengths), so that e.g. the disc inertia follows a varied ``a``.
    """
    if base is None:
        return {}
    if isinstance(base, Mapping):
        Parameters.from_dict(base)  # bad keys fail here, naming the key
        return dict(base)
    if not isinstance(base, Parameters):
        raise InputError(f"base must be Parameters or a mapping of parameter keys, got {type(base).__name__}")
    full = base.to_dict()
    out = dict(full)
    for key in list(full):
        trial = {k: v for k, v in out.items() if k != key}
        if Parameters.from_dict(trial).to_dict()[key] == full[key]:
            out = trial
    return out


def apply_design(base: Mapping[str, Any], axes: list[Axis], values: Iterable[float]) -> Parameters:
    """The :class:`Parameters` of one design: ``base`` (see :func:`explicit_values`) with the axes' values.

    Raises :class:`ParameterError` for an invalid combination (the design's row then says so).
    """
    data = dict(base)
    keys = parameter_keys()
    for ax, v in zip(axes, values, strict=True):
        current = data.get(ax.field, keys[ax.field])
        if ax.element is None:
            data[ax.field] = [float(v)] * len(current)
        elif ax.element == ():
            data[ax.field] = float(v)
        else:
            arr = np.array(current, dtype=float)
            arr[ax.element] = float(v)
            data[ax.field] = arr.tolist()
    try:
        return Parameters.from_dict(data)
    except ParameterError:
        raise
    except (TypeError, ValueError) as exc:
        raise ParameterError("<design>", str(exc)) from exc
