"""The quintic time law and point-to-point motions between two poses of one mode."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.modes import Mode, get_mode
from ..errors import InputError
from .trajectory import Trajectory, sample_times

__all__ = ["quintic", "QuinticMotion"]


def _finite_array(value: ArrayLike, name: str) -> np.ndarray:
    """``value`` as a float array of finite real numbers, else :class:`InputError`."""
    if value is None or isinstance(value, (str, bytes)):
        raise InputError(f"{name} must be real numbers, got {value!r}")
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "iufO":  # bools, complex numbers, strings
            raise TypeError(raw.dtype.name)
        arr = raw.astype(float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be real numbers, got {value!r}") from None
    if not np.all(np.isfinite(arr)):
        bad = float(arr.reshape(-1)[np.argmax(~np.isfinite(arr.reshape(-1)))])
        raise InputError(f"{name} contains {bad}; times must be finite")
    return arr


def quintic(u: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The quintic ``s(u) = 6u^5 - 15u^4 + 10u^3`` and its derivatives.

    Parameters
    ----------
    u : float or array
        Normalised time in [0, 1] (values outside are clamped: the motion rests).

    Returns
    -------
    s, ds, dds : arrays like u
        ``s(u)``, ``s'(u) = 30u^4 - 60u^3 + 30u^2``, ``s''(u) = 120u^3 - 180u^2 + 60u``.
    """
    x = np.clip(_finite_array(u, "u"), 0.0, 1.0)
    s = x**3 * (10 + x * (-15 + 6 * x))
    ds = 30 * x**2 * (1 - x) ** 2
    dds = 60 * x * (1 - x) * (1 - 2 * x)
    return s, ds, dds


@dataclass(frozen=True)
class QuinticMotion:
    """Rest-to-rest quintic motion ``q(t) = q0 + (q1 - q0) s((t - t0) / T)``:
    ``QuinticMotion(mode, start, end, *, duration, t0=0.0)``, a :class:`~rpm_casadi.trajectories.MotionLike`.

    Parameters
    ----------
    mode : str or Mode
        The operation mode whose coordinates ``start`` and ``end`` are written in.
    start, end : array, shape (n,) [rad, m]
        Poses at ``t0`` and ``t0 + duration``.
    duration : float [s]
        T > 0.
    t0 : float [s]
        Start time.

    Velocities and accelerations are analytic (zero at both ends).
    """

    mode: Mode
    start: tuple[float, ...]
    end: tuple[float, ...]
    duration: float = field(kw_only=True)
    t0: float = field(default=0.0, kw_only=True)

    def __post_init__(self) -> None:
        mode = get_mode(self.mode)
        object.__setattr__(self, "mode", mode)
        for name in ("start", "end"):
            v = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if v.shape != (mode.dof,) or not np.all(np.isfinite(v)):
                raise InputError(f"{name} pose must be {mode.dof} finite numbers {mode.coordinates}, "
                                 f"got {getattr(self, name)!r}")
            object.__setattr__(self, name, tuple(float(x) for x in v))
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise InputError(f"duration must be a positive number of seconds, got {self.duration!r}")
        if not math.isfinite(self.t0):
            raise InputError(f"t0 must be finite, got {self.t0!r}")

    @property
    def t_end(self) -> float:
        """End time t0 + duration [s]."""
        return self.t0 + self.duration

    def evaluate(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Pose, velocity and acceleration at times ``t`` (N,): three arrays (N, n) [rad, m; /s; /s^2]."""
        t = np.atleast_1d(_finite_array(t, "t"))
        T = self.duration
        s, ds, dds = quintic((t - self.t0) / T)
        q0, dq = np.array(self.start), np.array(self.end) - np.array(self.start)
        return q0 + s[:, None] * dq, (ds / T)[:, None] * dq, (dds / T**2)[:, None] * dq

    def sample(self, rate: float = 1000.0) -> Trajectory:
        """Sample at ``rate`` [Hz], both ends included (see :func:`sample_times`)."""
        t = sample_times(self.t0, self.t_end, rate)
        q, qd, qdd = self.evaluate(t)
        return Trajectory(mode=self.mode, t=t, q=q, qd=qd, qdd=qdd)
