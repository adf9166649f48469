"""Unit-aware parsing at the command-line edge: ``250mm``, ``10deg``, bare numbers are SI.

Plain Python at import (the top-level parser and its ``--help`` use :func:`bare_length_hint`):
the checks that need numpy (:func:`parse_weights`, :func:`parse_range`) import it when called.
"""

from __future__ import annotations

import math
import re
from typing import TYPE_CHECKING

from ..errors import InputError

if TYPE_CHECKING:
    from ..description.modes import Mode

__all__ = ["bare_length_hint", "is_bare_number", "parse_quantity", "parse_pose", "parse_floats", "parse_range",
           "parse_weights"]

_LENGTH = {"m": 1.0, "mm": 1e-3, "cm": 1e-2}
_ANGLE = {"rad": 1.0, "deg": math.pi / 180}
_MASS = {"kg": 1.0, "g": 1e-3}
_KINDS = {"m": (_LENGTH, "length"), "rad": (_ANGLE, "angle"), "kg": (_MASS, "mass")}
_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_RE = re.compile(rf"^\s*({_NUM})\s*([a-zA-Z]*)\s*$")
_BARE = re.compile(rf"^\s*({_NUM})\s*$")
#: What the plain-number options are in, for their messages.
_UNITS_OF = {"--fmin": "N for f1-f3, N m for f4", "--fmax": "N for f1-f3, N m for f4",
             "--weights": "the diagonal of W, positive"}


def parse_quantity(text: str, kind: str, name: str = "value") -> float:
    """Parse ``"250mm"``, ``"0.25m"``, ``"10deg"``, ``"0.1rad"`` or a bare SI number.

    ``kind`` is ``"m"`` (length), ``"rad"`` (angle) or ``"kg"`` (mass: ``"500g"``, ``"0.5kg"``);
    a unit of another kind is an error.
    """
    m = _RE.match(text)
    if not m:
        raise InputError(f"{name}: cannot read {text!r} as a number with an optional unit")
    value, unit = float(m.group(1)), m.group(2).lower()
    table, what = _KINDS[kind]
    if unit == "":
        return value
    if unit not in table:
        raise InputError(f"{name}: unit {unit!r} is not a unit of {what}; use one of {', '.join(table)}")
    return value * table[unit]


def is_bare_number(text: str) -> bool:
    """Whether ``text`` is a plain number without a unit: ``0.2``, ``1e-2``, ``-3``, ``inf``, ``+inf``."""
    t = text.strip().lower()
    return bool(_BARE.match(t)) or t in ("inf", "+inf", "-inf")


def parse_pose(text: str, mode: Mode, *, per: str = "") -> tuple[float, ...]:
    """Parse ``theta=10deg,x=-30mm,z=250mm`` into the mode's coordinates (SI).

    Every coordinate of the mode must be given exactly once. ``per`` (``"/s"``, ``"/s^2"``): the
    values are rates, and each unit may carry that suffix (``theta=10deg/s``), which is dropped.
    """
    values: dict[str, float] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        if "=" not in part:
            raise InputError(f"pose {text!r}: expected name=value, got {part!r}")
        key, val = (s.strip().lower() for s in part.split("=", 1))
        if key not in mode.coordinates:
            raise InputError(f"pose {text!r}: {key!r} is not a {mode.name} coordinate; "
                             f"use {', '.join(mode.coordinates)}")
        if key in values:
            raise InputError(f"pose {text!r}: {key} given twice")
        kind = "rad" if key in ("theta", "phi") else "m"
        if per and val.replace(" ", "").endswith(per):
            val = val.replace(" ", "")[:-len(per)]
        values[key] = parse_quantity(val, kind, key)
    missing = [c for c in mode.coordinates if c not in values]
    if missing:
        raise InputError(f"pose {text!r}: missing {', '.join(missing)} (a {mode.name} pose is "
                         f"{','.join(c + '=...' for c in mode.coordinates)})")
    return tuple(values[c] for c in mode.coordinates)


def bare_length_hint(*poses: str | None) -> str | None:
    """A hint for a pose given with a bare length above 1 (``z=250`` is 250 m), else None.

    ``"bare numbers are SI (m, rad); did you mean 250mm?"``: for a message about a pose
    out of reach or outside the limits.
    """
    for text in poses:
        for part in (text or "").split(","):
            key, _, val = part.partition("=")
            m = _BARE.match(val)
            if key.strip().lower() in ("x", "z") and m and abs(float(m.group(1))) > 1:
                return f"bare numbers are SI (m, rad); did you mean {m.group(1)}mm?"
    return None


def parse_floats(text: str, count: int, name: str, *, allow_single: bool = False,
                 allow_inf: bool = False) -> tuple[float, ...]:
    """Parse ``count`` comma-separated numbers (or one, broadcast, if ``allow_single``).

    Values must be finite unless ``allow_inf`` (then ``inf`` and ``-inf`` are accepted).
    """
    parts = [p.strip() for p in text.split(",")]
    vals = []
    for p in parts:
        try:
            vals.append(float(p))
        except ValueError:
            how = f"one value or {count} comma-separated values" if allow_single else f"{count} comma-separated values"
            units = f" ({_UNITS_OF[name]}; no units)" if name in _UNITS_OF else " (no units)"
            raise InputError(f"{name}: {p!r} is not a number; give {how}{units}") from None
    if allow_single and len(vals) == 1:
        vals = vals * count
    if len(vals) != count:
        how = f"one value or {count}" if allow_single else f"{count}"
        raise InputError(f"{name}: expected {how} comma-separated numbers, got {len(vals)} in {text!r}")
    if any(math.isnan(v) for v in vals):
        raise InputError(f"{name}: values must not be NaN, got {text!r}")
    if not (allow_inf or all(math.isfinite(v) for v in vals)):
        raise InputError(f"{name}: values must be finite, got {text!r}")
    return tuple(vals)


def parse_weights(text: str) -> tuple[float, ...]:
    """``--weights W1,W2,W3,W4``: four positive finite numbers (the diagonal of W); messages name the option."""
    from ..description.limits import check_weights

    vals = parse_floats(text, 4, "--weights")
    try:
        check_weights(vals)
    except InputError as exc:
        raise InputError(f"--weights: {exc}") from None
    return vals


def parse_range(text: str, kind: str, name: str) -> tuple[float, float]:
    """Parse ``"-15deg,15deg"`` or ``"-0.05,0.05"`` (bare numbers SI) into (A, B) with A < B.

    ``kind`` is ``"m"`` or ``"rad"`` as for :func:`parse_quantity`; each end must be plausible
    (:func:`~rpm_casadi.cli.checks.check_range`: within 10 m, or one turn, of zero).
    """
    from .checks import check_range

    parts = text.split(",")
    if len(parts) != 2:
        raise InputError(f"{name}: expected two values A,B (e.g. -15deg,15deg), got {text!r}")
    lo, hi = (parse_quantity(p, kind, name) for p in parts)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InputError(f"{name}: values must be finite, got {text!r}")
    if not lo < hi:
        raise InputError(f"{name}: the first value must be below the second, got {text!r}")
    return check_range(lo, hi, kind, name)
