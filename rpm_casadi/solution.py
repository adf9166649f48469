"""Forces along a trajectory: inverse dynamics, then the force distribution, batched."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .distribution import distribute
from .errors import SingularityError, WorkspaceError
from .model.mechanism import Mechanism
from .model.parameters import Parameters
from .trajectories.trajectory import Trajectory

__all__ = ["ForceSolution", "solve_trajectory", "solve_trajectories"]


@dataclass(frozen=True)
class ForceSolution:
    """Actuator forces along one sampled motion of one mode.

    Attributes
    ----------
    trajectory : Trajectory           the motion (mode, t, q, qd, qdd)
    q4 : array, shape (N, 4)          base coordinates (theta, phi, x, z) [rad, rad, m, m]
    d : array, shape (N, 4)           actuator values [m, m, m, rad]
    tau : array, shape (N, n)         generalised forces in the mode's coordinates
    F : array, shape (N, 4)           actuator forces [N, N, N, N m]
    method : str                      distribution method
    weights : array, shape (4,)       diagonal of W
    """

    trajectory: Trajectory
    q4: np.ndarray
    d: np.ndarray
    tau: np.ndarray
    F: np.ndarray
    method: str
    weights: np.ndarray

    @property
    def mode(self):
        return self.trajectory.mode

    @property
    def t(self) -> np.ndarray:
        return self.trajectory.t

    def peaks(self) -> list[tuple[float, float, int]]:
        """Per actuator: (signed peak force, time [s], sample index) of the largest |f_i|."""
        out = []
        for i in range(4):
            k = int(np.argmax(np.abs(self.F[:, i])))
            out.append((float(self.F[k, i]), float(self.t[k]), k))
        return out


def solve_trajectory(
    trajectory: Trajectory,
    params: Parameters | None = None,
    *,
    weights=None,
    method: str = "pinv",
) -> ForceSolution:
    """Inverse dynamics and force distribution at every sample of ``trajectory``.

    Errors name the time of the offending sample: :class:`WorkspaceError` (out of
    reach) and :class:`SingularityError` (``J^T W^-1 J`` near singular).
    """
    mech = Mechanism(trajectory.mode, params)
    try:
        st = mech.state(trajectory.q, trajectory.qd, trajectory.qdd)
        dist = distribute(st.J, st.tau, method=method, weights=weights)
    except (WorkspaceError, SingularityError) as exc:
        if exc.index is None:
            raise
        msg = f"{trajectory.mode.name} motion at t = {trajectory.t[exc.index]:.6g} s: {exc}"
        if isinstance(exc, WorkspaceError):
            raise WorkspaceError(msg, limb=exc.limb, shortfall=exc.shortfall, index=exc.index) from None
        raise SingularityError(msg, condition_number=exc.condition_number, index=exc.index) from None
    return ForceSolution(
        trajectory=trajectory, q4=st.q4, d=st.d, tau=st.tau, F=dist.F,
        method=dist.method, weights=dist.weights,
    )


def solve_trajectories(trajectories, params: Parameters | None = None, **kwargs) -> list[ForceSolution]:
    """:func:`solve_trajectory` for each trajectory (e.g. the two parts of the paper scenario)."""
    return [solve_trajectory(t, params, **kwargs) for t in trajectories]
