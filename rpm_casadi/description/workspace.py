"""The mechanism's range limits: slider strokes, the rotary input, joint angles, the height.

The limited quantities of a pose, in the order of :data:`LIMIT_NAMES` (the model layer
computes them as one CasADi graph, ``model_functions(...)["limits"]``; this module only
compares them with the bounds of a :class:`~rpm_casadi.description.Parameters`):

- ``z`` [m]: height of the platform origin o'; it must be strictly above ``z_min``
  (the platform sits above the base, z > 0 by default).
- ``d1``, ``d2``, ``d3`` [m]: the slider positions (strokes ``d1_range`` ...);
  ``d4`` [rad]: the rotary input of limb 3 (``d4_range``).
- ``base_joint1..3`` [rad]: the angle ``alpha_i`` between link i and its slider axis, at the
  lower joint. With ``n_i = (B_i - P_i) / L`` the link direction and the slider axis pointing
  from the slider towards the platform (limb 1: +x, limb 2: -x, limb 3: -y; the "+" assembly
  mode of Eq. 6), ``alpha_i = atan2(h_i, sqrt(radicand_i))``, where ``sqrt(radicand_i)`` is
  the link's extent along that axis and ``h_i`` its extent normal to it: ``h_1 = B1_z``,
  ``h_2 = B2_z`` (signed: negative when the attachment point is below the base plane) and
  ``h_3 = |(B3_x, B3_z)|`` (link 3's projection on the x-z plane, >= 0).
  For limbs 1 and 2 it is the angle of the revolute joint (the link turns about y in the
  x-z plane, 0 = along the slider axis, 90 deg = vertical); for limb 3 it is the second angle
  of the lower U joint (the first is d4): 0 = link along y (d4 undefined). In every limb
  ``alpha_i = 90 deg`` is the reach boundary of Eq. (6), where the two assembly modes meet.
- ``platform_joint1..3`` [rad]: the angle ``gamma_i`` between link i (``n_i``) and the
  platform normal ``w = R e_z``, in [0, 180] deg: the tilt of the upper (U) joint of each limb
  away from the platform normal, 90 deg = link in the platform plane.

All ranges are closed intervals ``[lo, hi]`` except ``z > z_min``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..errors import WorkspaceError

if TYPE_CHECKING:
    from .parameters import Parameters

__all__ = ["LIMIT_NAMES", "LIMIT_UNITS", "LIMIT_LIMBS", "limit_bounds", "within_limits", "check_limits"]

#: Names of the limited quantities, in the order of the model's ``limits`` graph.
LIMIT_NAMES = ("z", "d1", "d2", "d3", "d4", "base_joint1", "base_joint2", "base_joint3",
               "platform_joint1", "platform_joint2", "platform_joint3")
#: SI unit of each (``rad`` quantities are also printed in degrees).
LIMIT_UNITS = ("m", "m", "m", "m", "rad", "rad", "rad", "rad", "rad", "rad", "rad")
#: The limb each limit belongs to (None for the platform height).
LIMIT_LIMBS = (None, 1, 2, 3, 3, 1, 2, 3, 1, 2, 3)


def limit_bounds(params: Parameters) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds, arrays of shape (11,) in the order of :data:`LIMIT_NAMES` [m, rad].

    ``params`` is a :class:`~rpm_casadi.description.Parameters` (the fields ``z_min``,
    ``d1_range`` ... ``d4_range``, ``base_joint_range``, ``platform_joint_range``).
    """
    lo = [params.z_min, *(params.d_range(i)[0] for i in range(4)),
          *(r[0] for r in params.base_joint_range), *(r[0] for r in params.platform_joint_range)]
    hi = [math.inf, *(params.d_range(i)[1] for i in range(4)),
          *(r[1] for r in params.base_joint_range), *(r[1] for r in params.platform_joint_range)]
    return np.array(lo, dtype=float), np.array(hi, dtype=float)


def _outside(params: Parameters, values: np.ndarray) -> np.ndarray:
    """(N, 11) bool: which quantity of each pose breaks its limit (NaN counts as breaking)."""
    lo, hi = limit_bounds(params)
    with np.errstate(invalid="ignore"):
        out = ~((values >= lo) & (values <= hi))
        out[:, 0] = ~(values[:, 0] > lo[0])  # strict: z > z_min
    return out


def within_limits(params: Parameters, values: ArrayLike) -> np.ndarray:
    """(N,) bool: every limited quantity of each pose within its range (values (N, 11), NaN = outside)."""
    v = np.atleast_2d(np.asarray(values, dtype=float))
    return np.asarray(~_outside(params, v).any(axis=1))


def _fmt(value: float, unit: str) -> str:
    if unit == "rad":
        return f"{value:.6g} rad ({math.degrees(value):.4g} deg)"
    return f"{value:.6g} m"


def check_limits(params: Parameters, values: ArrayLike, poses: ArrayLike, coordinates: Sequence[str], *,
                 single: bool = False) -> None:
    """Raise :class:`WorkspaceError` at the first pose whose quantities break a limit.

    Parameters
    ----------
    params : Parameters
    values : array, shape (N, 11)
        The limited quantities of N poses (the model's ``limits`` graph), order :data:`LIMIT_NAMES`.
    poses : array, shape (N, n)
        The poses, for the message.
    coordinates : sequence of str
        Names of the pose coordinates.
    single : bool
        The input was one pose (the message then gives no sample index).

    The error's ``limit`` names the quantity (e.g. ``"d1"``, ``"base_joint3"``, ``"z"``),
    ``value`` is its value, ``bound`` the limit it breaks and ``shortfall`` by how much
    (in the quantity's unit); ``limb`` is the limb (None for ``z``).
    """
    v = np.atleast_2d(np.asarray(values, dtype=float))
    bad = _outside(params, v)
    if not bad.any():
        return
    i = int(np.argmax(bad.any(axis=1)))
    k = int(np.argmax(bad[i]))
    name, unit, limb = LIMIT_NAMES[k], LIMIT_UNITS[k], LIMIT_LIMBS[k]
    lo, hi = limit_bounds(params)
    value = float(v[i, k])
    where = "" if single else f" at sample {i}"
    pose = ", ".join(f"{c}={x:.6g}" for c, x in zip(coordinates, np.asarray(poses)[i], strict=True))
    if k == 0:
        bound, text = float(lo[0]), f"must be above z_min = {_fmt(lo[0], unit)} (the platform sits above the base)"
    elif value < lo[k]:
        bound, text = float(lo[k]), f"is below its lower limit {_fmt(lo[k], unit)}"
    else:
        bound, text = float(hi[k]), f"is above its upper limit {_fmt(hi[k], unit)}"
    excess = abs(value - bound)
    key = "z_min" if k == 0 else (f"d{k}_range" if k <= 4 else
                                  "base_joint_range" if k <= 7 else "platform_joint_range")
    raise WorkspaceError(
        f"pose ({pose}){where} breaks the mechanism limit {name}: {name} = {_fmt(value, unit)} {text}, "
        f"by {_fmt(excess, unit)}; move the pose inside the limits or widen {key} in the parameters",
        limb=limb, shortfall=excess, limit=name, value=value, bound=bound, index=None if single else i)
