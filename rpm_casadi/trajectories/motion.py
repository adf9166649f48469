"""A motion: a geometric path ``q(s)`` timed by a law ``s(t)``.

By the chain rule, exactly (no finite differences):

    qd = q'(s) sdot,    qdd = q'(s) sddot + q''(s) sdot^2.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.modes import Mode, get_mode
from ..errors import InputError
from .laws import TimeLaw
from .paths import Path
from .trajectory import Trajectory, sample_times

__all__ = ["Motion"]


class Motion:
    """A path with a time law, starting at ``t0``.

    Parameters
    ----------
    path : Path
        ``q(s)``, s in [0, 1].
    law : TimeLaw
        ``s(t)`` over ``law.duration``.
    t0 : float [s]
        Start time.
    mode : str, optional
        The mode of the path's coordinates; default ``path.mode``. Needed by :meth:`sample`.
    """

    def __init__(self, path: Path, law: TimeLaw, *, t0: float = 0.0, mode: str | Mode | None = None) -> None:
        if not isinstance(path, Path):
            raise InputError(f"path must be a Path, got {type(path).__name__}")
        if not isinstance(law, TimeLaw):
            raise InputError(f"law must be a TimeLaw, got {type(law).__name__}")
        if not math.isfinite(t0):
            raise InputError(f"t0 must be finite, got {t0!r}")
        self.path, self.law, self.t0 = path, law, float(t0)
        name = mode if mode is not None else path.mode
        #: The mode of the coordinates (None: not given; :meth:`sample` then refuses).
        self.mode: Mode | None = get_mode(name) if name is not None else None

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.path!r}, {self.law!r}, t0={self.t0!r})"

    @property
    def duration(self) -> float:
        """Duration of the law [s]."""
        return self.law.duration

    @property
    def t_end(self) -> float:
        """End time t0 + duration [s]."""
        return self.t0 + self.duration

    def s(self, t: ArrayLike) -> NDArray:
        """Path position at times t [s]."""
        return self.law.s(np.asarray(t, dtype=float) - self.t0)

    def sdot(self, t: ArrayLike) -> NDArray:
        """ds/dt at times t [1/s]."""
        return self.law.sdot(np.asarray(t, dtype=float) - self.t0)

    def sddot(self, t: ArrayLike) -> NDArray:
        """d^2 s / dt^2 at times t [1/s^2]."""
        return self.law.sddot(np.asarray(t, dtype=float) - self.t0)

    def evaluate(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Pose, velocity and acceleration at times t (N,): three arrays (N, n) [rad, m, /s, /s^2]."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        s, sd, sdd = self.law.evaluate(tt - self.t0)
        q, dq, ddq = self.path.derivatives(s)
        return q, dq * sd[:, None], dq * sdd[:, None] + ddq * (sd**2)[:, None]

    def sample(self, rate: float = 1000.0) -> Trajectory:
        """Sample at ``rate`` [Hz], both ends included (see :func:`sample_times`)."""
        if self.mode is None:
            raise InputError("the motion has no mode; give the path a mode (or the Motion mode=) to sample it")
        t = sample_times(self.t0, self.t_end, rate)
        q, qd, qdd = self.evaluate(t)
        return Trajectory(mode=self.mode, t=t, q=q, qd=qd, qdd=qdd)
