"""Forward simulation: feedforward forces plus a weak PD, fixed-step RK4.

The plant integrates ``M(q) qdd = J(q)^T F - h(q, qd)`` (``h = C qd + G``) in the mode's
coordinates. By default the plant is the **full-coordinate model**
(:meth:`.multibody.FullCoordinateModel.reduced`: its bodies projected on the mode's
motions), so the project model's forces are tried on a mechanism that shares no code
with it; ``plant="model"`` uses the project's own CasADi model instead (fast, a check of
the integrator and of ``J^T F = tau`` only).

Control: ``F = F_ff(t) + F_fb``, with ``F_ff`` the project model's forces of the chosen
method at the time of each RK4 stage, and a weak PD on the pose error
``e = q - q_ref(t)``::

    tau_fb = -M0 (wn^2 e + 2 zeta wn de/dt),   F_fb = pinv split of tau_fb (same W)

``M0`` is the model's mass matrix at the start pose; ``wn`` and ``zeta`` default to
:data:`DEFAULT_WN` [rad/s] and :data:`DEFAULT_ZETA` (critically damped; the gains are weak,
they only stop the drift of a force-driven mechanism). The plant sees only ``J^T F``, so how ``tau_fb`` is split
changes nothing in the motion; the pinv split (its smallest ``F^T W F``) is what the
reported feedback share measures. When the feedforward is right, the feedback share
``max |F_fb| / max |F_ff|`` is small (discretisation only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...description import check_weights
from ...distribution.closed_form import DEFAULT_COND_MAX
from ...distribution.force_split import ForceSplit
from ...errors import InputError
from ...mechanism import Mechanism, distribute
from ..independent.multibody import FullCoordinateModel
from .model_forces import model_forces

__all__ = ["DEFAULT_WN", "DEFAULT_ZETA", "SimulationResult", "simulate"]

#: PD natural frequency [rad/s] and damping ratio.
DEFAULT_WN = 2 * math.pi * 5.0
DEFAULT_ZETA = 1.0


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


def simulate(motion, *, params=None, method: str = "pinv", weights=None, steps: int = 200,
             feedback: bool = True, plant: str = "full-coordinate", wn: float = DEFAULT_WN,
             zeta: float = DEFAULT_ZETA, plant_params=None, cond_max: float = DEFAULT_COND_MAX) -> SimulationResult:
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
    n = mode.dof
    h = motion.duration / steps
    t = motion.t0 + h * np.arange(steps + 1)
    t_stage = np.concatenate([t, t[:-1] + h / 2])
    q_all, qd_all, qdd_all = motion.evaluate(t_stage)
    F_all = model_forces(mode, q_all, qd_all, qdd_all, method=method, weights=w, params=mech.params,
                         cond_max=cond_max)
    ff = {round(float(tt) / h * 2): F for tt, F in zip(t_stage - motion.t0, F_all)}

    M0 = mech.mass_matrix(q_all[0])
    if plant == "full-coordinate":
        fc = FullCoordinateModel(pp)

        def dynamics(q, qd):
            Mq, hq, Jq = fc.reduced(mode, q, qd)
            return Mq[0], hq[0], Jq[0]
    else:
        pm = Mechanism(mode, pp)

        def dynamics(q, qd):
            return pm.mass_matrix(q), pm.coriolis(q, qd) + pm.gravity(q), pm.jacobian(q)

    def control(k2: int, q, qd):
        F_ff = ff[k2]
        if not feedback:
            return F_ff, np.zeros(4)
        qr, qdr, _ = motion.evaluate([motion.t0 + k2 * h / 2])
        tau = -M0 @ (wn**2 * (q - qr[0]) + 2 * zeta * wn * (qd - qdr[0]))
        F_fb = distribute(mech.jacobian(q)[None], tau[None], split=ForceSplit(weights=w, cond_max=cond_max)).F
        return F_ff, F_fb[0]

    def rhs(k2, x):
        q, qd = x[:n], x[n:]
        Mq, hq, Jq = dynamics(q, qd)
        F_ff, F_fb = control(k2, q, qd)
        return np.concatenate([qd, np.linalg.solve(Mq, Jq.T @ (F_ff + F_fb) - hq)]), F_ff, F_fb

    x = np.concatenate([q_all[0], qd_all[0]])
    X = np.zeros((steps + 1, 2 * n))
    Fff, Ffb = np.zeros((steps + 1, 4)), np.zeros((steps + 1, 4))
    X[0] = x
    for k in range(steps):
        k1, Fff[k], Ffb[k] = rhs(2 * k, x)
        k2, _, _ = rhs(2 * k + 1, x + 0.5 * h * k1)
        k3, _, _ = rhs(2 * k + 1, x + 0.5 * h * k2)
        k4, _, _ = rhs(2 * k + 2, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if not np.all(np.isfinite(x)):
            raise InputError(f"the simulation diverged at t = {t[k + 1]:.6g} s")
        X[k + 1] = x
    _, Fff[-1], Ffb[-1] = rhs(2 * steps, x)
    q_ref = motion.evaluate(t)[0]
    share = float(np.max(np.abs(Ffb)) / np.max(np.abs(Fff)))
    return SimulationResult(
        t=t, q=X[:, :n], qd=X[:, n:], q_ref=q_ref, F_ff=Fff, F_fb=Ffb,
        tracking_error=np.max(np.abs(X[:, :n] - q_ref), axis=0), feedback_share=share,
        closed_loop=feedback, plant=plant,
    )
