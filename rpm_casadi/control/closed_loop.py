"""Closed-loop simulation: a :class:`~.tracking.TrackingController` on a plant that differs from its model.

The controller runs at ``rate`` [Hz]: at each sample time t_k it reads a measurement of the
plant's state, taken ``delay`` samples earlier, with seeded Gaussian noise of standard
deviation ``noise`` added to every coordinate of q [m or rad] and of qd [m/s or rad/s], and
the reference (q, qd, qdd of the motion at t_k). Its forces are held over [t_k, t_k+1) (zero-order
hold). The plant is the model ``M(q) qdd = J^T F - C qd - G`` with its own parameters (the
mismatch; ``payload`` adds mass to the platform), integrated by the shared RK4
(:func:`~rpm_casadi.simulation.rk4`) with ``substeps`` steps per sample. The open loop (the
same plant under the feedforward forces F_ff(t_k), the split of the model's inverse dynamics
at the reference, held over each sample) is simulated too
for comparison; it may leave the workspace, which ends it (:attr:`TrackFigures.diverged_at`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicHermiteSpline

from ..description.modes import Mode
from ..description.parameters import Parameters
from ..distribution.force_split import SplitLike
from ..errors import InputError, RpmError, SolverError
from ..logs import progress_bar
from ..mechanism import Mechanism, MechanismLike, as_mechanism
from ..model.forward_dynamics import forward_dynamics_function
from ..simulation import check_step_count, rk4
from ..trajectories.protocol import MotionLike, Scenario
from ..trajectories.trajectory import Trajectory
from .tracking import TrackingController

__all__ = ["PlantSetup", "TrackFigures", "TrackResult", "track"]


@dataclass(frozen=True, kw_only=True)
class PlantSetup:
    """How the simulated plant and its sensors differ from the controller's model.

    Attributes
    ----------
    params : Parameters or None     the plant's parameters (None: the model's)
    payload : float [kg]            mass added to the platform (>= 0)
    noise : float                   measurement noise std on q [m, rad] and qd [m/s, rad/s] (>= 0)
    delay : int                     measurement delay in controller samples (>= 0)
    substeps : int                  RK4 steps of the plant per controller sample (>= 1)
    seed : int                      seed of the noise
    """

    params: Parameters | None = None
    payload: float = 0.0
    noise: float = 0.0
    delay: int = 0
    substeps: int = 4
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("payload", "noise"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise InputError(f"{name} must be a finite number >= 0, got {v!r}")
        for name, low in (("delay", 0), ("substeps", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
                raise InputError(f"{name} must be an integer >= {low}, got {v!r}")

    def plant_params(self, model: Parameters) -> Parameters:
        """The plant's parameters: ``params`` (or the model's) with ``payload`` on the platform."""
        p = model if self.params is None else self.params
        return p if self.payload == 0 else p.replace(m_platform=p.m_platform + self.payload)


@dataclass(frozen=True, kw_only=True)
class TrackFigures:
    """The summary figures of one simulated loop.

    Attributes
    ----------
    error_max, error_rms : array, shape (n,)   max and RMS |q - q_ref| per coordinate [rad or m]
    feedback_share : float     max |F - F_ff| / max |F_ff| (F_ff the feedforward at the reference)
    saturated : int            samples whose feedback was scaled down or forces clipped
    diverged_at : float or None   time [s] the plant left the workspace (the loop ends there)
    """

    error_max: NDArray
    error_rms: NDArray
    feedback_share: float
    saturated: int
    diverged_at: float | None


@dataclass(frozen=True, kw_only=True)
class TrackResult:
    """A closed-loop (or open-loop) simulation at the controller's sample times.

    Attributes
    ----------
    mode : Mode
    t : array, shape (K,) [s]
    q_ref, qd_ref : array, shape (K, n)   the reference [rad, m; rad/s, m/s]
    q, qd : array, shape (K, n)           the plant's state
    F : array, shape (K, 4) [N, N, N, N m]   forces applied over [t_k, t_k+1) (the last repeats)
    F_ff : array, shape (K, 4)            the feedforward forces at the reference
    saturated : array of bool, shape (K,)
    closed_loop : bool
    figures : TrackFigures                 this loop's
    comparison : TrackFigures or None     the other loop's (the open loop's for a closed loop)
    """

    mode: Mode
    t: NDArray
    q_ref: NDArray
    qd_ref: NDArray
    q: NDArray
    qd: NDArray
    F: NDArray
    F_ff: NDArray
    saturated: NDArray
    closed_loop: bool
    figures: TrackFigures
    comparison: TrackFigures | None


def _loop(ctrl: TrackingController | None, F_ff: NDArray, plant: Mechanism, ref: tuple[NDArray, NDArray, NDArray],
          t: NDArray, setup: PlantSetup, progress: bool) -> tuple[NDArray, NDArray, NDArray, float | None]:
    """Simulate; the plant's states (K, 2n), the forces (K, 4), saturated (K,), divergence time."""
    n = plant.mode.dof
    fd = forward_dynamics_function(plant.params, plant.mode.name)
    K = len(t)
    X = np.full((K, 2 * n), np.nan)
    F = np.zeros((K, 4))
    sat = np.zeros(K, dtype=bool)
    X[0] = np.concatenate([ref[0][0], ref[1][0]])
    rng = np.random.default_rng(setup.seed)
    noise = rng.normal(0.0, setup.noise, size=(K, 2 * n)) if setup.noise > 0 else np.zeros((K, 2 * n))
    if ctrl is not None:
        ctrl.reset()

    held = np.zeros(4)  # the forces of the current sample (zero-order hold)

    def rhs(_t: float, x: NDArray) -> NDArray:
        qdd = np.asarray(fd(x[:n], x[n:], held)).reshape(-1)
        return np.concatenate([x[n:], qdd])

    diverged = None
    with progress_bar(K - 1, desc="track", progress=progress) as bar:
        for k in range(K):
            if ctrl is None:
                F[k] = F_ff[k]
            else:
                meas = X[max(k - setup.delay, 0)] + noise[k]
                ctrl.q[:], ctrl.qd[:] = meas[:n], meas[n:]
                ctrl.q_ref[:], ctrl.qd_ref[:], ctrl.qdd_ref[:] = ref[0][k], ref[1][k], ref[2][k]
                try:
                    F[k] = ctrl.step()
                except RpmError:  # the measured pose out of reach: the plant left the workspace
                    diverged = float(t[k])
                    break
                sat[k] = ctrl.saturated
            if k == K - 1:
                break
            held[:] = F[k]
            x = rk4(rhs, X[k], t[k:k + 2], setup.substeps)[-1]
            if not np.all(np.isfinite(x)):
                diverged = float(t[k + 1])
                break
            try:
                plant.check_reach(x[:n])
            except RpmError:
                diverged = float(t[k + 1])
                break
            X[k + 1] = x
            bar.update(1)
    return X, F, sat, diverged


def _reference(motion: MotionLike | Trajectory, rate: float,
               substeps: int) -> tuple[NDArray, tuple[NDArray, NDArray, NDArray]]:
    """The controller's sample times (K,) and the reference q, qd, qdd (K, n) there.

    A :class:`~rpm_casadi.Trajectory` (samples) is interpolated by cubic Hermite pieces: q from
    (q, qd), qd from (qd, qdd), qdd linearly.
    """
    if isinstance(motion, Trajectory):
        t0, duration = float(motion.t[0]), float(motion.t[-1] - motion.t[0])
    else:
        t0, duration = motion.t0, motion.duration
    K = int(math.floor(duration * rate + 1e-9)) + 1
    if K < 2:
        raise InputError(f"rate {rate:g} Hz gives fewer than 2 samples over {duration:g} s")
    check_step_count(K * substeps, "rate")
    t = t0 + np.arange(K) / rate
    if not isinstance(motion, Trajectory):
        return t, motion.evaluate(t)
    q = CubicHermiteSpline(motion.t, motion.q, motion.qd, axis=0)(t)
    qd = CubicHermiteSpline(motion.t, motion.qd, motion.qdd, axis=0)(t)
    qdd = np.stack([np.interp(t, motion.t, motion.qdd[:, j]) for j in range(motion.qdd.shape[1])], axis=1)
    return t, (q, qd, qdd)


def _figures(q: NDArray, q_ref: NDArray, F: NDArray, F_ff: NDArray, sat: NDArray,
             diverged: float | None) -> TrackFigures:
    ok = np.all(np.isfinite(q), axis=1)
    e = np.abs(q[ok] - q_ref[ok])
    share = float(np.max(np.abs(F[ok] - F_ff[ok])) / max(float(np.max(np.abs(F_ff))), 1e-300))
    return TrackFigures(error_max=e.max(axis=0), error_rms=np.sqrt(np.mean(e**2, axis=0)), feedback_share=share,
                        saturated=int(np.count_nonzero(sat)), diverged_at=diverged)


def track(mech: MechanismLike, motion: MotionLike | Trajectory, *, split: SplitLike = None,
          controller: TrackingController | None = None, plant: PlantSetup | None = None, rate: float = 1000.0,
          closed_loop: bool = True, compare: bool = True, params: Parameters | None = None,
          progress: bool = False) -> TrackResult:
    """Simulate a :class:`TrackingController` following ``motion`` on a mismatched plant.

    Parameters
    ----------
    mech : Mechanism or str
        The controller's model (a mode name: built with ``params``).
    motion : MotionLike or Trajectory
        The reference, one mode (the mechanism's); a :class:`~rpm_casadi.Scenario` is refused.
        Samples (a Trajectory, e.g. a CSV) are interpolated (:func:`_reference`).
    split : ForceSplit or str, optional
        The controller's split (used when ``controller`` is None).
    controller : TrackingController, optional
        The controller (default: ``TrackingController(mech, split, dt=1/rate)``, the default gains);
        its model is the feedforward's, its ``dt`` should be ``1/rate``.
    plant : PlantSetup, optional
        Plant parameters, payload, noise, delay, RK4 substeps, seed (default: the exact model).
    rate : float [Hz]
        Controller sample rate.
    closed_loop : bool
        False: simulate the open loop (feedforward only) as the main result.
    compare : bool
        Also simulate the other loop and report its figures (:attr:`TrackResult.comparison`).
    progress : bool
        A progress bar on a terminal.

    Raises
    ------
    InputError
        A motion of another mode or several phases, a bad rate or setup.
    SolverError
        The closed loop left the workspace.
    """
    m = as_mechanism(mech, params=params)
    if isinstance(motion, Scenario) or getattr(motion, "mode", None) is None:
        raise InputError("track follows one motion of one mode; a scenario across the switch is not supported yet")
    mode = motion.mode
    if mode is None or mode.name != m.mode.name:
        raise InputError(f"the motion is in mode {getattr(mode, 'name', None)}, the mechanism in {m.mode.name}")
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise InputError(f"rate must be a positive number [Hz], got {rate!r}")
    setup = plant if plant is not None else PlantSetup()
    t, ref = _reference(motion, rate, setup.substeps)
    ctrl = controller if controller is not None else TrackingController(m, split, dt=1.0 / rate)
    if ctrl.mechanism.mode.name != m.mode.name:
        raise InputError(f"the controller works in {ctrl.mechanism.mode.name}, the mechanism in {m.mode.name}")
    F_ff = ctrl.mechanism.distribute(ref[0], ref[1], ref[2], split=ctrl.split).F
    pm = Mechanism(m.mode, setup.plant_params(m.params), compiled=False)
    main, other = (ctrl, None) if closed_loop else (None, ctrl)
    X, F, sat, div = _loop(main, F_ff, pm, ref, t, setup, progress)
    if div is not None and closed_loop:
        raise SolverError(f"the closed loop left the workspace at t = {div:.6g} s; lower the mismatch or "
                          "raise the gains")
    n = m.mode.dof
    figs = _figures(X[:, :n], ref[0], F, F_ff, sat, div)
    other_figs = None
    if compare:
        X2, F2, sat2, div2 = _loop(other, F_ff, pm, ref, t, setup, progress)
        other_figs = _figures(X2[:, :n], ref[0], F2, F_ff, sat2, div2)
    return TrackResult(mode=m.mode, t=t, q_ref=ref[0], qd_ref=ref[1], q=X[:, :n], qd=X[:, n:], F=F, F_ff=F_ff,
                       saturated=sat, closed_loop=closed_loop, figures=figs, comparison=other_figs)
