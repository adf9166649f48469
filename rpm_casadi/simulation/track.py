"""Tracking a motion: feedforward forces plus a weak PD, on the shared RK4 (:func:`~.integrate.rk4`).

The plant integrates ``M(q) qdd = J(q)^T F - h(q, qd)`` (``h = C qd + G``) in the mode's
coordinates. By default the plant is the mechanism's own model; ``plant=`` takes any other
``(q, qd) -> (M, h, J)`` (the verification passes a full-coordinate model that shares no code
with it, or a model with other parameters, to see the feedback take up the difference).

Control: ``F = F_ff(t) + F_fb``, with ``F_ff`` the feedforward forces at the time of each RK4
stage and a weak PD on the pose error ``e = q - q_ref(t)``::

    tau_fb = -M0 (wn^2 e + 2 zeta wn de/dt),   F_fb = pinv split of tau_fb (the split's weights W)

``M0`` is the model's mass matrix at the start pose; ``wn`` and ``zeta`` default to
:data:`DEFAULT_WN` [rad/s] and :data:`DEFAULT_ZETA` (critically damped; the gains are weak, they
only stop the drift of a force-driven mechanism, which is unstable open loop). The plant sees
only ``J^T F``, so how ``tau_fb`` is split changes nothing in the motion; the pinv split (its
smallest ``F^T W F``) is what the reported feedback share ``max |F_fb| / max |F_ff|`` measures:
small when the feedforward is right (discretisation only).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..description.parameters import Parameters
from ..distribution.force_split import ForceSplit, SplitLike, as_split
from ..errors import InputError, SolverError
from ..mechanism.distribute import distribute
from ..mechanism.mechanism import Mechanism
from ..mechanism.resolve import MechanismLike, as_mechanism
from ..trajectories.protocol import MotionLike
from .integrate import check_step_count, rk4

__all__ = ["DEFAULT_WN", "DEFAULT_ZETA", "Plant", "Tracking", "track"]

#: PD natural frequency [rad/s] and damping ratio of :func:`track`.
DEFAULT_WN = 2 * math.pi * 5.0
DEFAULT_ZETA = 1.0

#: A plant: ``(q (n,), qd (n,)) -> (M (n, n), h (n,), J (4, n))`` with ``M qdd = J^T F - h``.
Plant = Callable[[NDArray, NDArray], tuple[NDArray, NDArray, NDArray]]
#: A feedforward: times t (K,) [s] -> forces (K, 4) [N, N, N, N m].
Feedforward = Callable[[NDArray], NDArray]


@dataclass(frozen=True, kw_only=True)
class Tracking:
    """A tracked motion at the step times.

    Attributes
    ----------
    t : array, shape (K+1,) [s]
    q, qd : array, shape (K+1, n)        the simulated state [rad, m; rad/s, m/s]
    q_ref : array, shape (K+1, n)        the motion's poses
    F_ff, F_fb : array, shape (K+1, 4)   feedforward and feedback forces [N, N, N, N m]
    tracking_error : array, shape (n,)   max |q - q_ref| per coordinate [rad or m]
    feedback_share : float               max |F_fb| / max |F_ff| (0 open loop)
    closed_loop : bool
    """

    t: NDArray
    q: NDArray
    qd: NDArray
    q_ref: NDArray
    F_ff: NDArray
    F_fb: NDArray
    tracking_error: NDArray
    feedback_share: float
    closed_loop: bool


def _pinv_split(J: NDArray, tau: NDArray, split: ForceSplit) -> NDArray:
    """The pinv split (the split's weights and conditioning limit) of tau (N, n) at J (N, 4, n) -> (N, 4)."""
    pinv = split if split.method == "pinv" and not split.bounded else ForceSplit(
        "pinv", weights=split.weights, cond_max=split.cond_max)
    return distribute(J, tau, split=pinv).F


def _check(m: Mechanism, motion: MotionLike, s: ForceSplit, steps: int, wn: float, zeta: float,
           own_feedforward: bool) -> int:
    """The checked step count (and the other inputs of :func:`track` checked)."""
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise InputError(f"steps must be a positive integer, got {steps!r}")
    check_step_count(int(steps), "steps")
    for name, v in (("wn", wn), ("zeta", zeta)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise InputError(f"{name} must be a positive finite number, got {v!r}")
    if motion.mode is None or motion.mode.name != m.mode.name:
        raise InputError(f"the motion is in mode {getattr(motion.mode, 'name', None)}, the mechanism in {m.mode.name}")
    if own_feedforward and s.method != "pinv":
        raise InputError(f"the default feedforward of track is the pinv split; for {s.method!r} give feedforward=")
    return int(steps)


def _model_plant(mech: Mechanism) -> Plant:
    def plant(q: NDArray, qd: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        return mech.mass_matrix(q), mech.coriolis(q, qd) + mech.gravity(q), mech.jacobian(q)
    return plant


def track(mech: MechanismLike, motion: MotionLike, *, split: SplitLike = None, steps: int = 200,
          feedback: bool = True, wn: float = DEFAULT_WN, zeta: float = DEFAULT_ZETA,
          feedforward: Feedforward | None = None, plant: Plant | None = None,
          params: Parameters | None = None) -> Tracking:
    """Simulate tracking ``motion`` with feedforward + PD forces, RK4 in ``steps`` equal steps.

    Parameters
    ----------
    mech : Mechanism, str or Mode
        The model of the feedforward and of the PD's mass matrix (a mode name: built with ``params``).
    motion : MotionLike
        The reference (``mode`` the mechanism's; ``evaluate`` at the step and half-step times).
    split : ForceSplit or str, optional
        Its weights W split the PD correction (pinv); the default feedforward is the pinv split
        of the model's inverse dynamics with them (only ``pinv``: for another method give
        ``feedforward``).
    steps : int
        RK4 steps over the motion's duration (at most :data:`~.integrate.MAX_STEPS`).
    feedback : bool
        False: open loop (feedforward only).
    wn : float [rad/s]; zeta : float
        PD natural frequency and damping ratio (positive, finite).
    feedforward : callable, optional
        ``F_ff(t) -> (K, 4)`` at times t (K,) [s].
    plant : callable, optional
        The simulated mechanism ``(q, qd) -> (M, h, J)``; default the model of ``mech``.
    params : Parameters, optional
        With a mode name.

    Returns
    -------
    Tracking

    Raises
    ------
    InputError
        Bad steps, gains, or a method other than pinv without ``feedforward``.
    SolverError
        The simulation diverged.
    """
    m = as_mechanism(mech, params=params)
    s = as_split(split)
    steps = _check(m, motion, s, steps, wn, zeta, feedforward is None)
    n = m.mode.dof
    h = motion.duration / steps
    t = motion.t0 + h * np.arange(steps + 1)
    t_stage = np.concatenate([t, t[:-1] + h / 2])
    q_all, qd_all, qdd_all = motion.evaluate(t_stage)
    if feedforward is None:
        F_all = _pinv_split(m.jacobian(q_all), m.inverse_dynamics(q_all, qd_all, qdd_all), s)
    else:
        F_all = np.asarray(feedforward(t_stage), dtype=float)
        if F_all.shape != (len(t_stage), 4):
            raise InputError(f"feedforward(t) must return shape ({len(t_stage)}, 4), got {F_all.shape}")
    ff = {round(float(tt) / h * 2): F for tt, F in zip(t_stage - motion.t0, F_all, strict=True)}
    M0 = m.mass_matrix(q_all[0])
    dynamics = _model_plant(m) if plant is None else plant

    def stage(tt: float) -> int:
        return round((tt - motion.t0) / h * 2)

    def control(k2: int, q: NDArray, qd: NDArray) -> tuple[NDArray, NDArray]:
        F_ff = ff[k2]
        if not feedback:
            return F_ff, np.zeros(4)
        qr, qdr, _ = motion.evaluate(np.array([motion.t0 + k2 * h / 2]))
        tau = -M0 @ (wn**2 * (q - qr[0]) + 2 * zeta * wn * (qd - qdr[0]))
        return F_ff, _pinv_split(m.jacobian(q)[None], tau[None], s)[0]

    def rhs(tt: float, x: NDArray) -> NDArray:
        q, qd = x[:n], x[n:]
        Mq, hq, Jq = dynamics(q, qd)
        F_ff, F_fb = control(stage(tt), q, qd)
        return np.concatenate([qd, np.linalg.solve(Mq, Jq.T @ (F_ff + F_fb) - hq)])

    X = rk4(rhs, np.concatenate([q_all[0], qd_all[0]]), t, on_step=_finite)
    Fff, Ffb = np.zeros((steps + 1, 4)), np.zeros((steps + 1, 4))
    for k in range(steps + 1):
        Fff[k], Ffb[k] = control(2 * k, X[k, :n], X[k, n:])
    q_ref = motion.evaluate(t)[0]
    share = float(np.max(np.abs(Ffb)) / np.max(np.abs(Fff)))
    return Tracking(t=t, q=X[:, :n], qd=X[:, n:], q_ref=q_ref, F_ff=Fff, F_fb=Ffb,
                    tracking_error=np.max(np.abs(X[:, :n] - q_ref), axis=0), feedback_share=share,
                    closed_loop=feedback)


def _finite(k: int, tk: float, x: NDArray) -> None:
    if not np.all(np.isfinite(x)):
        raise SolverError(f"the simulation diverged at t = {tk:.6g} s")
