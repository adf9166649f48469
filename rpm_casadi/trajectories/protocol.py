"""The one motion protocol, and the Scenario of several phases.

Every motion the package makes or takes -- :class:`~rpm_casadi.trajectories.QuinticMotion`,
:class:`~rpm_casadi.trajectories.Motion` (a path with a time law), the time-optimal and optimal
results, a simulated motion -- has

- ``mode`` : Mode, the operation mode whose coordinates it is written in (None only for a
  :class:`~rpm_casadi.trajectories.Motion` on a path given without one);
- ``t0``, ``duration``, ``t_end`` : float [s];
- ``evaluate(t) -> (q, qd, qdd)`` : three arrays, shape (N, n), at times t, shape (N,) [s];
- ``sample(rate) -> Trajectory`` : samples at ``rate`` [Hz], both ends included.

That is :class:`MotionLike`. A motion of several phases (the reconfiguration: 1R2T, the switch, 2R1T)
is a :class:`Scenario`: a sequence of phases, each a MotionLike, whose ``sample`` gives a list of
Trajectory, one a phase.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Protocol, TypeVar, overload, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.modes import Mode
from ..errors import InputError
from .trajectory import Trajectory

__all__ = ["MotionLike", "Scenario"]


@runtime_checkable
class MotionLike(Protocol):
    """What every motion offers; see the module docstring."""

    @property
    def mode(self) -> Mode | None: ...

    @property
    def t0(self) -> float: ...

    @property
    def duration(self) -> float: ...

    @property
    def t_end(self) -> float: ...

    def evaluate(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]: ...

    def sample(self, rate: float = 1000.0) -> Trajectory: ...


#: The type of a Scenario's phases (``Scenario[TimeOptimalMotion]``: phases with a time-optimal result's data).
M = TypeVar("M", bound=MotionLike, covariant=True)


class Scenario(Sequence[M]):
    """Phases that follow each other in time, each a :class:`MotionLike` (possibly of different modes).

    Parameters
    ----------
    phases : sequence of MotionLike
        In time order; each phase starts where the one before ends (to 1e-9 s).

    A Scenario is a sequence (``len``, indexing, iteration give the phases) and has ``t0``,
    ``duration``, ``t_end``, ``modes`` and ``sample(rate) -> list[Trajectory]``.
    ``phase_at(t)`` finds the phase of a time; ``evaluate(t)`` evaluates the phase that holds
    every t given (an instant shared by two phases belongs to the later one).

    Examples
    --------
    >>> from rpm_casadi.trajectories import paper_scenario
    >>> s = paper_scenario(0.5)
    >>> [p.mode.name for p in s], s.duration
    (['1R2T', '2R1T'], 1.0)
    """

    def __init__(self, phases: Sequence[M]) -> None:
        phases = list(phases)
        if not phases:
            raise InputError("a Scenario needs at least one phase")
        for k, p in enumerate(phases):
            if not isinstance(p, MotionLike):
                raise InputError(f"phase {k} is a {type(p).__name__}, not a motion (duration, evaluate, sample)")
            if p.mode is None:
                raise InputError(f"phase {k} has no mode; give its path a mode")
        for k in range(1, len(phases)):
            gap = phases[k].t0 - phases[k - 1].t_end
            if abs(gap) > 1e-9:
                raise InputError(f"phase {k} starts at t = {phases[k].t0:g} s, but phase {k - 1} ends at "
                                 f"t = {phases[k - 1].t_end:g} s; the phases must follow each other")
        self._phases: tuple[M, ...] = tuple(phases)

    def __repr__(self) -> str:
        inner = ", ".join(f"{self.modes[k]} {p.duration:g} s" for k, p in enumerate(self._phases))
        return f"Scenario([{inner}])"

    def __len__(self) -> int:
        return len(self._phases)

    @overload
    def __getitem__(self, index: int) -> M: ...

    @overload
    def __getitem__(self, index: slice) -> Sequence[M]: ...

    def __getitem__(self, index: int | slice) -> M | Sequence[M]:
        return self._phases[index]

    def __iter__(self) -> Iterator[M]:
        return iter(self._phases)

    @property
    def phases(self) -> tuple[M, ...]:
        """The phases, in time order."""
        return self._phases

    @property
    def modes(self) -> list[str]:
        """The mode name of each phase."""
        return [p.mode.name if p.mode is not None else "?" for p in self._phases]

    @property
    def t0(self) -> float:
        """Start time of the first phase [s]."""
        return float(self._phases[0].t0)

    @property
    def t_end(self) -> float:
        """End time of the last phase [s]."""
        return float(self._phases[-1].t_end)

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return self.t_end - self.t0

    def phase_at(self, t: float) -> int:
        """Index of the phase that holds time t [s] (the later one at a shared instant)."""
        t = float(t)
        if not np.isfinite(t) or t < self.t0 - 1e-12 or t > self.t_end + 1e-12:
            raise InputError(f"t = {t!r} s is outside the scenario [{self.t0:g}, {self.t_end:g}] s")
        for k in range(len(self._phases) - 1, -1, -1):
            if t >= self._phases[k].t0 - 1e-12:
                return k
        return 0

    def evaluate(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Pose, velocity and acceleration at times t (N,) that all lie in one phase: three arrays (N, n).

        Raises InputError when the times span phases (their coordinates differ: evaluate the phases).
        """
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        if ts.size == 0:
            raise InputError("no times given")
        first, last = self.phase_at(float(ts.min())), self.phase_at(float(ts.max()))
        if first != last:
            raise InputError(f"the times span phases {first} and {last}; evaluate each phase on its own")
        return self._phases[first].evaluate(ts)

    def sample(self, rate: float = 1000.0) -> list[Trajectory]:
        """Sample each phase at ``rate`` [Hz], both ends of each included: one Trajectory a phase."""
        return [p.sample(rate) for p in self._phases]
