"""A trajectory given as samples: rates taken from the file, or from a quintic spline through the poses."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..description.modes import Mode, get_mode
from ..errors import InputError
from .trajectory import Trajectory

__all__ = ["SPLINE_DEGREE", "sampled_trajectory"]

#: Degree of the interpolating spline whose derivatives stand in for missing rates.
SPLINE_DEGREE = 5


def sampled_trajectory(mode: str | Mode, t: ArrayLike, q: ArrayLike, *, qd: ArrayLike | None = None,
                       qdd: ArrayLike | None = None) -> Trajectory:
    """A :class:`Trajectory` at the given samples.

    Parameters
    ----------
    mode : str or Mode
    t : array, shape (N,) [s]
        Strictly increasing, finite.
    q : array, shape (N, n) [rad, m]
    qd, qdd : array, shape (N, n), optional
        Rates [/s, /s^2]. Missing ones are the derivatives of the quintic interpolating
        spline through the samples (:func:`scipy.interpolate.make_interp_spline`,
        ``k=5``, not-a-knot ends); that needs at least 6 samples. ``qdd`` without ``qd``
        is refused.
    """
    tt = np.asarray(t, dtype=float).reshape(-1)
    Q = np.asarray(q, dtype=float)
    if Q.ndim != 2 or len(Q) != len(tt):
        raise InputError(f"q must have shape ({len(tt)}, n), got {Q.shape}")
    if not (np.all(np.isfinite(tt)) and np.all(np.isfinite(Q))):
        raise InputError("times and poses must be finite")
    if len(tt) < 2 or np.any(np.diff(tt) <= 0):
        raise InputError("a trajectory needs at least 2 samples at strictly increasing times")
    if qdd is not None and qd is None:
        raise InputError("accelerations without velocities: give qd too")
    if qd is None or qdd is None:
        if len(tt) < SPLINE_DEGREE + 1:
            raise InputError(f"{len(tt)} samples: the quintic spline that supplies the missing rates needs at least "
                             f"{SPLINE_DEGREE + 1}; give more samples or the rates")
        from scipy.interpolate import make_interp_spline

        spl = make_interp_spline(tt, Q, k=SPLINE_DEGREE, axis=0)
        if qd is None:
            qd = spl(tt, 1)
        if qdd is None:
            qdd = spl(tt, 2)
    return Trajectory(mode=get_mode(mode), t=tt, q=Q, qd=np.asarray(qd, dtype=float), qdd=np.asarray(qdd, dtype=float))
