"""The drive model in the optimiser: symbolic (CasADi) motor terms, their limits, and the check between the nodes.

With drives (:class:`~rpm_casadi.drives.Drives`, carried by ``split=ForceSplit(..., drives=D)``)
the transcription computes at every force column (both ends of every interval) the motor
speed ``w = r J qd`` [rad/s], acceleration ``a = r (J qdd + (dJ/dt) qd)`` [rad/s^2] and torque

    tm_i = F_i / (r_i eta_i) + Jm_i a_i + b_i w_i + c_i tanh(w_i / eps_i)         [N m]

(:func:`motor_torque`; the model of :mod:`rpm_casadi.drives.model` with its sign smoothed) and
bounds them:

- ``|w_i| <= w_max_i``;
- ``|tm_i| <= tm_peak_i``, and above the corner speed the falling line
  ``|tm_i| <= tm_peak_i (w_max_i - |w_i|) / (w_max_i - w_corner_i)``: with ``|tm| + k |w| <= c``
  written as its four sign combinations the envelope is exact and smooth (linear in (tm, w));
- the RMS over the whole motion (all phases): ``integral of tm_i^2 dt <= tm_rated_i^2 T``,
  the trapezoidal rule on the force columns (as the effort objective).

**The sign.** ``sign(w)`` jumps at 0, which IPOPT cannot differentiate; it becomes
``tanh(w / eps)`` with ``eps_i = SIGN_EPS w_max_i`` (0.1 % of the maximum speed, 0.63 rad/s for a
6000 rpm motor). At ``w = 0`` both are 0 (a drive at rest, as at both ends of a phase); beyond
``|w| = 4 eps`` (0.4 % of the maximum speed) the smoothed Coulomb term is within ``7e-4 c`` of the
exact one. Its curvature ``c / eps^2`` stays small (about 0.02 N m s^2/rad^2 for c = 0.01 N m),
so IPOPT's Newton steps are not slowed. Only a motion crossing zero speed sees the difference, in
a speed band the resampling below covers.

**After each solve** (:func:`drive_excess`) the motion is resampled (``Refinement.points + 1``
points an interval, as for the force bounds), the optimiser's forces carried between the nodes
(:func:`forces_between`: ``J^T F = tau`` exactly, the null-space coordinate of the forces linear
over each interval; one force history for every limit, since the RMS bound on each drive couples
the choice over time), and the exact model of
:func:`rpm_casadi.drives.drive_outputs` (exact sign) evaluated: the excess of ``|tm|`` over the
envelope (relative to the peak torque), of ``|w|`` over the maximum speed, of the RMS over the
rated torque (relative) and of the forces over fmin..fmax (relative to the range). The solver
tightens every drive limit (peak, speed, rated torque) by the same fraction as the force
bounds and solves again until the excess is within ``Refinement.tolerance``
(:meth:`Transcription.set_drive_shrink <rpm_casadi.optimal.Transcription.set_drive_shrink>`).

**Electrical energy** (:func:`electrical`): with the torque constant and resistance on every
drive the ``energy`` objective is ``integral of sum_i (max(0, pm_i) + R_i (tm_i / kt_i)^2) dt`` [J]:
the mechanical power the motors deliver plus the copper losses, braking power not recovered
(counted as zero; the copper losses while braking are counted as drawn from the supply, a
conservative figure). With ``regen=True`` the braking power is recovered: the integrand is
``sum_i (pm_i + R_i (tm_i / kt_i)^2)``. The motor's mechanical power ``pm_i`` is ``tm_i w_i`` with
one correction: the drive model divides the load power ``P_i = F_i d_i'`` by ``eta_i`` in both
directions (conservative for the torque), which while braking would *recover* ``|P_i| / eta_i``,
more than the load gives; with efficiencies that differ between the drives an optimiser would
then pump energy out of antagonistic internal forces (the null space of the redundant actuation
does no net work, but ``sum_i F_i d_i' / eta_i`` is not zero). So the load part is counted as
``P_i / eta_i`` when driving and ``eta_i P_i`` when braking,
``pm_i = tm_i w_i - (1 / eta_i - eta_i) (P_i - max(0, P_i))``: what a real transmission passes.
Every ``max(0, p)`` is written exactly through an epigraph slack ``s >= p / pscale, s >= 0`` whose
integral is minimised (``s = max(0, p) / pscale`` at the optimum, the slacks entering with positive
weights only): smooth for IPOPT and without smoothing error. Since ``p <= max(0, p)`` at every
instant, the optimal energy with regen is at most the one without.

The energy is integrated by Simpson's rule on every interval (in the transcription): the force
columns at both ends and the interval's midpoint (:func:`midpoint_function`, the forces carried
there as :func:`forces_between` carries them), the slacks at the midpoints too; with the ends
alone (trapezoidal) ``regen`` could put large braking power at the nodes and drive between them.
After the solve :func:`energy_check` resamples the motion at :data:`CHECK_RATE` with the exact
model and warns beyond :data:`ENERGY_TOLERANCE`.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..description.parameters import Parameters
from ..distribution import ForceSplit
from ..drives.model import Drives, drive_outputs
from ..mechanism import Mechanism
from ..mechanism.drive_bounds import actuator_accelerations
from ..model.dynamics import symbolic_model
from ..trajectories.trajectory import Trajectory
from .objectives import is_electrical
from .result import OptimalPhase

__all__ = ["CHECK_RATE", "DriveExcess", "ENERGY_TOLERANCE", "SIGN_EPS", "acceleration_function", "drive_excess",
           "drive_function", "electrical", "electrical_energy", "energy_check", "envelope_terms", "forces_between",
           "mechanical_energy", "midpoint_power_function", "projected_between", "projected_force",
           "midpoint_function", "motor_power", "motor_torque", "scale_rows", "sign_widths", "warm_vmax"]

LOG = logging.getLogger(__name__)

#: The width of the smoothed sign, as a fraction of each drive's maximum speed: ``eps_i = SIGN_EPS w_max_i``.
SIGN_EPS = 1e-3

#: The rate [Hz] of the check of the electrical energy after the solve (:func:`electrical_energy`).
CHECK_RATE = 20000.0
#: Relative difference between the optimiser's electrical energy and the resampled exact one above which the solve
#: logs a warning.
ENERGY_TOLERANCE = 0.03

#: A CasADi expression (MX, SX or DM): the functions here work on any of them.
Expr = Any


def sign_widths(drives: Drives) -> NDArray[np.float64]:
    """``eps_i = SIGN_EPS w_max_i`` [rad/s], shape (4,): the speed over which ``tanh(w / eps)`` rises."""
    return np.asarray(SIGN_EPS * drives.w_max, dtype=float)


def scale_rows(values: NDArray, M: Expr) -> Expr:
    """Row i of ``M`` (4, K) times ``values[i]``."""
    return ca.mtimes(ca.diag(ca.DM(np.asarray(values, dtype=float))), M)


def motor_torque(drives: Drives, w: Expr, a: Expr, F: Expr, *, smooth: bool = True) -> Expr:
    """The motor torques [N m], shape (4, K), as a CasADi expression.

    w : (4, K) motor speeds [rad/s]; a : (4, K) motor accelerations [rad/s^2]; F : (4, K) actuator
    forces [N, N, N, N m]. ``smooth`` takes ``tanh(w / eps)`` for ``sign(w)`` (see the module
    docstring), else the exact ``sign`` (0 at 0), which equals :func:`rpm_casadi.drives.drive_outputs`.
    """
    eps = sign_widths(drives)
    s = ca.tanh(scale_rows(1.0 / eps, w)) if smooth else ca.sign(w)
    return (scale_rows(1.0 / drives.load_scale, F) + scale_rows(drives.Jm, a) + scale_rows(drives.b, w)
            + scale_rows(drives.c, s))


def electrical(drives: Drives, tm: Expr, w: Expr) -> tuple[Expr, Expr]:
    """The mechanical powers ``tm w`` [W] and the copper losses ``R (tm / kt)^2`` [W] of each drive (4, K) each.

    Needs the torque constant and resistance on every drive (``drives.kt``, ``drives.R``).
    """
    if drives.kt is None or drives.R is None:
        raise ValueError("electrical needs torque_constant and resistance on every drive")
    return tm * w, scale_rows(drives.R / drives.kt**2, tm * tm)


def envelope_terms(drives: Drives, tm: Expr, w: Expr, shrink: Expr) -> list[Expr]:
    """The drive limits as expressions that must be ``<= 0``, each (4, K) (the falling line only on the drives that
    have one), scaled to order 1.

    ``shrink`` (a scalar in [0, 1)) keeps ``shrink tm_peak`` of torque free all along the envelope and derates the
    maximum speed: ``|w| <= (1 - shrink) w_max``, ``|tm| <= (1 - shrink) tm_peak`` and above the corner speed
    ``|tm| <= tm_peak ((w_max - |w|) / span - shrink)`` (``span = w_max - w_corner``), the last as the four sign
    combinations of ``|tm| span / (tm_peak w_max) + |w| / w_max <= 1 - shrink span / w_max``. A margin constant along
    the falling line (rather than the line scaled) is what a check between the nodes needs near the maximum speed.
    """
    wn = scale_rows(1.0 / drives.w_max, w)
    tn = scale_rows(1.0 / drives.peak, tm)
    keep = 1 - shrink
    out = [wn - keep, -wn - keep, tn - keep, -tn - keep]
    span = drives.w_max - drives.w_corner
    idx = [int(i) for i in np.flatnonzero(span > 0)]
    if idx:
        ratio = np.where(span > 0, span / drives.w_max, 0.0)
        tf = scale_rows(ratio, tn)
        off = ca.DM(ratio[idx])
        for s1 in (1.0, -1.0):
            for s2 in (1.0, -1.0):
                out.append((s1 * tf + s2 * wn)[idx, :] - 1 + shrink * ca.repmat(off, 1, w.shape[1]))
    return out


@functools.lru_cache(maxsize=16)
def acceleration_function(params: Parameters, mode: str) -> ca.Function:
    """``(q, qd, qdd) -> d_ddot = J qdd + (dJ/dt) qd`` (4,) [m/s^2, rad/s^2 for d4], from the model's SX graphs."""
    s = symbolic_model(params, mode)
    jv = ca.mtimes(s.J, s.qd)
    acc = ca.mtimes(s.J, s.qdd) + ca.jtimes(jv, s.q, s.qd)
    return ca.Function("actuator_acc", [s.q, s.qd, s.qdd], [acc], ["q", "qd", "qdd"], ["d_ddot"])


@functools.lru_cache(maxsize=16)
def drive_function(params: Parameters, mode: str, drives: Drives) -> ca.Function:
    """The drive terms at one force column, one SX graph (mapped over the columns by the transcription).

    ``(q, qd, qdd, F, shrink) -> (g, tm2, pm, cu, pl, tm, w)``: the limits ``g <= 0`` (:func:`envelope_terms`
    stacked), ``(tm / tm_rated)^2`` (4,), the mechanical powers ``tm w`` [W] (4,), the copper losses
    ``R (tm / kt)^2`` [W] (4,) (zeros without kt and R), the load powers ``F d'`` [W] (4,), the smoothed torques
    tm [N m] and speeds w [rad/s].
    """
    s = symbolic_model(params, mode)
    F, shrink = ca.SX.sym("F", 4), ca.SX.sym("shrink")
    acc = acceleration_function(params, mode)(s.q, s.qd, s.qdd)
    v = ca.mtimes(s.J, s.qd)
    w = scale_rows(drives.r, v)
    tm = motor_torque(drives, w, scale_rows(drives.r, acc), F)
    g = ca.vertcat(*envelope_terms(drives, tm, w, shrink))
    tm2 = scale_rows(1.0 / drives.rated**2, tm * tm)
    if drives.kt is not None and drives.R is not None:
        pm, cu = electrical(drives, tm, w)
    else:
        pm, cu = tm * w, ca.SX.zeros(4)
    return ca.Function("drive", [s.q, s.qd, s.qdd, F, shrink], [g, tm2, pm, cu, F * v, tm, w],
                       ["q", "qd", "qdd", "F", "shrink"], ["g", "tm2", "pm", "cu", "pl", "tm", "w"])


def _null_vector_sx(J: Expr) -> Expr:
    """The unit null vector of ``J^T`` (4,) for J (4, 3), the signed cofactors as :func:`_null_vectors`."""
    JT = J.T
    n = ca.vertcat(*((-1) ** i * ca.det(JT[:, [j for j in range(4) if j != i]]) for i in range(4)))
    return n / ca.norm_2(n)


@functools.lru_cache(maxsize=16)
def midpoint_function(params: Parameters, mode: str, drives: Drives) -> ca.Function:
    """The drive powers at an instant inside an interval, the forces carried there as :func:`forces_between` does.

    ``(q_a, q_b, q, qd, qdd, F_a, F_b) -> (pm, cu, pl)``: ``q_a, q_b`` the poses at the interval's ends (n,),
    ``q, qd, qdd`` the transcription's motion at the instant (n,), ``F_a, F_b`` the forces at the ends (4,)
    [N, N, N, N m]. The force there is ``F = F0 + s n`` (``F0 = J (J^T J)^-1 tau`` the least-norm solution of
    ``J^T F = tau``, n the unit null vector of ``J^T``) with s the mean of ``n_a . F_a`` and ``n_b . F_b``: the
    null-space coordinate linear over the interval, taken at its midpoint (the only interior instant the energy's
    Simpson rule uses). Outputs as :func:`drive_function` (4,) each [W].
    """
    s, inputs, F = _midpoint_force(params, mode)
    _, _, pm, cu, pl, _, _ = drive_function(params, mode, drives)(s.q, s.qd, s.qdd, F, 0.0)
    return ca.Function("drive_mid", inputs, [pm, cu, pl], _MIDPOINT_INPUTS, ["pm", "cu", "pl"])


#: The input names of the midpoint functions.
_MIDPOINT_INPUTS = ["q_a", "q_b", "q", "qd", "qdd", "F_a", "F_b"]


def _midpoint_force(params: Parameters, mode: str) -> tuple[Any, list[Expr], Expr]:
    """The symbolic model, the midpoint functions' inputs (``_MIDPOINT_INPUTS``) and the force carried to the
    instant, ``F0 + s n`` (see :func:`midpoint_function`)."""
    s = symbolic_model(params, mode)
    n = s.q.shape[0]
    jac = ca.Function("jacobian", [s.q], [s.J])
    qa, qb = ca.SX.sym("q_a", n), ca.SX.sym("q_b", n)
    Fa, Fb = ca.SX.sym("F_a", 4), ca.SX.sym("F_b", 4)
    na, nb, nm = (_null_vector_sx(jac(x)) for x in (qa, qb, s.q))
    F0 = ca.mtimes(s.J, ca.solve(ca.mtimes(s.J.T, s.J), s.tau))
    return s, [qa, qb, s.q, s.qd, s.qdd, Fa, Fb], F0 + 0.5 * (ca.dot(na, Fa) + ca.dot(nb, Fb)) * nm


@functools.lru_cache(maxsize=16)
def midpoint_power_function(params: Parameters, mode: str) -> ca.Function:
    """The actuator powers ``F * (J qd)`` [W] (4,) at the midpoint of an interval: the mechanical energy's Simpson
    rule.

    ``(q, qd, qdd, F_a, F_b) -> power``: the transcription's motion at the midpoint (n,) each and the forces at the
    interval's ends (4,) [N, N, N, N m]. The force there is the mean of the end forces projected onto
    ``J^T F = tau`` (:func:`projected_force`), cheaper than the null-space coordinate of :func:`midpoint_function`
    (no null vectors at the ends) and the same force history :func:`mechanical_energy` checks.
    """
    s = symbolic_model(params, mode)
    Fa, Fb = ca.SX.sym("F_a", 4), ca.SX.sym("F_b", 4)
    F = projected_force(s.J, s.tau, 0.5 * (Fa + Fb))
    return ca.Function("power_mid", [s.q, s.qd, s.qdd, Fa, Fb], [F * ca.mtimes(s.J, s.qd)],
                       ["q", "qd", "qdd", "F_a", "F_b"], ["power"])


def projected_force(J: Expr, tau: Expr, F: Expr) -> Expr:
    """``F`` (4,) moved onto ``J^T F = tau`` by the least-norm correction, ``F + J (J^T J)^-1 (tau - J^T F)``
    (J (4, n), tau (n,)): its null-space coordinate kept, ``J^T F = tau`` exact."""
    return F + ca.mtimes(J, ca.solve(ca.mtimes(J.T, J), tau - ca.mtimes(J.T, F)))


def warm_vmax(split: ForceSplit, vmax: NDArray | None) -> NDArray | None:
    """The actuator speed bounds of the warm start: ``vmax`` within the drives' ``w_max / r`` (4,)."""
    dr = split.drives
    if dr is None:
        return vmax
    v = dr.w_max / dr.r
    return v if vmax is None else np.minimum(vmax, v)


@dataclass(frozen=True)
class DriveExcess:
    """The largest excess over the drive limits of a resampled motion, each relative (0 where within).

    envelope : of |tm| over the torque-speed envelope, relative to the peak torque
    speed : of |w| over the maximum speed, relative to it
    rms : of the RMS torque over the motion over the rated torque, relative to it
    force : of the forces over fmin..fmax, relative to the range (the split within both boxes)
    """

    envelope: float
    speed: float
    rms: float
    force: float

    @property
    def worst(self) -> float:
        return max(self.envelope, self.speed, self.rms, self.force, 0.0)


def _null_vectors(J: NDArray) -> NDArray:
    """The unit null vectors of ``J^T`` (K, 4) for J (K, 4, 3): the signed cofactors, continuous in J."""
    JT = np.transpose(J, (0, 2, 1))
    n = np.stack([(-1) ** i * np.linalg.det(np.delete(JT, i, axis=2)) for i in range(4)], axis=1)
    return np.asarray(n / np.linalg.norm(n, axis=1, keepdims=True), dtype=float)


def forces_between(phase: OptimalPhase, mech: Mechanism, points: int) -> tuple[Trajectory, NDArray]:
    """The optimiser's forces carried between the nodes: ``points + 1`` samples an interval and their forces (K, 4).

    At each sample ``F = F0 + s n`` (``F0 = J (J^T J)^-1 tau`` the least-norm solution of ``J^T F = tau``, n the
    unit null vector of ``J^T``), the null-space coordinate s linear over each interval between the values of the
    optimiser's forces at its two ends: the same forces at the ends, ``J^T F = tau`` exactly in between. One mode
    of three coordinates (n = 3: one redundant actuator).
    """
    tr, F, _ = _carried(phase, mech, points)
    return tr, F


def _fine_state(phase: OptimalPhase, mech: Mechanism, points: int) -> tuple[Trajectory, NDArray, NDArray, NDArray]:
    """A phase at ``points + 1`` samples an interval (:meth:`~.result.OptimalPhase.fine`): the samples, J (K, 4, 3),
    tau (K, 3) and ``J^T J`` (K, 3, 3) there."""
    _, tr = phase.fine(points)
    st = mech.state(tr.q, tr.qd, tr.qdd, base=False).batched()
    J, tau = np.asarray(st.J, dtype=float), np.asarray(st.tau, dtype=float)
    return tr, J, tau, np.einsum("kij,kil->kjl", J, J)


def _check_points(phase: OptimalPhase, rate: float) -> int:
    """Samples an interval of ``phase`` (after the first) for a resampling at ``rate`` [Hz]: ``ceil(rate h)``."""
    return max(int(np.ceil(rate * phase.duration / phase.intervals - 1e-9)), 1)


def _carried(phase: OptimalPhase, mech: Mechanism, points: int) -> tuple[Trajectory, NDArray, NDArray]:
    """:func:`forces_between` and the Jacobians J (K, 4, 3) at its samples."""
    tr, J, tau, JTJ = _fine_state(phase, mech, points)
    F0 = np.einsum("kij,kj->ki", J, np.linalg.solve(JTJ, tau[:, :, None])[:, :, 0])
    n = _null_vectors(J)
    N, m = phase.intervals, int(points)
    nk = n.reshape(N, m + 1, 4)
    s0 = np.sum(nk[:, 0] * phase.F[:N], axis=1)
    s1 = np.sum(nk[:, -1] * phase.F[N:], axis=1)
    frac = np.arange(m + 1) / m
    sv = (s0[:, None] * (1 - frac) + s1[:, None] * frac).reshape(-1)
    return tr, F0 + sv[:, None] * n, J


def _trapezoid(values: NDArray, phase: OptimalPhase, points: int) -> NDArray:
    """The integral over a phase of ``values`` (K, 4) at its ``points + 1`` samples an interval (:meth:`fine`), the
    trapezoidal rule on each interval: (4,)."""
    m = int(points)
    h = phase.duration / phase.intervals / m
    v = values.reshape(phase.intervals, m + 1, -1)
    return np.asarray(h * (0.5 * (v[:, 0] + v[:, -1]) + v[:, 1:-1].sum(axis=1)).sum(axis=0), dtype=float)


def drive_excess(phases: Sequence[OptimalPhase], mechs: Sequence[Mechanism], split: ForceSplit,
                 points: int) -> DriveExcess:
    """The drive limits checked on the exact model between the nodes (see the module docstring).

    phases, mechs : the motion's phases and their mechanisms; split : ForceSplit with drives (the limits that
    hold, after any reserve); points : samples per interval (``points + 1``, both ends included).
    """
    dr = split.drives
    if dr is None:
        return DriveExcess(0.0, 0.0, 0.0, 0.0)
    env = speed = force = 0.0
    integral, duration = np.zeros(4), 0.0
    lo, hi = split.lower, split.upper
    rng = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    for ph, mech in zip(phases, mechs, strict=True):
        tr, F, J = _carried(ph, mech, points)
        out = drive_outputs(dr, np.einsum("nij,nj->ni", J, tr.qd),
                            actuator_accelerations(mech, tr.q, qd=tr.qd, qdd=tr.qdd), F=F)
        env = max(env, float(np.max((np.abs(out.tm) - dr.envelope(out.w)) / dr.peak)))
        speed = max(speed, float(np.max(np.abs(out.w) / dr.w_max - 1.0)))
        with np.errstate(invalid="ignore"):
            fx = np.maximum(np.maximum(F - hi, lo - F), 0.0) / rng
        force = max(force, float(np.max(np.where(np.isfinite(fx), fx, 0.0))))
        integral += _trapezoid(out.tm**2, ph, points)
        duration += ph.duration
    rms = float(np.max(np.sqrt(integral / duration) / dr.rated - 1.0)) if duration > 0 else 0.0
    out_ = DriveExcess(envelope=max(env, 0.0), speed=max(speed, 0.0), rms=max(rms, 0.0), force=force)
    LOG.debug("optimize: drive limits between the nodes: %s", out_)
    return out_



def motor_power(drives: Drives, tm: NDArray, w: NDArray, load: NDArray) -> NDArray:
    """The motors' mechanical power as the energy objective counts it [W], (K, 4): ``tm w`` with the load power
    ``P = F d'`` (``load``) over eta when driving and times eta when braking, ``tm w - (1 / eta - eta) min(0, P)``
    (see the module docstring)."""
    return np.asarray(tm * w - (1.0 / drives.eta - drives.eta) * np.minimum(load, 0.0), dtype=float)


def electrical_energy(phases: Sequence[OptimalPhase], mechs: Sequence[Mechanism], drives: Drives, *, regen: bool,
                      rate: float = CHECK_RATE) -> float:
    """The electrical energy of a motion [J] on the exact model (exact sign), resampled at ``rate`` [Hz].

    Every interval is cut into ``ceil(rate h)`` pieces, the forces carried between the nodes as
    :func:`forces_between`, and ``sum_i (max(0, pm_i) + R_i (tm_i / kt_i)^2)`` (``pm_i`` without the ``max``
    with ``regen``; :func:`motor_power`) integrated by the trapezoidal rule: the independent check of the
    optimiser's quadrature. phases, mechs : the motion's phases and their mechanisms; drives : with kt and R.
    """
    if drives.kt is None or drives.R is None:
        raise ValueError("electrical_energy needs torque_constant and resistance on every drive")
    total = 0.0
    for ph, mech in zip(phases, mechs, strict=True):
        points = _check_points(ph, rate)
        tr, F, J = _carried(ph, mech, points)
        v = np.einsum("nij,nj->ni", J, tr.qd)
        out = drive_outputs(drives, v, actuator_accelerations(mech, tr.q, qd=tr.qd, qdd=tr.qdd), F=F)
        pm = motor_power(drives, out.tm, out.w, F * v)
        p = (pm if regen else np.maximum(pm, 0.0)) + drives.R / drives.kt**2 * out.tm**2
        total += float(np.sum(_trapezoid(p, ph, points)))
    return total


def projected_between(phase: OptimalPhase, mech: Mechanism, points: int) -> tuple[Trajectory, NDArray, NDArray]:
    """The optimiser's forces carried between the nodes as the mechanical energy carries them: ``points + 1`` samples
    an interval (:meth:`~.result.OptimalPhase.fine`), at each the end forces interpolated linearly in time and
    projected onto ``J^T F = tau`` (:func:`projected_force`); returns the samples, their forces (K, 4) and
    Jacobians (K, 4, 3). The end forces themselves at both ends."""
    tr, J, tau, JTJ = _fine_state(phase, mech, points)
    N, m = phase.intervals, int(points)
    frac = np.arange(m + 1) / m
    Fl = (phase.F[:N, None, :] * (1 - frac)[None, :, None] + phase.F[N:, None, :] * frac[None, :, None]).reshape(-1, 4)
    r = tau - np.einsum("kij,ki->kj", J, Fl)
    F = Fl + np.einsum("kij,kj->ki", J, np.linalg.solve(JTJ, r[:, :, None])[:, :, 0])
    return tr, F, J


def mechanical_energy(phases: Sequence[OptimalPhase], mechs: Sequence[Mechanism], *,
                      rate: float = CHECK_RATE) -> float:
    """The mechanical energy ``integral of sum_i |F_i d_i'| dt`` of a motion [J] on the exact model, resampled at
    ``rate`` [Hz]: every interval cut into ``ceil(rate h)`` pieces, the forces carried as
    :func:`projected_between`, the trapezoidal rule (the independent check of the optimiser's Simpson rule)."""
    total = 0.0
    for ph, mech in zip(phases, mechs, strict=True):
        points = _check_points(ph, rate)
        tr, F, J = projected_between(ph, mech, points)
        total += float(np.sum(_trapezoid(np.abs(F * np.einsum("nij,nj->ni", J, tr.qd)), ph, points)))
    return total


def energy_check(phases: Sequence[OptimalPhase], mechs: Sequence[Mechanism], drives: Drives | None, *, regen: bool,
                 objective: float) -> float:
    """The resampled exact energy of an optimum [J] at :data:`CHECK_RATE`: :func:`electrical_energy` with drives that
    have kt and R, else :func:`mechanical_energy`; logs a warning when it differs from the optimiser's ``objective``
    [J] by more than :data:`ENERGY_TOLERANCE` of the larger magnitude (too few intervals for the motion: refine the
    grid)."""
    elec = is_electrical("energy", drives)
    exact = electrical_energy(phases, mechs, drives, regen=regen) if elec and drives is not None else \
        mechanical_energy(phases, mechs)
    diff = abs(exact - objective)
    if diff > ENERGY_TOLERANCE * max(abs(exact), abs(objective)):
        LOG.warning("optimize: the %s energy resampled at %.0f Hz on the exact model is %.6g J, the "
                    "optimiser's %.6g J (%.3g J apart): use more intervals", "electrical" if elec else "mechanical",
                    CHECK_RATE, exact, objective, diff)
    return exact
