"""A sampled motion of one mode: times, poses, velocities and accelerations."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..description.modes import Mode, get_mode
from ..errors import InputError

__all__ = ["Trajectory", "sample_times"]


def sample_times(t0: float, t1: float, rate: float) -> np.ndarray:
    """Sample times from t0 to t1 [s] at ``rate`` [Hz], both ends included.

    The number of intervals is ``ceil((t1 - t0) * rate)`` (at least 1), so the
    spacing is ``1 / rate`` when the duration is a whole number of periods and
    slightly less otherwise.
    """
    if not (math.isfinite(rate) and rate > 0):
        raise InputError(f"rate must be a positive number of samples per second, got {rate!r}")
    n = max(1, math.ceil((t1 - t0) * rate - 1e-9))
    if n > 50_000_000:
        raise InputError(f"{n + 1} samples is too many; lower the rate or the duration")
    return np.linspace(t0, t1, n + 1)


@dataclass(frozen=True)
class Trajectory:
    """Samples of a motion in one mode: ``Trajectory(mode, t, q, *, qd, qdd)``.

    Attributes
    ----------
    mode : Mode
    t : array, shape (N,) [s]
    q : array, shape (N, n) [rad, m]
    qd : array, shape (N, n) [rad/s, m/s]
    qdd : array, shape (N, n) [rad/s^2, m/s^2]
    """

    mode: Mode
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray = field(kw_only=True)
    qdd: np.ndarray = field(kw_only=True)

    def __post_init__(self) -> None:
        mode = get_mode(self.mode)
        object.__setattr__(self, "mode", mode)
        t = np.asarray(self.t, dtype=float).reshape(-1)
        object.__setattr__(self, "t", t)
        for name in ("q", "qd", "qdd"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (len(t), mode.dof):
                raise InputError(f"{name} must have shape ({len(t)}, {mode.dof}), got {v.shape}")
            object.__setattr__(self, name, v)

    def __len__(self) -> int:
        return len(self.t)
