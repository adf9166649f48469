"""Time laws ``s(t)``: the path position as a function of time, with sdot and sddot.

A law runs from ``s(0) = 0`` to ``s(T) = 1`` over its duration T; t is the time since
the start of the law [s]. Outside [0, T] the law holds its end: ``s`` is 0 or 1,
``sdot`` the end value (0 for a rest-to-rest law), ``sddot = 0``.

- :class:`QuinticLaw`: ``s = 6u^5 - 15u^4 + 10u^3``, u = t / T (rest to rest).
- :class:`PhasePlaneLaw`: given ``x = sdot^2`` at gridpoints ``s_k``, constant
  ``sddot`` between gridpoints (the time-optimal law's form); exact in closed form.

Numpy only.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = ["PhasePlaneLaw", "QuinticLaw", "TimeLaw"]


def _times(t: ArrayLike) -> tuple[NDArray, bool]:
    arr = np.asarray(t, dtype=float)
    single = arr.ndim == 0
    arr = arr.reshape(-1)
    if not np.all(np.isfinite(arr)):
        raise InputError("times must be finite")
    return arr, single


class TimeLaw:
    """Base class: subclasses implement :meth:`evaluate` and set ``duration`` [s]."""

    duration: float

    def evaluate(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """s, sdot [1/s], sddot [1/s^2] at times t [s] (arrays like t)."""
        raise NotImplementedError

    def s(self, t: ArrayLike) -> NDArray:
        """Path position s(t) in [0, 1]."""
        return self.evaluate(t)[0]

    def sdot(self, t: ArrayLike) -> NDArray:
        """ds/dt [1/s]."""
        return self.evaluate(t)[1]

    def sddot(self, t: ArrayLike) -> NDArray:
        """d^2 s / dt^2 [1/s^2]."""
        return self.evaluate(t)[2]


class QuinticLaw(TimeLaw):
    """Rest-to-rest quintic ``s(t) = 6u^5 - 15u^4 + 10u^3``, ``u = t / duration``.

    Parameters
    ----------
    duration : float [s]
        T > 0.
    """

    def __init__(self, duration: float):
        if not (isinstance(duration, (int, float, np.floating)) and math.isfinite(duration) and duration > 0):
            raise InputError(f"duration must be a positive number of seconds, got {duration!r}")
        self.duration = float(duration)

    def __repr__(self) -> str:
        return f"QuinticLaw({self.duration!r})"

    def evaluate(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        tt, single = _times(t)
        T = self.duration
        u = np.clip(tt / T, 0.0, 1.0)
        s = u**3 * (10 + u * (-15 + 6 * u))
        ds = 30 * u**2 * (1 - u) ** 2 / T
        dds = 60 * u * (1 - u) * (1 - 2 * u) / T**2
        return (s[0], ds[0], dds[0]) if single else (s, ds, dds)


class PhasePlaneLaw(TimeLaw):
    """The law with ``sdot^2 = x_k`` at gridpoints ``s_k`` and constant ``sddot`` between them.

    Parameters
    ----------
    gridpoints : array, shape (K + 1,)
        Strictly increasing, from 0 to 1.
    x : array, shape (K + 1,) [1/s^2]
        ``sdot^2`` at the gridpoints, >= 0, never zero at two consecutive gridpoints
        (the motion would stop there for ever).

    On interval k, ``u_k = (x_{k+1} - x_k) / (2 (s_{k+1} - s_k))`` is the constant
    acceleration, the interval lasts ``2 (s_{k+1} - s_k) / (sdot_k + sdot_{k+1})``, and
    at ``tau = t - t_k``: ``sdot = sdot_k + u_k tau``, ``s = s_k + sdot_k tau + u_k tau^2 / 2``.
    At a gridpoint the acceleration of the interval that starts there applies.

    Attributes
    ----------
    gridpoints, x, u : arrays
        u has shape (K,).
    times : array, shape (K + 1,) [s]
        Time of each gridpoint; ``times[-1]`` is the duration.
    """

    def __init__(self, gridpoints: ArrayLike, x: ArrayLike):
        s = np.asarray(gridpoints, dtype=float).reshape(-1)
        xx = np.asarray(x, dtype=float).reshape(-1)
        if s.size < 2 or xx.shape != s.shape:
            raise InputError(f"gridpoints and x must have the same length >= 2, got {s.size} and {xx.size}")
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(xx))):
            raise InputError("gridpoints and x must be finite")
        if s[0] != 0.0 or s[-1] != 1.0 or np.any(np.diff(s) <= 0):
            raise InputError("gridpoints must increase strictly from 0 to 1")
        if np.any(xx < 0):
            raise InputError(f"x = sdot^2 must be >= 0, got {xx.min():g}")
        self._set(s, xx)

    @classmethod
    def of_profile(cls, gridpoints: NDArray[np.float64], x: NDArray[np.float64]) -> PhasePlaneLaw:
        """The law of a profile a planner computed: ``gridpoints`` (K + 1,) already strictly increasing
        from 0 to 1 and ``x`` (K + 1,) [1/s^2], float arrays the law keeps (not copied). Only x is
        checked (InputError for a negative or NaN entry, or zeros at two consecutive gridpoints)."""
        law = cls.__new__(cls)
        law._set(gridpoints, x)
        return law

    def _set(self, s: NDArray[np.float64], xx: NDArray[np.float64]) -> None:
        with np.errstate(invalid="ignore"):
            v = np.sqrt(xx)
        vs = v[:-1] + v[1:]
        if not (vs > 0).all():  # NaN (a negative x) or zero at two consecutive gridpoints
            if not (xx >= 0).all():
                raise InputError(f"x = sdot^2 must be >= 0, got {np.nanmin(xx):g}")
            k = int(np.argmin(vs))
            raise InputError(f"sdot is zero at two consecutive gridpoints s = {s[k]:g} and {s[k + 1]:g}: "
                             "the motion would never get past them")
        ds = np.diff(s)
        self.gridpoints, self.x, self.sdot_grid = s, xx, v
        self.u = np.diff(xx) / (2 * ds)
        times = np.empty(s.size)
        times[0] = 0.0
        np.cumsum(2 * ds / vs, out=times[1:])
        self.times = times
        self.duration = float(times[-1])

    def __repr__(self) -> str:
        return f"PhasePlaneLaw({self.gridpoints.size} gridpoints, duration={self.duration:.6g} s)"

    def evaluate(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        tt, single = _times(t)
        T, ts = self.duration, self.times
        k = np.clip(np.searchsorted(ts, tt, side="right") - 1, 0, len(self.u) - 1)
        tau = np.clip(tt, 0.0, T) - ts[k]
        v0, u = self.sdot_grid[k], self.u[k]
        sdot = np.maximum(v0 + u * tau, 0.0)
        s = np.clip(self.gridpoints[k] + v0 * tau + 0.5 * u * tau**2, self.gridpoints[k], self.gridpoints[k + 1])
        s = np.where(tt >= T, 1.0, s)
        sddot = np.where((tt < 0) | (tt > T), 0.0, u)
        return (s[0], sdot[0], sddot[0]) if single else (s, sdot, sddot)

    def at_s(self, s: ArrayLike, interval: ArrayLike | None = None) -> tuple[NDArray, NDArray]:
        """``x = sdot^2`` and ``sddot`` as functions of the path position s (arrays like s).

        On interval k, ``x(s) = x_k + 2 u_k (s - s_k)`` exactly. ``interval`` picks the
        interval of each s (so a gridpoint can be evaluated as the end of the interval
        before it); by default the interval starting at or before s.
        """
        ss = np.asarray(s, dtype=float)
        k = (np.clip(np.searchsorted(self.gridpoints, ss, side="right") - 1, 0, len(self.u) - 1)
             if interval is None else np.asarray(interval))
        return np.maximum(self.x[k] + 2 * self.u[k] * (ss - self.gridpoints[k]), 0.0), self.u[k]
