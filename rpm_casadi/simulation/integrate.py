"""Integrate ``M(q) qdd = J(q)^T F - C(q, qd) qd - G(q)`` under given actuator forces.

Two integrators:

- ``"rk4"``: classic fixed-step Runge-Kutta of order 4 in numpy, on the output
  times with ``ceil(h / max_step)`` equal steps per interval. Each stage evaluates
  the forces ``F(t, q, qd)`` at its own time and state, so a force law that is smooth
  in time gives 4th-order convergence in the step.
- ``"cvodes"`` / ``"idas"``: CasADi's adaptive SUNDIALS integrators (BDF, tolerances
  ``rtol``, ``atol``) on the SX graph of the forward dynamics. On each interval of
  the grid (the output times merged with the force sample times) the forces are
  linear in time between their values at the two ends: exact for sampled forces
  with linear interpolation; a force law ``F(t, q, qd)`` is held at its value at the
  start of each interval (a controller sampled at the output times).

Forces are given as a callable ``F(t, q, qd) -> (4,)`` [N, N, N, N m], as samples
``(t_samples (K,), F_samples (K, 4))`` interpolated linearly or by a cubic spline
(``scipy.interpolate.make_interp_spline``), or as an array (len(times), 4) of
samples at the output times.

The motion must stay within reach: the first state out of reach raises
:class:`~rpm_casadi.errors.WorkspaceError` with its time.

Under given forces (open loop) the mechanism is unstable: with its static load it
balances, but any error in the forces or the start state grows exponentially (the
platform falls). Simulate short horizons, or close a loop inside the force law.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicHermiteSpline, make_interp_spline

from ..description.modes import Mode
from ..description.parameters import Parameters
from ..errors import InputError, SolverError, WorkspaceError
from ..mechanism.mechanism import Mechanism
from ..mechanism.resolve import MechanismLike, as_mechanism
from ..model.batch import as_batch, as_real_array
from ..model.forward_dynamics import forward_dynamics, forward_dynamics_function
from ..trajectories.trajectory import Trajectory, sample_times

__all__ = ["INTEGRATORS", "MAX_STEPS", "SimulatedMotion", "check_step_count", "rk4", "simulate"]

#: Integrators of :func:`simulate` (``integrator=``).
INTEGRATORS = ("rk4", "cvodes", "idas")
#: Largest number of integration steps (RK4 steps, or adaptive intervals) a simulation may take:
#: about a minute of RK4 on the model (a step evaluates the forward dynamics four times).
MAX_STEPS = 1_000_000

ForceLaw = Callable[[float, NDArray, NDArray], ArrayLike]
#: What :func:`simulate` takes as forces: a law, (sample times, samples), or samples at the output times.
Forces = ForceLaw | tuple[ArrayLike, ArrayLike] | ArrayLike


@dataclass(frozen=True, kw_only=True)
class SimulatedMotion:
    """A simulated motion at the output times; a :class:`~rpm_casadi.trajectories.MotionLike`.

    Attributes
    ----------
    mode : Mode
    t : array, shape (K,) [s]
    q : array, shape (K, n) [rad, m]
    qd : array, shape (K, n) [rad/s, m/s]
    qdd : array, shape (K, n) [rad/s^2, m/s^2]   forward dynamics at (t, q, qd) under F
    F : array, shape (K, 4) [N, N, N, N m]       the forces at the output times
    integrator : str

    Between the output times :meth:`evaluate` interpolates by cubic Hermite pieces: q from
    (q, qd), qd from (qd, qdd) and qdd its derivative, so every output sample is reproduced
    exactly and q, qd are C1.
    """

    mode: Mode
    t: NDArray
    q: NDArray
    qd: NDArray
    qdd: NDArray
    F: NDArray
    integrator: str

    def __len__(self) -> int:
        return len(self.t)

    @property
    def t0(self) -> float:
        """Start time [s]."""
        return float(self.t[0])

    @property
    def t_end(self) -> float:
        """End time [s]."""
        return float(self.t[-1])

    @property
    def duration(self) -> float:
        """``t_end - t0`` [s]."""
        return self.t_end - self.t0

    def evaluate(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Pose, velocity and acceleration at times t (N,) within [t0, t_end] -> three (N, n) arrays."""
        tt = as_real_array(t, "t").reshape(-1)
        span = 1e-9 * max(1.0, abs(self.t_end))
        if not np.all(np.isfinite(tt)) or np.any(tt < self.t0 - span) or np.any(tt > self.t_end + span):
            raise InputError(f"t must lie within the simulated [{self.t0:g}, {self.t_end:g}] s")
        tt = np.clip(tt, self.t0, self.t_end)
        pos = CubicHermiteSpline(self.t, self.q, self.qd, axis=0)
        vel = CubicHermiteSpline(self.t, self.qd, self.qdd, axis=0)
        return pos(tt), vel(tt), vel.derivative()(tt)

    def sample(self, rate: float = 1000.0) -> Trajectory:
        """Samples at ``rate`` [Hz], both ends included (interpolated as :meth:`evaluate`)."""
        t = sample_times(self.t0, self.t_end, rate)
        q, qd, qdd = self.evaluate(t)
        return Trajectory(mode=self.mode, t=t, q=q, qd=qd, qdd=qdd)


def check_step_count(count: int, what: str = "max_step") -> int:
    """Refuse a simulation of more than :data:`MAX_STEPS` steps before it starts (InputError naming ``what``)."""
    if count > MAX_STEPS:
        raise InputError(f"{what}: the simulation would take {count:.3g} integration steps, more than the "
                         f"{MAX_STEPS:g} allowed; raise max_step, shorten the times, or simulate fewer steps")
    return count


def rk4(rhs: Callable[[float, NDArray], NDArray], x0: ArrayLike, t: ArrayLike, substeps: int = 1,
        on_step: Callable[[int, float, NDArray], None] | None = None) -> NDArray:
    """Classic fixed-step 4th-order Runge-Kutta on the grid ``t``.

    Parameters
    ----------
    rhs : callable
        ``rhs(t, x) -> dx/dt``, x of shape (m,).
    x0 : array, shape (m,)
        State at ``t[0]``.
    t : array, shape (K,)
        Increasing output times [s].
    substeps : int
        Equal steps per interval of ``t``.
    on_step : callable, optional
        Called as ``on_step(k, t[k], x)`` at each output time (e.g. to check the state).

    Returns
    -------
    X : array, shape (K, m)
        The state at each output time.
    """
    t = np.asarray(t, dtype=float)
    x = np.array(x0, dtype=float)
    X = np.empty((len(t), len(x)))
    X[0] = x
    if on_step is not None:
        on_step(0, float(t[0]), x)
    for k in range(len(t) - 1):
        h = (t[k + 1] - t[k]) / substeps
        for j in range(substeps):
            tj = t[k] + j * h
            k1 = rhs(tj, x)
            k2 = rhs(tj + h / 2, x + h / 2 * k1)
            k3 = rhs(tj + h / 2, x + h / 2 * k2)
            k4 = rhs(tj + h, x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        X[k + 1] = x
        if on_step is not None:
            on_step(k + 1, float(t[k + 1]), x)
    return X


def _times(times: ArrayLike) -> NDArray:
    t = as_real_array(times, "times").reshape(-1)
    if len(t) < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError(f"times must be at least 2 finite, strictly increasing values [s], got {times!r}")
    return t


def _force_law(forces: Forces, t: NDArray, interpolation: str) -> tuple[ForceLaw, NDArray | None]:
    """The forces as a law ``F(t, q, qd)``, and their sample times if they are samples."""
    if interpolation not in ("linear", "cubic"):
        raise InputError(f"interpolation must be 'linear' or 'cubic', got {interpolation!r}")
    if callable(forces):
        def law(tt: float, q: NDArray, qd: NDArray) -> NDArray:
            F, single = as_batch(forces(tt, q, qd), 4, "F(t, q, qd)")
            if not single:
                raise InputError(f"the force law must return shape (4,), got {F.shape}")
            return F[0]
        return law, None
    if isinstance(forces, tuple) and len(forces) == 2:
        ts, Fs = _times(forces[0]), forces[1]
    else:
        ts, Fs = t, forces
    Fs, _ = as_batch(Fs, 4, "forces")
    if len(Fs) != len(ts):
        raise InputError(f"forces has {len(Fs)} samples for {len(ts)} times")
    if t[0] < ts[0] - 1e-12 or t[-1] > ts[-1] + 1e-12:
        raise InputError(f"the force samples cover [{ts[0]:g}, {ts[-1]:g}] s, not the simulated "
                         f"[{t[0]:g}, {t[-1]:g}] s")
    k = 1 if interpolation == "linear" else min(3, len(ts) - 1)
    spline = make_interp_spline(ts, Fs, k=k)
    return (lambda tt, q, qd: spline(tt)), ts


def _substeps(t: NDArray, max_step: float | None) -> int:
    """RK4 steps per output interval; the total is checked against :data:`MAX_STEPS` before any step."""
    check_step_count(len(t) - 1, "times")
    if max_step is None:
        return 1
    if isinstance(max_step, bool) or not (isinstance(max_step, (int, float)) and math.isfinite(max_step)
                                          and max_step > 0):
        raise InputError(f"max_step must be a positive number of seconds, got {max_step!r}")
    per = float(np.max(np.diff(t))) / max_step - 1e-9
    if per * (len(t) - 1) > MAX_STEPS:  # before ceil: a float of any size, not an integer of hundreds of digits
        check_step_count(int(min(per * (len(t) - 1), 1e300)) + 1, "max_step")
    return max(1, math.ceil(per))


def simulate(mech: MechanismLike, q0: ArrayLike, forces: Forces, *, times: ArrayLike, qd0: ArrayLike | None = None,
             integrator: str = "rk4", max_step: float | None = None, interpolation: str = "linear",
             rtol: float = 1e-10, atol: float = 1e-12, params: Parameters | None = None) -> SimulatedMotion:
    """Integrate the motion of ``mech`` from (q0, qd0) under ``forces``.

    Parameters
    ----------
    mech : Mechanism, str or Mode
        Mode and parameters (a mode name: built with ``params``).
    q0 : array, shape (n,)
        Initial pose [rad, m] (within reach) at ``times[0]``.
    forces : callable, tuple or array
        ``F(t, q, qd) -> (4,)`` [N, N, N, N m]; or ``(t_samples (K,), F_samples (K, 4))``;
        or an array (len(times), 4) of forces at ``times``.
    times : array, shape (K,), K >= 2
        Increasing output times [s]; ``(t0, t1)`` with ``max_step`` is a time span.
    qd0 : array, shape (n,), optional
        Initial velocity [rad/s, m/s]; default at rest.
    integrator : str
        ``"rk4"`` (fixed step), ``"cvodes"`` or ``"idas"`` (adaptive, CasADi).
    max_step : float, optional
        RK4 step bound [s]: each output interval is split into equal steps no longer
        than this (default one step per interval). Ignored by the adaptive integrators. At most
        :data:`MAX_STEPS` steps in all (checked before the first).
    interpolation : str
        ``"linear"`` or ``"cubic"``, for force samples.
    rtol, atol : float
        Tolerances of the adaptive integrators.
    params : Parameters, optional
        With a mode name.

    Returns
    -------
    SimulatedMotion
    """
    if integrator not in INTEGRATORS:
        raise InputError(f"unknown integrator {integrator!r}; valid integrators are {', '.join(INTEGRATORS)}")
    mechanism = as_mechanism(mech, params=params)
    mode, n = mechanism.mode, mechanism.mode.dof
    t = _times(times)
    q0a, s1 = as_batch(q0, n, "q0")
    qd0a, s2 = as_batch(np.zeros(n) if qd0 is None else qd0, n, "qd0")
    if not (s1 and s2):
        raise InputError(f"q0 and qd0 must have shape ({n},)")
    mechanism.check_reach(q0a[0])
    law, samples = _force_law(forces, t, interpolation)
    substeps = _substeps(t, max_step)
    if samples is not None:
        check_step_count(len(t) + len(samples), "forces")

    def in_reach(k: int, tk: float, x: NDArray) -> None:
        try:
            mechanism.check_reach(x[:n])
        except WorkspaceError as exc:
            raise exc.reworded(f"the simulated motion leaves the workspace at t = {tk:.6g} s: {_one_pose(exc)}",
                               index=k) from None
        if not np.all(np.isfinite(x)):
            raise SolverError(f"the simulation diverged at t = {tk:.6g} s (state {x.tolist()})")

    x0 = np.concatenate([q0a[0], qd0a[0]])
    if integrator == "rk4":
        def rhs(tt: float, x: NDArray) -> NDArray:
            q, qd = x[:n], x[n:]
            try:
                qdd = forward_dynamics(mechanism, q, qd, law(tt, q, qd))
            except WorkspaceError as exc:
                raise exc.reworded(f"the simulated motion leaves the workspace near t = {tt:.6g} s: "
                                   f"{_one_pose(exc)}") from None
            return np.concatenate([qd, qdd])

        X = rk4(rhs, x0, t, substeps, on_step=in_reach)
    else:
        X = _sundials(mechanism, integrator, x0, t, law, samples, rtol, atol, in_reach)
    Q, QD = X[:, :n], X[:, n:]
    F = np.array([law(tk, Q[k], QD[k]) for k, tk in enumerate(t)])
    qdd = forward_dynamics(mechanism, Q, QD, F)
    return SimulatedMotion(mode=mode, t=t, q=Q, qd=QD, qdd=qdd, F=F, integrator=integrator)


def _one_pose(exc: WorkspaceError) -> str:
    """The message of a check of one state, without the "at sample 0" of the one-row batch it ran on."""
    return re.sub(r" at sample \d+\b", "", str(exc))


def _sundials(mechanism: Mechanism, integrator: str, x0: NDArray, t: NDArray, law: ForceLaw, samples: NDArray | None,
              rtol: float, atol: float, check: Callable[[int, float, NDArray], None]) -> NDArray:
    """CasADi cvodes/idas over each interval of t (merged with the force sample times)."""
    for name, v in (("rtol", rtol), ("atol", atol)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise InputError(f"{name} must be a positive number, got {v!r}")
    n = mechanism.mode.dof
    grid = t if samples is None else np.union1d(t, samples[(samples > t[0]) & (samples < t[-1])])
    fd = forward_dynamics_function(mechanism.params, mechanism.mode.name)
    x = ca.SX.sym("x", 2 * n)
    p = ca.SX.sym("p", 9)  # F at the start (4), F at the end (4), interval length h [s]
    s = ca.SX.sym("s")     # time in the interval, scaled to [0, 1]
    F = p[:4] + s * (p[4:8] - p[:4])
    ode = p[8] * ca.vertcat(x[n:], fd(x[:n], x[n:], F))
    try:
        integ = ca.integrator("forward_simulation", integrator, {"x": x, "p": p, "t": s, "ode": ode}, 0.0, 1.0,
                              {"abstol": atol, "reltol": rtol})
    except RuntimeError as exc:
        raise SolverError(f"could not build the CasADi {integrator} integrator: {exc}") from exc
    out_index = {float(tk): k for k, tk in enumerate(t)}
    X = np.empty((len(t), 2 * n))
    X[0] = x0
    check(0, float(t[0]), x0)
    xk = x0
    for a, b in zip(grid[:-1], grid[1:], strict=True):
        q, qd = xk[:n], xk[n:]
        F0 = np.asarray(law(a, q, qd), dtype=float)
        F1 = np.asarray(law(b, q, qd), dtype=float) if samples is not None else F0
        try:
            xk = np.asarray(integ(x0=xk, p=np.concatenate([F0, F1, [b - a]]))["xf"]).reshape(-1)
        except RuntimeError as exc:
            raise SolverError(f"CasADi {integrator} failed on [{a:.6g}, {b:.6g}] s: {exc}") from exc
        k = out_index.get(float(b))
        check(-1 if k is None else k, float(b), xk)
        if k is not None:
            X[k] = xk
    return X
