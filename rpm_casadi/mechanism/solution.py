"""Forces along a trajectory: inverse dynamics, then the force distribution, batched."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..description.modes import Mode
from ..description.parameters import Parameters
from ..distribution.force_split import SplitLike, as_split
from ..errors import InputError, SingularityError, WorkspaceError
from ..model.base_rates import base_rates
from ..trajectories.trajectory import Trajectory
from .distribute import distribute_state
from .drive_bounds import distribute_with_drives
from .mechanism import Mechanism
from .resolve import MechanismLike, as_mechanism
from .result import ForceDistribution

__all__ = ["ForceSolution", "solve_trajectory", "solve_trajectories", "infeasible_spans"]


def infeasible_spans(t: NDArray[np.float64], feasible: NDArray[np.bool_]) -> list[tuple[float, float]]:
    """Maximal runs of infeasible samples as (first time, last time) pairs [s]."""
    bad = ~np.asarray(feasible, dtype=bool)
    if not bad.any():
        return []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(int), [0]])))
    return [(float(t[a]), float(t[b - 1])) for a, b in zip(edges[::2], edges[1::2], strict=True)]


@dataclass(frozen=True, kw_only=True)
class ForceSolution(ForceDistribution):
    """Actuator forces along one sampled motion of one mode: a :class:`ForceDistribution` (always
    batched, N samples) with the motion and its kinematics.

    Attributes
    ----------
    F, feasible, s, margin, reaction, condition_number, split, solve_time, solver_status :
        Those of :class:`ForceDistribution`: ``F`` (N, 4) [N, N, N, N m], the others (N,).
    trajectory : Trajectory           the motion (mode, t, q, qd, qdd)
    q4 : array, shape (N, 4)          base coordinates (theta, phi, x, z) [rad, rad, m, m]
    d : array, shape (N, 4)           actuator values [m, m, m, rad]
    tau : array, shape (N, n)         generalised forces in the mode's coordinates [N m, N]
    qd4, qdd4 : array, shape (N, 4)   rates of the base coordinates [rad/s, m/s; rad/s^2, m/s^2] (computed on use)
    """

    trajectory: Trajectory
    q4: np.ndarray
    d: np.ndarray
    tau: np.ndarray

    @property
    def mode(self) -> Mode:
        return self.trajectory.mode

    @property
    def t(self) -> NDArray[np.float64]:
        """Sample times, shape (N,) [s]."""
        return self.trajectory.t

    @functools.cached_property
    def _base_rates(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        tr = self.trajectory
        return base_rates(tr.mode, tr.q, tr.qd, tr.qdd)

    @property
    def qd4(self) -> NDArray[np.float64]:
        """d/dt (theta, phi, x, z), shape (N, 4) [rad/s, rad/s, m/s, m/s], exact from the mode's map."""
        return self._base_rates[0]

    @property
    def qdd4(self) -> NDArray[np.float64]:
        """d^2/dt^2 (theta, phi, x, z), shape (N, 4) [rad/s^2, rad/s^2, m/s^2, m/s^2]."""
        return self._base_rates[1]

    def peaks(self) -> list[tuple[float, float, int]]:
        """Per actuator: (signed peak force [N or N m], time [s], sample index) of the largest |f_i|."""
        out = []
        for i in range(4):
            k = int(np.argmax(np.abs(self.F[:, i])))
            out.append((float(self.F[k, i]), float(self.t[k]), k))
        return out

    def infeasible_spans(self) -> list[tuple[float, float]]:
        """Time spans [s] where the forces violate the bounds (or no F within them exists)."""
        return infeasible_spans(self.t, self.feasible)


def solve_trajectory(mech: MechanismLike | None, trajectory: Trajectory, *, split: SplitLike = None,
                     params: Parameters | None = None, compiled: bool | None = None) -> ForceSolution:
    """Inverse dynamics and force distribution at every sample of ``trajectory``.

    Parameters
    ----------
    mech : Mechanism, str or None
        The mechanism (its mode must be the trajectory's), a mode name that builds one with
        ``params`` and ``compiled``, or None for the trajectory's own mode.
    trajectory : Trajectory
        The sampled motion: t (N,) [s], q, qd, qdd (N, n).
    split : ForceSplit or str, optional
        How to split (see :class:`~rpm_casadi.ForceSplit`); default ``pinv``.
    params : Parameters, optional
        With a mode name or None: geometry and inertia (default the paper's).
    compiled : bool, optional
        With a mode name or None: the compiled C core or the SX virtual machine (see
        :class:`~rpm_casadi.Mechanism`).

    Returns
    -------
    ForceSolution

    Raises
    ------
    WorkspaceError, SingularityError
        Naming the time of the offending sample (out of reach or limits; ``J^T W^-1 J`` near
        singular, above the split's ``cond_max``).
    """
    if not isinstance(trajectory, Trajectory):
        raise InputError(f"solve_trajectory takes a Trajectory (e.g. motion.sample(rate)), "
                         f"got {type(trajectory).__name__}")
    m = as_mechanism(trajectory.mode if mech is None else mech, params=params, compiled=compiled)
    if m.mode.name != trajectory.mode.name:
        raise InputError(f"the mechanism is in mode {m.mode.name} but the trajectory in {trajectory.mode.name}")
    sp = as_split(split)
    try:
        st = m.state(trajectory.q, trajectory.qd, trajectory.qdd).batched()
        if sp.drives is None:
            dist = distribute_state(st, split=sp, compiled=m.compiled)
        else:  # the bounded methods bound the motor torques: the drive box of each sample (issue 20)
            dist = distribute_with_drives(m, st, sp, q=trajectory.q, qd=trajectory.qd, qdd=trajectory.qdd,
                                          compiled=m.compiled)
    except (WorkspaceError, SingularityError) as exc:
        if exc.index is None:
            raise
        msg = f"{trajectory.mode.name} motion at t = {trajectory.t[exc.index]:.6g} s: {exc}"
        if isinstance(exc, WorkspaceError):
            raise exc.reworded(msg, index=exc.index) from None
        raise SingularityError(msg, condition_number=exc.condition_number, index=exc.index) from None
    fields = {f.name: getattr(dist, f.name) for f in dataclasses.fields(dist)}
    return ForceSolution(trajectory=trajectory, q4=st.q4, d=st.d, tau=st.tau, **fields)


def solve_trajectories(trajectories: Iterable[Trajectory], *, split: SplitLike = None,
                       params: Parameters | None = None, compiled: bool | None = None) -> list[ForceSolution]:
    """:func:`solve_trajectory` for each trajectory, each in its own mode (e.g. the phases of the paper scenario).

    ``params`` and ``compiled`` build one :class:`Mechanism` per mode; ``split`` as for
    :func:`solve_trajectory`.
    """
    sp = as_split(split)
    mechs: dict[str, Mechanism] = {}
    out = []
    for tr in trajectories:
        if not isinstance(tr, Trajectory):
            raise InputError(f"solve_trajectories takes Trajectory objects (e.g. scenario.sample(rate)), "
                             f"got {type(tr).__name__}")
        m = mechs.setdefault(tr.mode.name, Mechanism(tr.mode, params, compiled=compiled))
        out.append(solve_trajectory(m, tr, split=sp))
    return out
