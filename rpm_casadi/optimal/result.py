"""The result of an optimisation: :class:`OptimalPhase` (one mode) and :class:`OptimalMotion` (all phases).

Between the nodes the motion is what the transcription integrates exactly: on interval
k (``t_k <= t < t_{k+1}``, ``tau = t - t_k``) ``qdd = qdd_k``, ``qd = qd_k + tau qdd_k``,
``q = q_k + tau qd_k + tau^2 / 2 qdd_k``; so the samples are exact, not interpolated.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.modes import Mode, get_mode
from ..distribution import ForceSplit
from ..trajectories.protocol import Scenario
from ..trajectories.trajectory import Trajectory, sample_times

__all__ = ["OptimalMotion", "OptimalPhase"]


@dataclass(frozen=True)
class OptimalPhase:
    """One phase of an optimal motion, in one mode: a :class:`~rpm_casadi.trajectories.MotionLike`.

    Attributes
    ----------
    mode : Mode
    t0 : float [s]                      start time (t runs on over a switch)
    duration : float [s]
    q, qd : array, shape (N + 1, n)     node poses and velocities [rad, m, /s]
    qdd : array, shape (N, n)           acceleration on each interval [rad/s^2, m/s^2]
    F : array, shape (2N, 4)            the optimiser's forces: rows 0..N-1 at the start of each
                                        interval, rows N..2N-1 at its end [N, N, N, N m]
    """

    mode: Mode
    t0: float
    duration: float
    q: NDArray
    qd: NDArray
    qdd: NDArray
    F: NDArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "mode", get_mode(self.mode))

    @property
    def intervals(self) -> int:
        return len(self.qdd)

    @property
    def t_end(self) -> float:
        return self.t0 + self.duration

    @property
    def node_times(self) -> NDArray:
        """Times of the nodes (N + 1,) [s]."""
        return self.t0 + np.linspace(0.0, self.duration, self.intervals + 1)

    def evaluate(self, t: ArrayLike, interval: ArrayLike | None = None) -> tuple[NDArray, NDArray, NDArray]:
        """Pose, velocity and acceleration at times ``t`` (K,): three arrays (K, n).

        ``interval`` picks the interval of each time (its acceleration at a node, where
        qdd jumps); default the one the time falls in, the last one at the end.
        """
        tt = np.atleast_1d(np.asarray(t, dtype=float)) - self.t0
        N = self.intervals
        h = self.duration / N
        if interval is None:
            k = np.clip(np.floor(tt / h + 1e-12).astype(int), 0, N - 1)
        else:
            k = np.asarray(interval, dtype=int).reshape(-1)
        tau = (tt - k * h)[:, None]
        a = self.qdd[k]
        return self.q[k] + tau * self.qd[k] + 0.5 * tau**2 * a, self.qd[k] + tau * a, a

    def sample(self, rate: float = 1000.0) -> Trajectory:
        """Sample at ``rate`` [Hz], both ends included (see :func:`~rpm_casadi.trajectories.sample_times`)."""
        t = sample_times(self.t0, self.t_end, rate)
        q, qd, qdd = self.evaluate(t)
        return Trajectory(mode=self.mode, t=t, q=q, qd=qd, qdd=qdd)

    def fine(self, per_interval: int) -> tuple[NDArray, Trajectory]:
        """``per_interval + 1`` points of every interval (both ends, each with its interval's qdd).

        Returns the interval index of each point (K,) and the points as a Trajectory.
        """
        N, m = self.intervals, int(per_interval)
        h = self.duration / N
        k = np.repeat(np.arange(N), m + 1)
        t = self.t0 + h * (k + np.tile(np.arange(m + 1) / m, N))
        q, qd, qdd = self.evaluate(t, k)
        return k, Trajectory(mode=self.mode, t=t, q=q, qd=qd, qdd=qdd)


class OptimalMotion(Scenario):
    """An optimal motion: a :class:`~rpm_casadi.trajectories.Scenario` of :class:`OptimalPhase` with the solve's record.

    One phase (one mode), or a 1R2T and a 2R1T phase meeting at rest at a switch configuration.
    As a Scenario it is a sequence of its phases (``motion[0]``, ``len(motion)``), each a
    :class:`~rpm_casadi.trajectories.MotionLike`; ``sample(rate)`` gives one Trajectory a phase,
    t running on over the switch. A one-mode result is used as a single motion through its phase,
    ``motion[0]``.

    Attributes
    ----------
    phases : tuple of OptimalPhase
    objective : str                   ``time``, ``effort`` or ``energy``
    objective_value : float           the duration [s], the effort integral of F^T W F [N^2 s]
                                      or the energy [J], as the optimiser integrates it (W normalised
                                      to a largest weight of 1), without the added costs
    added_cost : float                the value of the costs added with ``OptimalProblem.add_cost``
                                      (objective units; 0 without any)
    switch_pose : array (4,) or None  the switch configuration (theta, phi, x, z) [rad, rad, m, m]
    iterations : int                  IPOPT iterations, all solves together
    status : str                      IPOPT's return status of the last solve
    solve_time : float [s]            wall time of all solves
    max_violation : float             largest force (or speed) excess over the bounds between the nodes,
                                      relative to each bound's range, with the exact split
    shrink : float                    fraction by which the bounds were tightened internally to get there
    solves : int                      number of IPOPT solves
    split : ForceSplit                the split asked for: its bounds and weights are the problem's,
                                      its method the one to split the output forces with
    vmax : array (4,) or None         actuator speed bounds [m/s, m/s, m/s, rad/s]
    margin : float [m]
    reserve : float                   the fraction of every bound kept free for feedback (``reserve=``)
    timings : dict                    seconds of the warm start, the NLP set-up and the solves (and of the
                                      energy check)
    energy_check : float or None      with the energy objective: the motion's energy (electrical or mechanical) [J]
                                      resampled at 20 kHz on the exact drive model (exact sign, the forces
                                      carried between the nodes), against which ``objective_value`` is
                                      checked (a warning beyond 3 %); None for the other objectives
    """

    def __init__(self, phases: Sequence[OptimalPhase], *, objective: str, objective_value: float,
                 switch_pose: NDArray | None, iterations: int, status: str, solve_time: float, max_violation: float,
                 shrink: float, solves: int, split: ForceSplit, vmax: NDArray | None, margin: float,
                 added_cost: float = 0.0, timings: Mapping[str, float] | None = None, reserve: float = 0.0,
                 energy_check: float | None = None) -> None:
        super().__init__(phases)
        self._optimal_phases = tuple(phases)
        self.objective = objective
        self.objective_value = float(objective_value)
        self.added_cost = float(added_cost)
        self.switch_pose = switch_pose
        self.iterations = int(iterations)
        self.status = status
        self.solve_time = float(solve_time)
        self.max_violation = float(max_violation)
        self.shrink = float(shrink)
        self.solves = int(solves)
        self.split = split
        self.vmax = vmax
        self.margin = float(margin)
        self.reserve = float(reserve)
        self.timings = dict(timings or {})
        self.energy_check = None if energy_check is None else float(energy_check)

    def __repr__(self) -> str:
        return (f"OptimalMotion({self.objective} {self.objective_value:.6g}, " + ", ".join(
            f"{p.mode.name} {p.duration:.6g} s" for p in self._optimal_phases) + f", {self.status})")

    @property
    def phases(self) -> tuple[OptimalPhase, ...]:
        """The phases, in time order."""
        return self._optimal_phases
