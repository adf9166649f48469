"""Every point a drawing of the mechanism needs, from the model's own kinematics.

The points are the closed-form position analysis of :func:`rpm_casadi.model.kinematics.geometry`
(the same expressions the dynamics are built from) evaluated at poses in the base
coordinates ``q4 = (theta, phi, x, z)`` [rad, rad, m, m], so a picture shows exactly the
mechanism the forces are computed for. Names (all in the base frame, [m]):

========================  ==========================================================
``o``                     the base frame's origin (0, 0, 0)
``o'``                    the platform origin (its centre of mass)
``B1``, ``B2``, ``B3``    the platform attachment points, centres of the upper joints
``P1``, ``P2``, ``P3``    the sliders, centres of the lower joints (limb 3: the rotary input)
``C1``, ``C2``, ``C3``    the links' centres of mass (mid-length)
``rail1_start``, ...      slider i at the lower end of its stroke (``d_i = d_i_range[0]``)
``rail1_end``, ...        slider i at the upper end of its stroke; an infinite end is drawn
                          at 0 or ``2 L``
``base1`` ... ``base4``   the corners of the base plate (z = 0) that carries the rails
``u``, ``v``, ``w``       the tips of the platform frame's axes, ``o' + a R e_k``
========================  ==========================================================

``P1``, ``P2`` and ``P3`` move along the rails; ``d1 = -P1_x``, ``d2 = P2_x``, ``d3 = P3_y``, and
``d4`` is the angle of ``B3 - P3`` projected on the x-z plane, measured from z.
"""

from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.parameters import Parameters
from ..errors import InputError
from ..mechanism.resolve import MechanismLike, as_mechanism
from ..model.batch import as_batch, evaluate
from ..model.kinematics import geometry

__all__ = ["POINT_NAMES", "MOVING_POINTS", "pose_points", "points_q4", "fixed_points"]

#: The points that move with the pose, in the order of :func:`points_q4`'s columns.
MOVING_POINTS: tuple[str, ...] = ("o'", "B1", "B2", "B3", "P1", "P2", "P3", "C1", "C2", "C3", "u", "v", "w")
#: Points fixed to the base.
FIXED_POINTS: tuple[str, ...] = ("o", "rail1_start", "rail1_end", "rail2_start", "rail2_end", "rail3_start",
                                 "rail3_end", "base1", "base2", "base3", "base4")
#: Every name :func:`pose_points` returns.
POINT_NAMES: tuple[str, ...] = MOVING_POINTS + FIXED_POINTS


@functools.lru_cache(maxsize=8)
def _points_function(params: Parameters) -> ca.Function:
    """q4 (4,) -> the moving points (3, 13) [m], from :func:`~rpm_casadi.model.kinematics.geometry`."""
    q4 = ca.SX.sym("q4", 4)
    geo = geometry(q4, params)
    centres = [0.5 * (geo.P[i] + geo.B[i]) for i in range(3)]
    axes = [geo.origin + params.a * geo.R[:, k] for k in range(3)]
    cols = [geo.origin, *geo.B, *geo.P, *centres, *axes]
    return ca.Function("pose_points", [q4], [ca.horzcat(*cols)], ["q4"], ["points"])


def points_q4(params: Parameters, q4: ArrayLike) -> NDArray[np.float64]:
    """The moving points at poses ``q4``, shape (N, 4) [rad, rad, m, m]: array (N, 13, 3) [m].

    Columns in the order of :data:`MOVING_POINTS`. No reach check: see :func:`pose_points`.
    """
    arr, _ = as_batch(q4, 4, "q4")
    cols = evaluate(_points_function(params), len(arr), arr)[0]   # (N, 3, 13)
    return np.ascontiguousarray(cols.transpose(0, 2, 1))


def _stroke(rng: tuple[float, float], L: float) -> tuple[float, float]:
    lo, hi = rng
    return (lo if math.isfinite(lo) else 0.0, hi if math.isfinite(hi) else 2.0 * L)


def fixed_points(params: Parameters) -> dict[str, NDArray[np.float64]]:
    """The points fixed to the base [m]: ``o``, the rail ends and the base plate's corners."""
    s1, s2, s3 = (_stroke(r, params.L) for r in (params.d1_range, params.d2_range, params.d3_range))
    out = {"o": np.zeros(3),
           "rail1_start": np.array([-s1[0], 0.0, 0.0]), "rail1_end": np.array([-s1[1], 0.0, 0.0]),
           "rail2_start": np.array([s2[0], 0.0, 0.0]), "rail2_end": np.array([s2[1], 0.0, 0.0]),
           "rail3_start": np.array([0.0, s3[0], 0.0]), "rail3_end": np.array([0.0, s3[1], 0.0])}
    margin = 0.25 * params.a
    xs = [p[0] for p in out.values()]
    ys = [p[1] for p in out.values()]
    x0, x1 = min(xs) - margin, max(xs) + margin
    y0, y1 = min(ys) - 2 * margin, max(ys) + margin
    for k, (x, y) in enumerate(((x0, y0), (x1, y0), (x1, y1), (x0, y1)), start=1):
        out[f"base{k}"] = np.array([x, y, 0.0])
    return out


def pose_points(mech: MechanismLike, q: ArrayLike, *,
                params: Parameters | None = None) -> dict[str, NDArray[np.float64]]:
    """Every drawn point of the mechanism at pose ``q``: name -> array, shape (3,) [m] (base frame).

    Parameters
    ----------
    mech : Mechanism or mode name
        The mechanism (a mode name builds one with ``params``).
    q : array, shape (n,)
        The pose in the mode's coordinates [rad, m].

    The names are listed in :mod:`rpm_casadi.visualization.points` (:data:`POINT_NAMES`).
    Raises :class:`~rpm_casadi.errors.WorkspaceError` naming the limb (or the limit) for a pose
    out of reach or outside the mechanism's limits.
    """
    m = as_mechanism(mech, params=params)
    arr, single = as_batch(q, m.dof, "q")
    if not single:
        raise InputError(f"q must be one pose, shape ({m.dof},), got shape {np.shape(q)}")
    m.check_reach(arr[0])
    moving = points_q4(m.params, m.to_q4(arr[0]))[0]
    out = {name: moving[k].copy() for k, name in enumerate(MOVING_POINTS)}
    out.update(fixed_points(m.params))
    return out
