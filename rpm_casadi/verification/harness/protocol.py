"""The paper's own check (Sect. 4.5), with the full-coordinate model in ADAMS's place.

Inputs, as the paper gave ADAMS: the motion of actuators 1-3 (``d_123(t)`` with its
rates and accelerations, from the project model) and the model's ``f4(t)``. The
independent model then

1. finds the platform pose from ``d_123`` alone: Newton on ``d_123(q4) = d*`` and the
   reconfigurable constraint ``w . v = 0`` (4 equations in q4, body positions from the
   closed-form IK, Jacobian ``[J4_123; c]`` from the body velocities), started from the
   neighbouring sample's pose;
2. finds the rates and accelerations from ``dd_123`` and the joint constraints:
   ``[J4_123; c] q4d = [dd_123; 0]`` and ``[J4_123; c] q4dd = [ddd_123 - B Vdot0; -(a_g Vdot0 + gamma_g)]``
   (``Vdot0``: body accelerations at ``q4dd = 0``), least squares;
3. recovers ``f1-f3`` from the admissible virtual powers with ``f4`` imposed:
   ``Z^T J4_123^T f_123 = Z^T (tau4 - J4_4^T f4)`` (3 x 3; at the switch, where Z = I,
   4 x 3 by least squares, whose residual is reported).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ...description.modes import Mode
from ...description.parameters import Parameters
from ...errors import SolverError
from ...mechanism import Mechanism
from ..independent.motion import mode_motion
from ..independent.multibody import SWITCH_TOL, FullCoordinateModel, orthogonal_complement

__all__ = ["ProtocolResult", "actuator_motion", "adams_protocol"]


@dataclass(frozen=True)
class ProtocolResult:
    """F (N, 4): recovered f1-f3 with the imposed f4; pose_error (N,) max |q4 - q4_motion|;
    imbalance (N,) least-squares residual of step 3 (0 unless at the switch) [N, N m];
    condition_number (N,) of the 3-actuator system of step 3. It grows without bound as a
    1R2T motion nears the switch: there d3 is even in x, so d1-d3 cannot fix x (d4 does),
    and the recovered f1-f3 lose ``log10(cond)`` digits -- a limit of the paper's protocol,
    not of the model."""

    F: np.ndarray
    pose_error: np.ndarray
    imbalance: np.ndarray
    condition_number: np.ndarray


def actuator_motion(mode: str | Mode, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike,
                    params: Parameters | None = None) -> tuple[np.ndarray, ...]:
    """The model's actuator motion d, dd/dt, d^2d/dt^2 (N, 4) each (CasADi, from rpm_casadi.model)."""
    mech = Mechanism(mode, params)
    s = mech.symbolic
    d_dot = ca.jtimes(s.d, s.q, s.qd)
    d_ddot = ca.jtimes(d_dot, s.q, s.qd) + ca.jtimes(d_dot, s.qd, s.qdd)
    f = ca.Function("actuator_motion", [s.q, s.qd, s.qdd], [s.d, d_dot, d_ddot])
    out = f(np.atleast_2d(q).T, np.atleast_2d(qd).T, np.atleast_2d(qdd).T)
    return tuple(np.asarray(o).T for o in out)


def _position_residual(fc: FullCoordinateModel, q4: np.ndarray, d_star: np.ndarray) -> np.ndarray:
    P = fc.poses(q4)
    g = fc.constraints.residual(P)[:, fc.constraints.reconfigurable]
    return np.concatenate([P.d[:, :3] - d_star, g[:, None]], axis=1)


#: Largest accepted residual of the pose solve, max |d_123(q4) - d*| [m] and |w . v| [-].
POSE_TOL = 1e-9
#: The pose solve iterates at each sample until Newton's step no longer changes the pose [rad, m]:
#: a small residual is not enough, since near the switch the constraint w . v is already tiny
#: at a pose still off by 1e-8 (and the forces recovered in step 3 amplify any pose error).
_STEP_TARGET = 1e-15


def adams_protocol(fc: FullCoordinateModel, mode: str | Mode, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                   F_model: np.ndarray, params: Parameters | None = None,
                   iterations: int = 100) -> ProtocolResult:
    """Run the protocol on a sampled motion (N >= 2 samples); see the module docstring.

    The pose solve (step 1) iterates Newton's method at most ``iterations`` times, until the
    step no longer changes the pose, and checks the residual against :data:`POSE_TOL`. At
    the switch configuration the constraint gradient ``c`` vanishes, so there Newton
    converges only linearly (the error about halves per step): from the neighbouring sample
    of a coarsely sampled motion this takes tens of steps rather than a handful.
    """
    d, dd, ddd = actuator_motion(mode, q, qd, qdd, params)
    truth = mode_motion(mode, q, qd, qdd).q4          # only to seed and to score the pose solve
    N = len(truth)
    guess = np.empty_like(truth)
    guess[1:], guess[0] = truth[:-1], truth[1]        # the neighbouring sample's pose
    q4 = guess.copy()
    r = _position_residual(fc, q4, d[:, :3])
    active = np.ones(N, dtype=bool)
    for _ in range(iterations):
        todo = np.flatnonzero(active)
        if todo.size == 0:
            break
        z4 = np.zeros((todo.size, 4))
        _, _, J4, c = fc.generalised(fc.kinematics("4DOF", q4[todo], z4, z4))
        Jac = np.concatenate([J4[:, :3], c[:, None]], axis=1)      # d(d_123, w . v)/dq4
        step = np.stack([np.linalg.lstsq(Jac[k], -r[i], rcond=1e-14)[0] for k, i in enumerate(todo)])
        q4[todo] += step
        r[todo] = _position_residual(fc, q4[todo], d[todo, :3])
        active[todo[np.max(np.abs(step), axis=1) <= _STEP_TARGET]] = False
    worst = np.max(np.abs(r), axis=1)
    if np.max(worst) > POSE_TOL:
        k = int(np.argmax(worst))
        raise SolverError(f"protocol: the pose solve from d1-d3 did not converge at sample {k} of {N} (residual "
                          f"{worst[k]:.3g} > {POSE_TOL:g} after {iterations} Newton steps from the neighbouring "
                          "sample's pose)")
    # Rates and accelerations from the imposed actuator motion and the joint rows.
    z = np.zeros((N, 4))
    km0 = fc.kinematics("4DOF", q4, z, z)
    _, _, J4, c = fc.generalised(km0)
    Lhs = np.concatenate([J4[:, :3], c[:, None]], axis=1)
    q4d = np.stack([np.linalg.lstsq(Lhs[k], np.append(dd[k, :3], 0.0), rcond=1e-12)[0] for k in range(N)])
    km1 = fc.kinematics("4DOF", q4, q4d, z)
    B = fc.actuator_map(N)
    a_g = km1.A[:, fc.constraints.reconfigurable]
    gamma_g = fc.constraints.drift(km1.poses, km1.V)[:, fc.constraints.reconfigurable]
    rhs = np.concatenate([ddd[:, :3] - np.einsum("nak,nk->na", B, km1.Vdot)[:, :3],
                          -(np.einsum("nk,nk->n", a_g, km1.Vdot) + gamma_g)[:, None]], axis=1)
    q4dd = np.stack([np.linalg.lstsq(Lhs[k], rhs[k], rcond=1e-12)[0] for k in range(N)])
    km = fc.kinematics("4DOF", q4, q4d, q4dd)
    _, tau4, J4, c = fc.generalised(km)
    F = np.zeros((N, 4))
    F[:, 3] = F_model[:, 3]
    imbalance, cond = np.zeros(N), np.zeros(N)
    b = tau4 - J4[:, 3, :] * F_model[:, 3:4]
    at_switch = np.linalg.norm(c, axis=1) <= SWITCH_TOL
    Z = np.zeros((N, 4, 3))
    if (~at_switch).any():
        Z[~at_switch] = orthogonal_complement(c[~at_switch])
    for k in range(N):
        Zk = np.eye(4) if at_switch[k] else Z[k]
        Ak = Zk.T @ J4[k, :3].T
        sol, *_ = np.linalg.lstsq(Ak, Zk.T @ b[k], rcond=None)
        F[k, :3] = sol
        imbalance[k] = np.max(np.abs(Ak @ sol - Zk.T @ b[k]))
        cond[k] = np.linalg.cond(Ak)
    return ProtocolResult(F=F, pose_error=np.max(np.abs(q4 - truth), axis=1), imbalance=imbalance,
                          condition_number=cond)
