"""Closed-loop simulation: a :class:`~.tracking.TrackingController` on a plant that differs from its model.

The controller runs at ``rate`` [Hz]: at each sample time t_k it reads a measurement of the
plant's state, taken ``delay`` samples earlier, with seeded Gaussian noise of standard
deviation ``noise`` added to every coordinate of q [m or rad] and of qd [m/s or rad/s], and
the reference (q, qd, qdd of the motion at t_k). Its forces are held over [t_k, t_k+1) (zero-order
hold). The plant is the model ``M(q) qdd = J^T F - C qd - G`` with its own parameters (the
mismatch; ``payload`` adds mass to the platform), optionally behind its own drives (friction,
rotor inertia and torque limits the controller's model lacks, :mod:`.plant`), integrated by the
shared RK4 (:func:`~rpm_casadi.simulation.rk4`) with ``substeps`` steps per sample. The open loop
(the same plant under the feedforward forces F_ff(t_k), the split of the model's inverse dynamics
at the reference, held over each sample) is simulated too for comparison; it may leave the
workspace, which ends it (:attr:`TrackFigures.diverged_at`).

A :class:`~rpm_casadi.Scenario` (1R2T, the switch, 2R1T) is followed phase by phase: in each
phase a controller of that phase's mode controls that mode's three coordinates; the plant's
state at the end of a phase (at rest at the switch configuration, up to the tracking error) is
carried into the next mode's coordinates (:func:`carry_state`); the instant shared by two
phases belongs to the later one (:class:`~rpm_casadi.Scenario`), and the reconfigurable joint's
reaction of every sample is reported (:attr:`TrackResult.reaction`, docs/control.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import overload

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicHermiteSpline

from ..description.modes import Mode, get_mode
from ..description.parameters import Parameters
from ..distribution.force_split import ForceSplit, SplitLike, check_reserve
from ..distribution.zero_reaction import EPS_GRAD
from ..drives.model import Drives
from ..errors import InputError, RpmError, SolverError
from ..logs import progress_bar
from ..mechanism import Mechanism, MechanismLike, as_mechanism
from ..model.forward_dynamics import forward_dynamics_function
from ..simulation import check_step_count, rk4
from ..trajectories.protocol import MotionLike, Scenario
from ..trajectories.trajectory import Trajectory
from .plant import drive_plant_function
from .tracking import TrackingController

__all__ = ["PlantSetup", "SampledMotion", "ScenarioTrackResult", "SwitchRecord", "TrackFigures", "TrackResult",
           "carry_state", "reserve_used", "sampled_motion", "track"]


@dataclass(frozen=True, kw_only=True)
class PlantSetup:
    """How the simulated plant and its sensors differ from the controller's model.

    Attributes
    ----------
    params : Parameters or None     the plant's parameters (None: the model's)
    payload : float [kg]            mass added to the platform (>= 0)
    drives : Drives or None         the plant's drives (friction, rotor inertia, torque limits; :mod:`.plant`);
                                    None: the commanded forces act as they are
    noise : float                   measurement noise std on q [m, rad] and qd [m/s, rad/s] (>= 0)
    delay : int                     measurement delay in controller samples (>= 0)
    substeps : int                  RK4 steps of the plant per controller sample (>= 1)
    seed : int                      seed of the noise
    """

    params: Parameters | None = None
    payload: float = 0.0
    drives: Drives | None = None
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
        if self.drives is not None and not isinstance(self.drives, Drives):
            raise InputError(f"drives must be a Drives (see load_drives), got {type(self.drives).__name__}")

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
    feedback_share : float     max |F_cmd - F_ff| / max |F_ff| (F_ff the feedforward at the reference)
    saturated : int            samples whose feedback was scaled down, forces clipped or a drive at its limit
    diverged_at : float or None   time [s] the plant left the workspace (the loop ends there)
    reserve_used : float or None  share of the planning reserve the applied commands (and motor torques) used
                                  (:func:`reserve_used`; None without a reserve or without bounds)
    """

    error_max: NDArray
    error_rms: NDArray
    feedback_share: float
    saturated: int
    diverged_at: float | None
    reserve_used: float | None = None


@dataclass(frozen=True, kw_only=True)
class TrackResult:
    """A closed-loop (or open-loop) simulation of one mode at the controller's sample times.

    Attributes
    ----------
    mode : Mode
    t : array, shape (K,) [s]
    q_ref, qd_ref : array, shape (K, n)   the reference [rad, m; rad/s, m/s]
    q, qd : array, shape (K, n)           the plant's state
    F : array, shape (K, 4) [N, N, N, N m]   forces the plant's actuators receive over [t_k, t_k+1)
                                          (the last repeats); with drives, at t_k
    F_cmd : array, shape (K, 4)           the controller's (or the open loop's) command
    F_ff : array, shape (K, 4)            the feedforward forces at the reference
    saturated : array of bool, shape (K,)
    reaction : array, shape (K,) [N m]    the reconfigurable joint's load on the plant at t_k under F
                                          (inf: loaded at the switch configuration, where it cannot carry it)
    tm, w : array, shape (K, 4) or None   with plant drives: motor torques [N m] and speeds [rad/s] at t_k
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
    F_cmd: NDArray
    F_ff: NDArray
    saturated: NDArray
    reaction: NDArray
    tm: NDArray | None
    w: NDArray | None
    closed_loop: bool
    figures: TrackFigures
    comparison: TrackFigures | None


@dataclass(frozen=True, kw_only=True)
class SwitchRecord:
    """What happened at one mode change of a tracked scenario.

    Attributes
    ----------
    t : float [s]                      the switch instant (it belongs to the later phase)
    modes : tuple of str               (from, to)
    gap : float [m or rad]             the largest part of the plant's pose not on the new mode's branch
                                       (1R2T to 2R1T: |x - z tan(theta)|), dropped by :func:`carry_state`
    rate_gap : float [m/s or rad/s]    the same for the rates
    reaction_before : float [N m]      the joint's load at the last sample of the earlier phase
    reaction_at : float [N m]          the joint's load at the switch instant (the later phase's first sample)
    """

    t: float
    modes: tuple[str, str]
    gap: float
    rate_gap: float
    reaction_before: float
    reaction_at: float


@dataclass(frozen=True, kw_only=True)
class ScenarioTrackResult:
    """A tracked :class:`~rpm_casadi.Scenario`: one :class:`TrackResult` a phase and a record per switch.

    A phase other than the last covers [t0, t_end) (its end instant is the next phase's first sample).
    """

    phases: tuple[TrackResult, ...]
    switches: tuple[SwitchRecord, ...]

    @property
    def closed_loop(self) -> bool:
        return self.phases[0].closed_loop


class SampledMotion:
    """A :class:`~rpm_casadi.Trajectory` as a MotionLike: cubic Hermite pieces (q from (q, qd), qd from
    (qd, qdd)), qdd linear between the samples."""

    def __init__(self, traj: Trajectory) -> None:
        if traj.mode is None:
            raise InputError("the trajectory has no mode")
        self.traj = traj
        self._q = CubicHermiteSpline(traj.t, traj.q, traj.qd, axis=0)
        self._qd = CubicHermiteSpline(traj.t, traj.qd, traj.qdd, axis=0)

    @property
    def mode(self) -> Mode:
        assert self.traj.mode is not None
        return get_mode(self.traj.mode)

    @property
    def t0(self) -> float:
        return float(self.traj.t[0])

    @property
    def t_end(self) -> float:
        return float(self.traj.t[-1])

    @property
    def duration(self) -> float:
        return self.t_end - self.t0

    def evaluate(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        qdd = np.stack([np.interp(ts, self.traj.t, self.traj.qdd[:, j]) for j in range(self.traj.qdd.shape[1])],
                       axis=1)
        return self._q(ts), self._qd(ts), qdd

    def sample(self, rate: float = 1000.0) -> Trajectory:
        return self.traj


def sampled_motion(traj: Trajectory) -> SampledMotion:
    """A :class:`~rpm_casadi.Trajectory` as a motion (:class:`SampledMotion`), e.g. a phase of a Scenario."""
    return SampledMotion(traj)


def _as_motion(motion: MotionLike | Trajectory) -> MotionLike:
    return SampledMotion(motion) if isinstance(motion, Trajectory) else motion


@dataclass
class _Loop:
    X: NDArray          # (K, 2n) the plant's states (NaN after a divergence)
    F_cmd: NDArray      # (K, 4)
    sat: NDArray        # (K,) the controller's saturation
    diverged: float | None


def _plant_rhs(pm: Mechanism, drives: Drives | None, held: NDArray) -> Callable[[float, NDArray], NDArray]:
    """The plant's x' = (qd, qdd) under the held input (forces, or motor torque commands with drives)."""
    n = pm.mode.dof
    if drives is None:
        fd = forward_dynamics_function(pm.params, pm.mode.name)

        def rhs(_t: float, x: NDArray) -> NDArray:
            return np.concatenate([x[n:], np.asarray(fd(x[:n], x[n:], held)).reshape(-1)])
    else:
        dp = drive_plant_function(pm.params, pm.mode.name, drives)

        def rhs(_t: float, x: NDArray) -> NDArray:
            return np.concatenate([x[n:], np.asarray(dp(x[:n], x[n:], held)[0]).reshape(-1)])
    return rhs


def _loop(ctrl: TrackingController | None, F_ff: NDArray, plant: Mechanism, ref: tuple[NDArray, NDArray, NDArray],
          t: NDArray, setup: PlantSetup, x0: NDArray, seed: int, progress: bool) -> _Loop:
    """Simulate from the state ``x0`` (2n,) at t[0]."""
    n = plant.mode.dof
    K = len(t)
    X = np.full((K, 2 * n), np.nan)
    F = np.zeros((K, 4))
    sat = np.zeros(K, dtype=bool)
    X[0] = x0
    rng = np.random.default_rng(seed)
    noise = rng.normal(0.0, setup.noise, size=(K, 2 * n)) if setup.noise > 0 else np.zeros((K, 2 * n))
    if ctrl is not None:
        ctrl.reset()
    held = np.zeros(4)  # the input of the current sample (zero-order hold)
    rhs = _plant_rhs(plant, setup.drives, held)
    to_torque = 1.0 / setup.drives.load_scale if setup.drives is not None else None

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
            held[:] = F[k] if to_torque is None else F[k] * to_torque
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
    return _Loop(X, F, sat, diverged)


def _applied(pm: Mechanism, drives: Drives | None, X: NDArray,
             F_cmd: NDArray) -> tuple[NDArray, NDArray, NDArray | None, NDArray | None, NDArray]:
    """At the finite samples: the applied forces, the plant's accelerations, motor torques and speeds
    (with drives), and whether a drive was at its torque limit."""
    n = pm.mode.dof
    K = len(X)
    ok = np.all(np.isfinite(X), axis=1)
    F, qdd = np.full((K, 4), np.nan), np.full((K, n), np.nan)
    limited = np.zeros(K, dtype=bool)
    if drives is None:
        F[ok] = F_cmd[ok]
        if ok.any():
            fd = forward_dynamics_function(pm.params, pm.mode.name).map(int(ok.sum()))
            qdd[ok] = np.asarray(fd(X[ok, :n].T, X[ok, n:].T, F_cmd[ok].T)).T
        return F, qdd, None, None, limited
    tm, w = np.full((K, 4), np.nan), np.full((K, 4), np.nan)
    if ok.any():
        dp = drive_plant_function(pm.params, pm.mode.name, drives).map(int(ok.sum()))
        cmd = F_cmd[ok] / drives.load_scale
        a, f, m, s = (np.asarray(v).T for v in dp(X[ok, :n].T, X[ok, n:].T, cmd.T))
        qdd[ok], F[ok], tm[ok], w[ok] = a, f, m, s
        limited[ok] = np.any(np.abs(m - cmd) > 1e-12 * (1.0 + np.abs(cmd)), axis=1)
    return F, qdd, tm, w, limited


def _reaction(pm: Mechanism, X: NDArray, qdd: NDArray, F: NDArray) -> NDArray:
    """The reconfigurable joint's multiplier mu [N m] of the plant at each finite sample (NaN elsewhere):
    ``M4 qdd4 + h4 = J4^T F + grad(g) mu`` with the plant's own acceleration (the rule of
    :func:`~rpm_casadi.distribution.zero_reaction.reaction_sx`: a residual at round-off is no load,
    a load where grad g vanishes is infinite)."""
    n = pm.mode.dof
    mu = np.full(len(X), np.nan)
    ok = np.all(np.isfinite(X), axis=1) & np.all(np.isfinite(qdd), axis=1)
    if not ok.any():
        return mu
    try:
        st = pm.state(X[ok, :n], X[ok, n:], qdd[ok])
    except RpmError:  # a sample outside the plant's limits: no reaction reported
        return mu
    assert st.J4 is not None and st.tau4 is not None and st.grad_g is not None
    r = st.tau4 - np.einsum("kij,ki->kj", st.J4, F[ok])
    g2 = np.einsum("ki,ki->k", st.grad_g, st.grad_g)
    unloaded = np.linalg.norm(r, axis=1) <= 1e-10 * (1 + np.linalg.norm(st.tau4, axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        loaded = np.where(np.sqrt(g2) > EPS_GRAD, np.einsum("ki,ki->k", st.grad_g, r) / np.where(g2 > 0, g2, 1.0),
                          np.inf)
    mu[ok] = np.where(unloaded, 0.0, loaded)
    return mu


def reserve_used(split: ForceSplit, reserve: float, F: ArrayLike, *, drives: Drives | None = None,
                 tm: ArrayLike | None = None, w: ArrayLike | None = None) -> float | None:
    """How far the applied forces went into the band a planner kept free: 0 (never) .. 1 (to the bound), > 1 beyond.

    Parameters
    ----------
    split : ForceSplit       the bounds (:attr:`ForceSplit.lower`, :attr:`ForceSplit.upper`)
    reserve : float          the planning reserve in [0, 1): the planner's bounds are ``split.reserved(reserve)``
    F : array, shape (K, 4) [N, N, N, N m]   the forces the controller applied (its commands after saturation)
    drives, tm, w : optional  the plant's drives, motor torques [N m] and speeds [rad/s] (K, 4): the band
                              between ``(1 - reserve) E(|w|)`` and the envelope ``E(|w|)`` of the motor torque

    Returns
    -------
    The largest over samples and actuators of ``(F - hi_r) / (hi - hi_r)`` above the reserved upper bound
    ``hi_r`` (and the same below the lower one), 0 when nothing entered the band; None with
    ``reserve = 0`` or when no bound (and no drive) has a band.
    """
    r = check_reserve(reserve)
    if r == 0.0:
        return None
    f = np.asarray(F, dtype=float)
    f = f[np.all(np.isfinite(f), axis=1)]
    shares: list[float] = []
    if split.bounded and len(f):
        red = split.reserved(r)
        for full, res, sign in ((split.upper, red.upper, 1.0), (split.lower, red.lower, -1.0)):
            band = sign * (full - res)
            use = np.isfinite(full) & (band > 0)
            if use.any():
                shares.append(float(np.max(np.maximum(sign * (f[:, use] - res[use]) / band[use], 0.0))))
    if drives is not None and tm is not None and w is not None:
        t_, w_ = np.asarray(tm, dtype=float), np.asarray(w, dtype=float)
        ok = np.all(np.isfinite(t_), axis=1)
        E = drives.envelope(w_[ok])
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(E > 0, (np.abs(t_[ok]) - (1 - r) * E) / (r * E), 0.0)
        if s.size:
            shares.append(float(np.max(np.maximum(s, 0.0))))
    return max(shares) if shares else None


def _reference(motion: MotionLike, rate: float, substeps: int,
               last: bool) -> tuple[NDArray, tuple[NDArray, NDArray, NDArray]]:
    """The controller's sample times (K,) and the reference q, qd, qdd (K, n) there; the end instant
    included (``last``) or not (a phase before a switch: its end is the next phase's start)."""
    t0, duration = motion.t0, motion.duration
    K = int(math.floor(duration * rate + 1e-9)) + 1
    if K < 2:
        raise InputError(f"rate {rate:g} Hz gives fewer than 2 samples over {duration:g} s")
    check_step_count(K * substeps, "rate")
    t = t0 + np.arange(K) / rate
    if not last and K > 1 and abs(t[-1] - motion.t_end) > 1e-9:
        t = np.append(t, motion.t_end)  # the end instant is needed for the state carried over
    return t, motion.evaluate(t)


def _figures(q: NDArray, q_ref: NDArray, F: NDArray, F_ff: NDArray, sat: NDArray,
             diverged: float | None, reserve: float | None) -> TrackFigures:
    ok = np.all(np.isfinite(q), axis=1)
    e = np.abs(q[ok] - q_ref[ok])
    share = float(np.max(np.abs(F[ok] - F_ff[ok])) / max(float(np.max(np.abs(F_ff))), 1e-300))
    return TrackFigures(error_max=e.max(axis=0), error_rms=np.sqrt(np.mean(e**2, axis=0)), feedback_share=share,
                        saturated=int(np.count_nonzero(sat)), diverged_at=diverged, reserve_used=reserve)


def carry_state(x: NDArray, old: Mode, new: Mode) -> tuple[NDArray, float, float]:
    """The plant's state ``x = (q, qd)`` of mode ``old`` in the coordinates of mode ``new``.

    Both poses go through q4 = (theta, phi, x, z) (:meth:`Mode.to_q4`): the new mode's coordinates
    are read from the old pose's q4 (1R2T to 2R1T: theta, z kept, phi = 0; 2R1T to 1R2T: theta, z
    kept, x = z tan(theta)), the rates likewise from dq4 = (dq4/dq) qd (central differences). The
    part of q4 the new branch cannot hold (1R2T to 2R1T: x - z tan(theta), zero at the switch
    configuration) is dropped and returned: ``(x_new (2n,), gap, rate_gap)``.
    """
    n = old.dof
    q, qd = x[:n], x[n:]
    q4 = np.array(old.to_q4(q))
    h = 1e-6 / max(1.0, float(np.max(np.abs(qd))))
    qd4 = (np.array(old.to_q4(q + h * qd)) - np.array(old.to_q4(q - h * qd))) / (2 * h)
    names = ("theta", "phi", "x", "z")
    idx = [names.index(c) for c in new.coordinates]
    qn, qdn = q4[idx], qd4[idx]
    q4n = np.array(new.to_q4(qn))
    hn = 1e-6 / max(1.0, float(np.max(np.abs(qdn))))
    qd4n = (np.array(new.to_q4(qn + hn * qdn)) - np.array(new.to_q4(qn - hn * qdn))) / (2 * hn)
    return np.concatenate([qn, qdn]), float(np.max(np.abs(q4n - q4))), float(np.max(np.abs(qd4n - qd4)))


def _controllers(m: Mechanism, modes: Sequence[Mode], split: SplitLike,
                 controller: TrackingController | Sequence[TrackingController] | None,
                 rate: float) -> list[TrackingController]:
    """One controller a phase: given, or with the given controller's gains and split, or the defaults."""
    if controller is not None and not isinstance(controller, TrackingController):
        ctrls = list(controller)
        if len(ctrls) != len(modes):
            raise InputError(f"controller: {len(ctrls)} controllers for {len(modes)} phases")
        return _check_periods(ctrls, rate)
    out: list[TrackingController] = []
    for mode in modes:
        if controller is not None and controller.mechanism.mode.name == mode.name:
            out.append(controller)
            continue
        mk = m if mode.name == m.mode.name else Mechanism(mode, m.params, compiled=m.compiled)
        if controller is not None:
            out.append(TrackingController(mk, controller.split, kp=controller.kp, kd=controller.kd,
                                          ki=controller.ki, dt=controller.dt))
        else:
            out.append(TrackingController(mk, split, dt=1.0 / rate))
    return _check_periods(out, rate)


def _check_periods(ctrls: list[TrackingController], rate: float) -> list[TrackingController]:
    """Refuse a controller whose integral steps by another period than the loop's ``1 / rate``."""
    for c in ctrls:
        if any(k != 0.0 for k in c.ki) and not math.isclose(c.dt * rate, 1.0, rel_tol=1e-9):
            raise InputError(f"the controller's dt = {c.dt:g} s but the loop runs at rate = {rate:g} Hz "
                             f"(period {1.0 / rate:g} s): its error integral would step by the wrong period; "
                             f"build it with dt=1/rate")
    return ctrls


@overload
def track(mech: MechanismLike | None, motion: Scenario, *, split: SplitLike = None,
          controller: TrackingController | Sequence[TrackingController] | None = None,
          plant: PlantSetup | None = None, rate: float = 1000.0, closed_loop: bool = True, compare: bool = True,
          reserve: float | None = None, params: Parameters | None = None,
          progress: bool = False) -> ScenarioTrackResult: ...


@overload
def track(mech: MechanismLike | None, motion: MotionLike | Trajectory, *, split: SplitLike = None,
          controller: TrackingController | Sequence[TrackingController] | None = None,
          plant: PlantSetup | None = None, rate: float = 1000.0, closed_loop: bool = True, compare: bool = True,
          reserve: float | None = None, params: Parameters | None = None,
          progress: bool = False) -> TrackResult: ...


def track(mech: MechanismLike | None, motion: MotionLike | Trajectory | Scenario, *, split: SplitLike = None,
          controller: TrackingController | Sequence[TrackingController] | None = None,
          plant: PlantSetup | None = None, rate: float = 1000.0, closed_loop: bool = True, compare: bool = True,
          reserve: float | None = None, params: Parameters | None = None,
          progress: bool = False) -> TrackResult | ScenarioTrackResult:
    """Simulate a :class:`TrackingController` following ``motion`` on a mismatched plant.

    Parameters
    ----------
    mech : Mechanism, str or None
        The controller's model (a mode name: built with ``params``). For a Scenario it gives the
        parameters and the backend; each phase is controlled in its own mode. None: the mode of the
        motion (of a Scenario's first phase), with ``params``, as ``optimize(None, ...)`` does.
    motion : MotionLike, Trajectory or Scenario
        The reference: one motion of the mechanism's mode, or a :class:`~rpm_casadi.Scenario`
        (e.g. :func:`~rpm_casadi.paper_scenario`: 1R2T, at rest at the switch, 2R1T), followed
        through the switch. Samples (a Trajectory, e.g. a CSV) are interpolated by cubic Hermite
        pieces.
    split : ForceSplit or str, optional
        The controller's split (used when ``controller`` is None). ``zero-reaction`` leaves the
        reconfigurable joint unloaded on an exact plant, also at the switch (docs/control.md).
    controller : TrackingController or sequence of them, optional
        The controller (default: ``TrackingController(mech, split, dt=1/rate)``, the default gains);
        for a Scenario one a phase, or one whose gains and split the other modes' controllers copy.
    plant : PlantSetup, optional
        Plant parameters, payload, drives, noise, delay, RK4 substeps, seed (default: the exact model).
    rate : float [Hz]
        Controller sample rate.
    closed_loop : bool
        False: simulate the open loop (feedforward only) as the main result.
    compare : bool
        Also simulate the other loop and report its figures (:attr:`TrackResult.comparison`).
    reserve : float in [0, 1), optional
        The fraction of the bounds the reference was planned to leave free (default: the motion's
        ``reserve`` attribute if it has one, else 0); the figures report the share of it used
        (:func:`reserve_used`).
    progress : bool
        A progress bar on a terminal.

    Returns
    -------
    TrackResult for one motion, ScenarioTrackResult for a Scenario.

    Raises
    ------
    InputError
        A motion of another mode, a bad rate, reserve or setup.
    SolverError
        The closed loop left the workspace.
    """
    first = motion[0] if isinstance(motion, Scenario) else motion
    if mech is None:
        lead_mode = getattr(first, "mode", None)
        if lead_mode is None:
            raise InputError("mech=None takes the motion's mode, but the motion has none: give the mode")
        mech = get_mode(lead_mode).name
    m = as_mechanism(mech, params=params)
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise InputError(f"rate must be a positive number [Hz], got {rate!r}")
    if reserve is None:
        reserve = getattr(motion, "reserve", getattr(first, "reserve", 0.0))
    res = check_reserve(reserve if reserve is not None else 0.0)
    setup = plant if plant is not None else PlantSetup()
    phases = _phases_of(motion, m)
    modes = [get_mode(p.mode) for p in phases if p.mode is not None]
    ctrls = _controllers(m, modes, split, controller, rate)
    pp = setup.plant_params(m.params)
    results: list[TrackResult] = []
    gaps: list[tuple[int, float, tuple[str, str], float, float]] = []  # the main loop's switches
    carried: dict[bool, NDArray | None] = {True: None, False: None}
    for k, (phase, ctrl) in enumerate(zip(phases, ctrls, strict=True)):
        nxt = modes[k + 1] if k + 1 < len(modes) else None
        res_k, carried, gap = _phase(ctrl, phase, Mechanism(modes[k], pp, compiled=False), nxt, carried,
                                     _Run(setup=setup, rate=rate, closed_loop=closed_loop, compare=compare,
                                          reserve=res, seed=setup.seed + k, progress=progress))
        results.append(res_k)
        if gap is not None and nxt is not None:
            gaps.append((k, float(phase.t_end), (modes[k].name, nxt.name), *gap))
    if not isinstance(motion, Scenario):
        return results[0]
    recs = [SwitchRecord(t=ts, modes=names, gap=gap, rate_gap=rate_gap,
                         reaction_before=float(results[k].reaction[-1]), reaction_at=float(results[k + 1].reaction[0]))
            for k, ts, names, gap, rate_gap in gaps]
    return ScenarioTrackResult(phases=tuple(results), switches=tuple(recs))


def _phases_of(motion: MotionLike | Trajectory | Scenario, m: Mechanism) -> list[MotionLike]:
    if isinstance(motion, Scenario):
        return [_as_motion(p) for p in motion]
    if getattr(motion, "mode", None) is None:
        raise InputError("the motion has no mode")
    phase = _as_motion(motion)
    mode = phase.mode
    if mode is None or mode.name != m.mode.name:
        raise InputError(f"the motion is in mode {getattr(mode, 'name', None)}, the mechanism in {m.mode.name}")
    return [phase]


@dataclass(frozen=True)
class _Run:
    """The options every phase of one :func:`track` call shares."""

    setup: PlantSetup
    rate: float
    closed_loop: bool
    compare: bool
    reserve: float
    seed: int
    progress: bool


def _phase(ctrl: TrackingController, phase: MotionLike, pm: Mechanism, nxt: Mode | None,
           carried: dict[bool, NDArray | None],
           run: _Run) -> tuple[TrackResult, dict[bool, NDArray | None], tuple[float, float] | None]:
    """One phase: the main loop (and the comparison), from the carried states or the reference's start.

    Returns the phase's result, the states carried into the next phase (None: restart on the
    reference) and the main loop's switch gaps (None on the last phase or after a divergence).
    """
    mode, setup = pm.mode, run.setup
    if ctrl.mechanism.mode.name != mode.name:
        raise InputError(f"the controller works in {ctrl.mechanism.mode.name}, the phase in {mode.name}")
    t, ref = _reference(phase, run.rate, setup.substeps, nxt is None)
    F_ff = ctrl.mechanism.distribute(ref[0], ref[1], ref[2], split=ctrl.split).F
    start = np.concatenate([ref[0][0], ref[1][0]])
    keep = slice(None) if nxt is None else slice(0, len(t) - 1)
    n = mode.dof
    out: dict[bool, NDArray | None] = {True: None, False: None}
    gap = None
    loops = (run.closed_loop, not run.closed_loop) if run.compare else (run.closed_loop,)
    done: dict[bool, tuple] = {}
    for closed in loops:
        x0 = carried[closed]
        lp = _loop(ctrl if closed else None, F_ff, pm, ref, t, setup, start if x0 is None else x0, run.seed,
                   run.progress)
        if lp.diverged is not None and closed and closed == run.closed_loop:
            raise SolverError(f"the closed loop left the workspace at t = {lp.diverged:.6g} s; lower the "
                              "mismatch or raise the gains")
        F, qdd, tm, w, limited = _applied(pm, setup.drives, lp.X, lp.F_cmd)
        sat = (lp.sat | limited)[keep]
        share = reserve_used(ctrl.split, run.reserve, lp.F_cmd[keep], drives=setup.drives,
                             tm=None if tm is None else tm[keep], w=None if w is None else w[keep])
        fig = _figures(lp.X[keep, :n], ref[0][keep], lp.F_cmd[keep], F_ff[keep], sat, lp.diverged, share)
        done[closed] = (lp, fig, F, qdd, tm, w, sat)
        if nxt is not None and np.all(np.isfinite(lp.X[-1])):
            x_new, g, rg = carry_state(lp.X[-1], mode, nxt)
            out[closed] = x_new
            if closed == run.closed_loop:
                gap = (g, rg)
    lp, fig, F, qdd, tm, w, sat = done[run.closed_loop]
    mu = _reaction(pm, lp.X, qdd, F)[keep]
    result = TrackResult(
        mode=mode, t=t[keep], q_ref=ref[0][keep], qd_ref=ref[1][keep], q=lp.X[keep, :n], qd=lp.X[keep, n:],
        F=F[keep], F_cmd=lp.F_cmd[keep], F_ff=F_ff[keep], saturated=sat, reaction=mu,
        tm=None if tm is None else tm[keep], w=None if w is None else w[keep], closed_loop=run.closed_loop,
        figures=fig, comparison=done[not run.closed_loop][1] if run.compare else None)
    return result, out, gap
