"""Geometric paths ``q(s)``, s in [0, 1], in one mode's coordinates, with analytic derivatives.

A path carries no timing: a :class:`~rpm_casadi.trajectories.motion.Motion` pairs it
with a time law ``s(t)``. Every method is vectorised over s: ``s`` of shape (K,) gives
arrays of shape (K, n); a scalar s gives shape (n,).

- :class:`SegmentPath`: the straight segment ``q0 + s (q1 - q0)``.
- :class:`SplinePath`: a C2 cubic spline through waypoints, by
  :class:`scipy.interpolate.CubicSpline`, parametrised by normalised chord length.

Numpy and scipy only.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.modes import Mode
from ..errors import InputError

__all__ = ["MODE_COORDINATES", "Path", "SegmentPath", "SplinePath"]

#: Coordinates of the operation modes a path can be written in.
MODE_COORDINATES = {"1R2T": ("theta", "x", "z"), "2R1T": ("theta", "phi", "z"), "4DOF": ("theta", "phi", "x", "z")}

#: Tolerance on s outside [0, 1] (rounding); farther out is an error.
S_TOL = 1e-9


def _mode_name(mode: str | Mode | None, dof: int) -> str | None:
    if mode is None:
        return None
    name = str(getattr(mode, "name", mode)).strip().upper()
    coords = MODE_COORDINATES.get(name)
    if coords is None:
        raise InputError(f"unknown mode {mode!r}; the operation modes are 1R2T and 2R1T")
    if len(coords) != dof:
        raise InputError(f"mode {name} has {len(coords)} coordinates {coords}, the path has {dof}")
    return name


def _points(value: ArrayLike, name: str) -> NDArray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be numeric, got {value!r}") from exc
    return arr


class Path:
    """A path ``q(s)``, s in [0, 1]; subclasses implement :meth:`derivative`.

    Attributes
    ----------
    dof : int
        Number of coordinates n.
    mode : str or None
        The mode whose coordinates q is written in (``"1R2T"``, ``"2R1T"``), if given.
    """

    dof: int
    mode: str | None

    def derivative(self, s: ArrayLike, order: int = 0) -> NDArray:
        """d^order q / ds^order at s: shape (n,) for a scalar s, (K, n) for s of shape (K,)."""
        raise NotImplementedError

    def _s(self, s: ArrayLike) -> tuple[NDArray, bool]:
        if type(s) is float:  # one sample (re-timing, controllers): the same checks without numpy's overhead
            if not math.isfinite(s):
                raise InputError("path position s must be finite")
            if s < -S_TOL or s > 1 + S_TOL:
                raise InputError(f"path position s must be in [0, 1], got values in [{s:g}, {s:g}]")
            return np.array([min(max(s, 0.0), 1.0)]), True
        arr = np.asarray(s, dtype=float)
        single = arr.ndim == 0
        arr = arr.reshape(-1)
        if not np.all(np.isfinite(arr)):
            raise InputError("path position s must be finite")
        if arr.size and (arr.min() < -S_TOL or arr.max() > 1 + S_TOL):
            raise InputError(f"path position s must be in [0, 1], got values in [{arr.min():g}, {arr.max():g}]")
        return np.clip(arr, 0.0, 1.0), single

    def __call__(self, s: ArrayLike) -> NDArray:
        """q(s) [rad, m]."""
        return self.derivative(s, 0)

    def q(self, s: ArrayLike) -> NDArray:
        """q(s) [rad, m]."""
        return self.derivative(s, 0)

    def dq(self, s: ArrayLike) -> NDArray:
        """q'(s) = dq/ds [rad, m]."""
        return self.derivative(s, 1)

    def ddq(self, s: ArrayLike) -> NDArray:
        """q''(s) [rad, m]."""
        return self.derivative(s, 2)

    def dddq(self, s: ArrayLike) -> NDArray:
        """q'''(s) [rad, m]."""
        return self.derivative(s, 3)

    def derivatives(self, s: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """q, q', q'' at s, three arrays of shape (K, n) (or (n,))."""
        return self.derivative(s, 0), self.derivative(s, 1), self.derivative(s, 2)

    @property
    def start(self) -> NDArray:
        """q(0)."""
        return self.derivative(0.0)

    @property
    def end(self) -> NDArray:
        """q(1)."""
        return self.derivative(1.0)


class SegmentPath(Path):
    """The straight segment ``q(s) = q0 + s (q1 - q0)`` in the mode's coordinates.

    Parameters
    ----------
    q0, q1 : array, shape (n,) [rad, m]
        Start and end poses (n = 3 for the operation modes); distinct and finite.
    mode : str, optional
        The mode the poses are written in (checked against n).

    q' = q1 - q0 is constant, q'' = q''' = 0. With the quintic law this is the
    paper's point-to-point motion (Eqs. 37 and 38).
    """

    def __init__(self, q0: ArrayLike, q1: ArrayLike, mode: str | Mode | None = None) -> None:
        a, b = _points(q0, "q0").reshape(-1), _points(q1, "q1").reshape(-1)
        if a.shape != b.shape or a.size == 0:
            raise InputError(f"q0 and q1 must have the same number of coordinates, got {a.size} and {b.size}")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise InputError(f"segment poses must be finite, got q0 = {a.tolist()}, q1 = {b.tolist()}")
        if np.array_equal(a, b):
            raise InputError(f"segment start and end are the same pose {a.tolist()}; a path needs two distinct poses")
        self.q0, self.q1 = a, b
        self.dof = a.size
        self.mode = _mode_name(mode, self.dof)

    def __repr__(self) -> str:
        return f"SegmentPath({self.q0.tolist()}, {self.q1.tolist()}, mode={self.mode!r})"

    def derivative(self, s: ArrayLike, order: int = 0) -> NDArray:
        if order < 0:
            raise InputError(f"derivative order must be >= 0, got {order}")
        ss, single = self._s(s)
        out = self._at(ss, order)
        return out[0] if single else out

    def derivatives(self, s: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        ss, single = self._s(s)  # s checked once for the three
        q, dq, ddq = (self._at(ss, k) for k in range(3))
        return (q[0], dq[0], ddq[0]) if single else (q, dq, ddq)

    def _at(self, ss: NDArray, order: int) -> NDArray:
        """d^order q / ds^order at the checked positions ``ss`` (K,): (K, n)."""
        if order == 0:
            return self.q0 + ss[:, None] * (self.q1 - self.q0)
        if order == 1:
            return np.tile(self.q1 - self.q0, (ss.size, 1))
        return np.zeros((ss.size, self.dof))


class SplinePath(Path):
    """A C2 cubic spline through waypoints, parametrised by normalised chord length.

    Parameters
    ----------
    waypoints : array, shape (K, n) [rad, m]
        At least two poses, finite, no two consecutive ones equal.
    mode : str, optional
        The mode the waypoints are written in (checked against n).
    bc_type : str
        End conditions of :class:`scipy.interpolate.CubicSpline`. Default
        ``"natural"``: zero curvature ``q'' = 0`` at both ends, so the path leaves
        and enters its end poses straight; with two waypoints it is the segment.
    weights : array, shape (n,), optional
        Scale of each coordinate in the chord length (default 1: radians and metres
        counted alike).

    The knot of waypoint k is ``s_k = sum_{j<k} |w (q_{j+1} - q_j)| / sum_j |w (q_{j+1} - q_j)|``,
    so s runs from 0 to 1 and |q'| is roughly the total chord length everywhere.
    q''' is piecewise constant (a cubic per span).
    """

    def __init__(self, waypoints: ArrayLike, mode: str | Mode | None = None, *, bc_type: str = "natural",
                 weights: ArrayLike | None = None) -> None:
        from scipy.interpolate import CubicSpline

        W = _points(waypoints, "waypoints")
        if W.ndim != 2:
            raise InputError(f"waypoints must have shape (K, n), got {W.shape}")
        if len(W) < 2:
            raise InputError(f"a spline path needs at least 2 waypoints, got {len(W)}")
        bad = ~np.isfinite(W)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise InputError(f"waypoint {i} coordinate {j} is {W[i, j]}; waypoints must be finite")
        w = np.ones(W.shape[1]) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
        if w.shape != (W.shape[1],) or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise InputError(f"weights must be {W.shape[1]} positive numbers, got {weights!r}")
        chords = np.linalg.norm(np.diff(W, axis=0) * w, axis=1)
        rep = chords <= 1e-12 * max(1.0, float(np.abs(W).max()))
        if rep.any():
            k = int(np.argmax(rep))
            raise InputError(f"waypoints {k} and {k + 1} are the same pose {W[k].tolist()}; "
                             "remove repeated consecutive waypoints")
        knots = np.concatenate([[0.0], np.cumsum(chords)]) / chords.sum()
        knots[-1] = 1.0
        self.waypoints = W
        self.knots = knots
        self.length = float(chords.sum())
        self.dof = W.shape[1]
        self.mode = _mode_name(mode, self.dof)
        self.bc_type = bc_type
        try:
            self._spline = CubicSpline(knots, W, axis=0, bc_type=bc_type)
        except ValueError as exc:
            raise InputError(f"cannot build the spline: {exc}") from exc
        if not math.isfinite(self.length):
            raise InputError("waypoints are too far apart")

    def __repr__(self) -> str:
        return f"SplinePath({len(self.waypoints)} waypoints, mode={self.mode!r}, bc_type={self.bc_type!r})"

    def derivative(self, s: ArrayLike, order: int = 0) -> NDArray:
        if order < 0:
            raise InputError(f"derivative order must be >= 0, got {order}")
        ss, single = self._s(s)
        out = self._spline(ss, nu=order) if order <= 3 else np.zeros((ss.size, self.dof))
        return out[0] if single else out

    def derivatives(self, s: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """q, q', q'' at s: one interval search and Horner's rule on the spline's cubic pieces."""
        ss, single = self._s(s)
        x, c = self._spline.x, self._spline.c  # c[j, i] multiplies (s - x_i)^(3 - j) on piece i
        i = np.searchsorted(x[1:-1], ss, side="right")  # the piece of each s, 0 .. pieces - 1
        h = (ss - x[i])[:, None]
        c0, c1, c2, c3 = c[:, i]
        q = ((c0 * h + c1) * h + c2) * h + c3
        dq = (3.0 * c0 * h + 2.0 * c1) * h + c2
        ddq = 6.0 * c0 * h + 2.0 * c1
        return (q[0], dq[0], ddq[0]) if single else (q, dq, ddq)
