"""Forward simulation of the verification: feedforward forces plus a weak PD, on the shared RK4.

The tracking itself is :func:`rpm_casadi.simulation.track` (the control law, the gains
:data:`DEFAULT_WN`, :data:`DEFAULT_ZETA` and the integrator are described there). What the
verification adds is the plant and the feedforward: by default the plant is the
**full-coordinate model** (:meth:`.multibody.FullCoordinateModel.reduced`: its bodies projected on
the mode's motions), so the project model's forces are tried on a mechanism that shares no code
with it; ``plant="model"`` uses the project's own CasADi model instead (fast, a check of the
integrator and of ``J^T F = tau`` only). The feedforward is the project model's forces of the
chosen method (:func:`.model_forces.model_forces`) at the time of each RK4 stage.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...description import Parameters, check_weights
from ...distribution.closed_form import DEFAULT_COND_MAX
from ...distribution.force_split import ForceSplit
from ...errors import InputError
from ...mechanism import Mechanism
from ...simulation.track import DEFAULT_WN, DEFAULT_ZETA, track
from ...trajectories import QuinticMotion
from ..independent.multibody import FullCoordinateModel
from .model_forces import model_forces

__all__ = ["DEFAULT_WN", "DEFAULT_ZETA", "SimulationResult", "simulate"]


@dataclass(frozen=True)
class SimulationResult:
    """One simulated motion.

    t : (K+1,) [s]; q, qd : (K+1, n) simulated state; q_ref : (K+1, n) the motion;
    F_ff, F_fb : (K+1, 4) feedforward and feedback forces at the step times;
    tracking_error : max |q - q_ref| per coordinate (n,) [rad or m];
    feedback_share : max |F_fb| / max |F_ff| (0 open loop).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_ref: np.ndarray
    F_ff: np.ndarray
    F_fb: np.ndarray
    tracking_error: np.ndarray
    feedback_share: float
    closed_loop: bool
    plant: str


def simulate(motion: QuinticMotion, *, params: Parameters | None = None, method: str = "pinv",
             weights: ArrayLike | None = None, steps: int = 200, feedback: bool = True, plant: str = "full-coordinate",
             wn: float = DEFAULT_WN, zeta: float = DEFAULT_ZETA, plant_params: Parameters | None = None,
             cond_max: float = DEFAULT_COND_MAX) -> SimulationResult:
    """Simulate ``motion`` (a QuinticMotion) with RK4 in ``steps`` equal steps.

    ``plant_params`` (default ``params``) lets the plant differ from the model that
    computes the feedforward, to see the feedback take up a wrong model. ``cond_max`` is
    passed to the model's forces (:func:`.model_forces.model_forces`) and the feedback split.
    """
    if not (isinstance(steps, int) and steps >= 1):
        raise InputError(f"steps must be a positive integer, got {steps!r}")
    if plant not in ("full-coordinate", "model"):
        raise InputError(f"plant must be 'full-coordinate' or 'model', got {plant!r}")
    w = check_weights(weights)
    mode = motion.mode
    mech = Mechanism(mode, params)
    pp = plant_params if plant_params is not None else mech.params
    if plant == "full-coordinate":
        fc = FullCoordinateModel(pp)

        def dynamics(q: NDArray, qd: NDArray) -> tuple[NDArray, NDArray, NDArray]:
            Mq, hq, Jq = fc.reduced(mode, q, qd)
            return Mq[0], hq[0], Jq[0]
    else:
        pm = Mechanism(mode, pp)

        def dynamics(q: NDArray, qd: NDArray) -> tuple[NDArray, NDArray, NDArray]:
            return pm.mass_matrix(q), pm.coriolis(q, qd) + pm.gravity(q), pm.jacobian(q)

    def feedforward(t: ArrayLike) -> NDArray:
        q, qd, qdd = motion.evaluate(t)
        return model_forces(mode, q, qd, qdd, method=method, weights=w, params=mech.params, cond_max=cond_max)

    r = track(mech, motion, split=ForceSplit(weights=weights, cond_max=cond_max), steps=steps, feedback=feedback,
              wn=wn, zeta=zeta, feedforward=feedforward, plant=dynamics)
    return SimulationResult(t=r.t, q=r.q, qd=r.qd, q_ref=r.q_ref, F_ff=r.F_ff, F_fb=r.F_fb,
                            tracking_error=r.tracking_error, feedback_share=r.feedback_share,
                            closed_loop=r.closed_loop, plant=plant)
