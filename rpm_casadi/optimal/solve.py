"""Optimal motions between poses and through the mode switch: :class:`OptimalProblem` and :func:`optimize`."""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NoReturn

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.modes import Mode, get_mode
from ..description.parameters import Parameters
from ..description.workspace import LIMIT_NAMES
from ..distribution import ForceSplit, SplitLike, as_split
from ..errors import ConvergenceError, InfeasibleError, InputError, RpmError, WorkspaceError
from ..logs import progress_bar, shows_progress
from ..mechanism import ForceDistribution, KinematicState, Mechanism, MechanismLike, as_mechanism, distribute_state
from ..model.batch import evaluate
from ..topp import ActuatorSpeed, time_optimal
from ..trajectories.motion import Motion
from ..trajectories.paths import SegmentPath
from ..trajectories.quintic import QuinticMotion
from .compiled import optimiser_midpoint_function, optimiser_node_function, optimiser_null_function
from .drive_terms import drive_excess, energy_check, warm_vmax
from .objectives import check_objective, check_regen, is_electrical
from .options import VIOLATION_TOL, IpoptOptions, Refinement
from .problem import (
    DEFAULT_LIMITS,
    LIMIT_MARGIN,
    PhaseSpec,
    PhaseVariables,
    Transcription,
    Value,
    WarmStart,
    limit_sides,
    uses_null_form,
)
from .result import OptimalMotion, OptimalPhase
from .switch import PAPER_SWITCH, check_switch, switch_poses, switch_q4

__all__ = ["DEFAULT_INTERVALS", "DEFAULT_MARGIN", "MIN_COARSE", "OptimalProblem", "VIOLATION_TOL", "optimize"]

LOG = logging.getLogger(__name__)

#: Default workspace margin [m]: each square root of Eq. (6) at least this long. Without one the effort and
#: energy optima ride on the workspace boundary, where a link stands normal to its slider (a singularity).
DEFAULT_MARGIN = 0.01
#: Default number of intervals per phase.
DEFAULT_INTERVALS = 100
#: The fewest intervals per phase of the default coarse start (``coarse=None``: a quarter of the intervals).
MIN_COARSE = 20
#: IPOPT options of a re-solve from the previous solution (primal and dual), after the bounds were tightened a little.
WARM_RESTART = {"warm_start_init_point": "yes", "mu_init": 1e-7, "warm_start_bound_push": 1e-9,
                "warm_start_mult_bound_push": 1e-9, "warm_start_slack_bound_push": 1e-9, "warm_start_bound_frac": 1e-9,
                "warm_start_slack_bound_frac": 1e-9}
#: A pose as the transcription takes it.
PoseLike = ArrayLike
#: A switch configuration: (theta, z), (theta, phi, x, z) or a mapping of them [rad, m].
SwitchLike = Mapping[str, float] | Sequence[float]


# -- the force splits the optimiser checks with (the exact one, within the problem's bounds) -------------------
def _exact_split(mech: Mechanism, q: NDArray, qd: NDArray, qdd: NDArray, split: ForceSplit) -> ForceDistribution:
    """The bounded ``exact`` split (min F^T W F within the bounds) of ``split``'s bounds and weights."""
    return mech.distribute(q, qd, qdd, split=_exact(split))


def _exact_split_state(mech: Mechanism, st: KinematicState, split: ForceSplit) -> ForceDistribution:
    return distribute_state(st, split=_exact(split), compiled=mech.compiled)


def _exact(split: ForceSplit) -> ForceSplit:
    """``split`` with the method ``exact`` (its weights and bounds kept)."""
    if split.method == "exact":
        return split
    return ForceSplit("exact", weights=split.weights, fmin=split.fmin, fmax=split.fmax, cond_max=split.cond_max)


def _pose(mode: str | Mode, q: NDArray) -> str:
    return ", ".join(f"{c}={v:.6g}" for c, v in zip(get_mode(mode).coordinates, q, strict=True))


def _vector(value: ArrayLike, n: int, name: str) -> NDArray:
    try:
        v = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be {n} numbers, got {value!r}") from exc
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise InputError(f"{name} must be {n} finite numbers, got {value!r}")
    return v


def _check_vmax(vmax: ArrayLike | None) -> NDArray | None:
    if vmax is None:
        return None
    v = np.asarray(vmax, dtype=float).reshape(-1)
    if v.size == 1:
        v = np.full(4, v[0])
    if v.shape != (4,) or np.any(np.isnan(v)) or np.any(v <= 0):
        raise InputError(f"vmax must be one positive number or four (m/s for d1-d3, rad/s for d4), got {vmax!r}")
    return v


def _range_scale(lo: NDArray, hi: NDArray) -> NDArray:
    """Each bound's range, or where one side is infinite the size of the finite one (at least 1)."""
    rng = hi - lo
    one = np.maximum(np.where(np.isfinite(lo), np.abs(lo), 0.0), np.where(np.isfinite(hi), np.abs(hi), 0.0))
    return np.where(np.isfinite(rng), rng, np.maximum(one, 1.0))


def _shrunk(lo: NDArray, hi: NDArray, shrink: float) -> tuple[NDArray, NDArray]:
    rng = _range_scale(lo, hi)
    return lo + shrink * rng, hi - shrink * rng


def _check_pose(mech: Mechanism, q: NDArray, what: str, margin: float) -> None:
    """Reach (naming the limb), the mechanism's range limits (naming the limit), then the workspace margin."""
    try:
        mech.check_reach(q)
    except WorkspaceError as exc:
        text = "is unreachable" if exc.limit == "reach" else f"breaks the mechanism limit {exc.limit}"
        raise WorkspaceError(f"the {what} pose {text}: {exc}", limb=exc.limb, shortfall=exc.shortfall, limit=exc.limit,
                             value=exc.value, bound=exc.bound) from None
    if margin > 0:
        rad = np.asarray(mech.functions["reach"](q)[0]).reshape(-1)
        if np.any(rad < margin**2):
            limb = int(np.argmin(rad)) + 1
            root = math.sqrt(max(float(rad[limb - 1]), 0.0))
            raise WorkspaceError(
                f"the {what} pose ({_pose(mech.mode, q)}) is within the workspace margin: the square root of limb "
                f"{limb}'s radicand is {root:.4g} m, below the margin {margin:g} m; lower the margin or move the pose",
                limb=limb, shortfall=margin - root)


def _check_static(mech: Mechanism, q: NDArray, what: str, split: ForceSplit) -> None:
    """The load of gravity at rest at ``q`` must have a split within the bounds (G in the feasible-force
    zonotope; the exact split decides it for infinite bounds too)."""
    rest = _exact_split(mech, q, np.zeros_like(q), np.zeros_like(q), split)
    if not bool(rest.feasible):
        F = rest.F
        raise InfeasibleError(
            f"the static load alone breaks the force bounds at the {what} pose ({_pose(mech.mode, q)}): no split of "
            f"the forces within fmin..fmax holds the mechanism there at rest (the nearest split is "
            f"F = {np.array2string(F, precision=4)}); widen the bounds or move the pose",
            s=0.0 if what != "end" else 1.0, pose=q)


def _warm_motion(mech: Mechanism, q0: NDArray, q1: NDArray, duration: float | None, split: ForceSplit,
                 vmax: NDArray | None) -> Motion | QuinticMotion:
    """A guess of one phase: the time-optimal law along the segment (free duration) or the quintic."""
    if duration is None and split.finite and np.any(q1 != q0):
        try:
            speed = [ActuatorSpeed(vmax)] if vmax is not None else []
            return time_optimal(SegmentPath(q0, q1, mode=mech.mode.name), mech,
                                split=split.replace(method="exact"), constraints=speed, grid=200, verify=False)
        except RpmError:
            pass
    T = duration if duration is not None else 1.0
    return QuinticMotion(mech.mode, tuple(q0), tuple(q1), duration=T)


def _warm_start(mech: Mechanism, motion: Motion | QuinticMotion, N: int, split: ForceSplit) -> WarmStart:
    T = motion.duration
    tn = np.linspace(0.0, T, N + 1) + motion.t0
    q, qd, _ = motion.evaluate(tn)
    _, _, qdd = motion.evaluate(0.5 * (tn[:-1] + tn[1:]))
    qq = np.vstack([q[:-1], q[1:]])
    qqd = np.vstack([qd[:-1], qd[1:]])
    qqdd = np.vstack([qdd, qdd])
    F = _exact_split(mech, qq, qqd, qqdd, split).F
    return WarmStart(q=q, qd=qd, qdd=qdd, F=F, duration=T)


def _refined(phase: OptimalPhase, N: int) -> WarmStart:
    """A coarse solution on N intervals: the motion at the new nodes (exact: a quadratic piece each), the forces
    linear in time on each coarse interval between its two force columns (no split: the coarse motion can leave a
    mechanism limit between its nodes, where the model refuses to split)."""
    T, Nc = phase.duration, phase.intervals
    tn = np.linspace(0.0, T, N + 1)
    mid = 0.5 * (tn[:-1] + tn[1:])
    q, qd, _ = phase.evaluate(tn + phase.t0)
    _, _, qdd = phase.evaluate(mid + phase.t0)
    hc = T / Nc
    k = np.clip(np.floor(mid / hc).astype(int), 0, Nc - 1)
    a = np.clip(tn[:-1] / hc - k, 0.0, 1.0)[:, None]
    b = np.clip(tn[1:] / hc - k, 0.0, 1.0)[:, None]
    F0, F1 = phase.F[k], phase.F[Nc + k]
    F = np.vstack([(1 - a) * F0 + a * F1, (1 - b) * F0 + b * F1])
    return WarmStart(q=q, qd=qd, qdd=qdd, F=F, duration=T)


def _scales(mechs: Sequence[Mechanism], warm: list[WarmStart], objective: str,
            split: ForceSplit) -> tuple[NDArray, NDArray, dict[str, float]]:
    """Typical forces (4,) and actuator speeds (4,) of the guess, and its objective and effort values."""
    lo, hi, weights = split.lower, split.upper, split.w
    Fw = np.vstack([w.F for w in warm])
    peak = np.maximum(np.abs(Fw).max(axis=0), 1e-3)
    finite = np.maximum(np.where(np.isfinite(lo), np.abs(lo), 0), np.where(np.isfinite(hi), np.abs(hi), 0))
    fscale = np.where(finite > 0, finite, peak)
    v = np.vstack([np.abs(np.einsum("nij,nj->ni", m.jacobian(w.q), w.qd)) for m, w in zip(mechs, warm, strict=True)])
    vscale = np.maximum(v.max(axis=0), 1e-3)
    effort = energy = 0.0
    for m, w in zip(mechs, warm, strict=True):
        N = len(w.qdd)
        h = w.duration / N
        effort += h / 2 * float(np.sum(weights * w.F**2))
        J = m.jacobian(np.vstack([w.q[:-1], w.q[1:]]))
        vv = np.einsum("nij,nj->ni", J, np.vstack([w.qd[:-1], w.qd[1:]]))
        energy += h / 2 * float(np.sum(np.abs(w.F * vv)))
    duration = sum(w.duration for w in warm)
    obj = {"time": duration, "effort": effort, "energy": energy}[objective]
    return fscale, vscale, {"objective": max(obj, 1e-9), "effort": max(effort, 1e-9)}


def _violation(phase: OptimalPhase, mech: Mechanism, split: ForceSplit, vmax: NDArray | None, points: int) -> float:
    """Largest excess of the exact split's forces (and the speeds) over the bounds between the nodes, relative."""
    _, tr = phase.fine(points)
    st = mech.state(tr.q, tr.qd, tr.qdd, base=False)
    F = _exact_split_state(mech, st, split).F
    lo, hi = split.lower, split.upper
    scale = _range_scale(lo, hi)
    excess = np.maximum(np.maximum(F - hi, lo - F), 0.0) / scale
    worst = float(np.max(np.where(np.isfinite(excess), excess, 0.0)))
    if vmax is not None:
        v = np.abs(np.einsum("nij,nj->ni", st.J, tr.qd))
        worst = max(worst, float(np.max(np.where(np.isfinite(vmax), (v - vmax) / vmax, 0.0))))
    return max(worst, 0.0)


def _limit_excess(phase: OptimalPhase, mech: Mechanism, points: int) -> tuple[NDArray, NDArray]:
    """How far the motion between the nodes goes below each range limit's lower and above its upper bound (11,) each
    [m, rad] (0 where within; z must stay above z_min by LIMIT_MARGIN / 2)."""
    _, tr = phase.fine(points)
    values = evaluate(mech.functions["limits"], len(tr.q), tr.q)[0]
    lo, hi, has_lo, has_hi = limit_sides(mech.params)
    lo = lo.copy()
    lo[0] += 0.5 * LIMIT_MARGIN
    with np.errstate(invalid="ignore"):
        below = np.where(has_lo, np.nanmax(lo - values, axis=0), -np.inf)
        above = np.where(has_hi, np.nanmax(values - hi, axis=0), -np.inf)
    return np.maximum(below, 0.0), np.maximum(above, 0.0)


def _coarse_intervals(coarse: object, intervals: int, objective: str) -> int:
    """The intervals per phase of the coarse start (0: none): ``coarse``, or by default for ``effort`` and ``energy``
    a quarter of ``intervals`` where that is at least :data:`MIN_COARSE` (``time``, whose barrier starts over on
    the fine grid, gains nothing from it)."""
    if coarse is None:
        return intervals // 4 if intervals // 4 >= MIN_COARSE and objective != "time" else 0
    if isinstance(coarse, bool) or not isinstance(coarse, (int, np.integer)) or not (
            coarse == 0 or 2 <= coarse < intervals):
        raise InputError(f"coarse must be 0 (no coarse start) or an integer from 2 to intervals - 1 = {intervals - 1}, "
                         f"got {coarse!r}")
    return int(coarse)


def _check_options(name: str, split: ForceSplit, margin: object, intervals: object) -> None:
    if not (isinstance(margin, (int, float)) and math.isfinite(margin) and margin >= 0):
        raise InputError(f"margin must be a non-negative distance in metres, got {margin!r}")
    if not (isinstance(intervals, (int, np.integer)) and 2 <= intervals <= 100_000):
        raise InputError(f"intervals must be an integer from 2 to 100000, got {intervals!r}")
    if name == "time" and not split.finite:
        raise InputError("the time objective needs finite fmin and fmax for all four actuators in split= "
                         "(without them the motion could be arbitrarily fast), e.g. "
                         "split=ForceSplit('exact', fmin=-5, fmax=5)")


def _phase_poses(start: PoseLike, end: PoseLike, mode: Mode | None, switch: SwitchLike | None,
                 segment: bool) -> tuple[list[str], list[tuple[NDArray, NDArray]], tuple[float, float] | None]:
    """The phases' modes, their (start, end) poses (the switch guess where it is free) and the fixed switch.

    A phase whose two ends are given and equal is refused: there is no motion to optimise (the time objective
    would report its smallest duration, 1 ms)."""
    if mode is not None:
        if mode.name not in ("1R2T", "2R1T"):
            raise InputError(f"the mechanism's mode must be 1R2T or 2R1T, got {mode.name}")
        if switch is not None:
            raise InputError("a switch configuration is for a reconfiguration (mechanism None); drop the switch or "
                             "give None for the mechanism")
        coords = ",".join(mode.coordinates)
        q0 = _vector(start, 3, f"start ({mode.name} {coords})")
        q1 = _vector(end, 3, f"end ({mode.name} {coords})")
        if np.array_equal(q0, q1):
            raise InputError(f"start and end are the same pose ({_pose(mode, q0)}); an optimal motion needs two "
                             "distinct poses")
        return [mode.name], [(q0, q1)], None
    if segment:
        raise InputError("segment keeps one mode's straight path; give a mechanism or a mode, not None")
    sw = check_switch(switch) if switch is not None else None
    s1, s2 = switch_poses(*(sw if sw is not None else PAPER_SWITCH))
    q0, q1 = _vector(start, 3, "start (1R2T theta,x,z)"), _vector(end, 3, "end (2R1T theta,phi,z)")
    if sw is not None:
        for q, pose, m, what in ((q0, s1, "1R2T", "start"), (q1, s2, "2R1T", "end")):
            if np.allclose(q, pose, rtol=0.0, atol=1e-12):
                other = "2R1T" if m == "1R2T" else "1R2T"
                raise InputError(f"the {what} pose is the fixed switch configuration ({_pose(m, q)}): the {m} phase "
                                 f"would not move; optimise the {other} motion alone (mechanism {other!r})")
    return ["1R2T", "2R1T"], [(q0, np.array(s1, float)), (np.array(s2, float), q1)], sw


def _check_limits(mech: Mechanism, q: NDArray, what: str, limits: Mapping[str, tuple[float, float]]) -> None:
    for c, v in zip(mech.mode.coordinates, q, strict=True):
        lim = limits.get(c)
        if lim is not None and not lim[0] <= v <= lim[1]:
            raise InputError(f"the {what} pose has {c} = {v:.6g}, outside the pose limits {lim[0]:.6g}..{lim[1]:.6g} "
                             f"[{'rad' if c in ('theta', 'phi') else 'm'}]; move it or widen the limits")


def _check_ends(mechs: Sequence[Mechanism], poses: Sequence[tuple[NDArray, NDArray]], sw: tuple[float, float] | None,
                split: ForceSplit, margin: float, limits: Mapping[str, tuple[float, float]]) -> None:
    """Pose limits, reach, margin and static load at the start, the end and a fixed switch configuration."""
    _check_pose(mechs[0], poses[0][0], "start", margin)
    _check_pose(mechs[-1], poses[-1][1], "end", margin)
    _check_limits(mechs[0], poses[0][0], "start", limits)
    _check_limits(mechs[-1], poses[-1][1], "end", limits)
    if len(mechs) == 2 and sw is not None:
        _check_limits(mechs[0], poses[0][1], "switch", limits)
        _check_limits(mechs[1], poses[1][0], "switch", limits)
    _check_static(mechs[0], poses[0][0], "start", split)
    _check_static(mechs[-1], poses[-1][1], "end", split)
    if len(mechs) == 2 and sw is not None:
        _check_pose(mechs[0], poses[0][1], "switch", margin)
        _check_static(mechs[0], poses[0][1], "switch", split)
        _check_static(mechs[1], poses[1][0], "switch", split)


class OptimalProblem:
    """An open optimal-control problem: the transcription of an optimal motion, built but not solved.

    Add constraints and costs in the decision variables, then :meth:`solve`; :func:`optimize`
    is ``OptimalProblem(...).solve()``.

    Parameters
    ----------
    mech : Mechanism, mode name or None
        The mechanism of a one-mode motion (``"1R2T"``/``"2R1T"`` builds one with ``params``), or
        None for a reconfiguration: a 1R2T phase from ``start`` to a switch configuration (where
        the mechanism stops and changes mode), then a 2R1T phase to ``end``.
    start, end : array, shape (3,)
        The end poses in the coordinates of their phase's mode [rad, m]: 1R2T ``(theta, x, z)``,
        2R1T ``(theta, phi, z)``. Both at rest. They must differ (a one-mode motion).
    objective : str
        ``time`` (shortest; ``split`` needs finite bounds), ``effort`` (integral of F^T W F over
        ``duration``) or ``energy`` (integral of sum |f_i d_i'| over ``duration``).
    split : ForceSplit or str, optional
        The force bounds (``fmin <= F <= fmax`` at every force variable: the constraint) and W
        (normalised, :attr:`ForceSplit.w`; the effort objective and the regularisation); its
        method is the one for splitting the output forces (:attr:`OptimalMotion.split`). Default
        ``ForceSplit("exact")``, unbounded. With ``drives=`` the drive limits hold too, at and
        between the nodes (motor speed, torque-speed envelope, RMS torque over the motion against
        the rated torque; :mod:`~rpm_casadi.optimal.drive_terms`), and fmin/fmax are optional.
    duration : float [s], optional
        Duration of each phase, for effort and energy; left out for time.
    vmax : float or array of 4, optional
        Actuator speed bounds ``|d_i'| <= vmax_i`` [m/s, m/s, m/s, rad/s] at every node.
    margin : float [m]
        Each square root of Eq. (6) (the slider-axis component of each link) stays at least this
        long at every node (default 10 mm; 0 still keeps each radicand above (0.1 mm)^2).
    limits : mapping, optional
        Coordinate name (theta, phi, x, z) -> (lower, upper) [rad, m] at every node; default
        :data:`~rpm_casadi.optimal.problem.DEFAULT_LIMITS` (|theta|, |phi| <= 30 deg,
        |x| <= 100 mm, 150 mm <= z <= 300 mm); coordinates not named are free. The mechanism
        limits of the parameters (z > z_min, strokes d1-d4, joint angles) hold in addition, at
        every output sample.
    intervals : int
        N, intervals per phase (default 100).
    switch : (theta, z), (theta, phi, x, z) or a mapping, optional
        Fix the switch configuration (reconfiguration only); default: a decision variable.
    segment : bool
        Keep the path on the straight segment from ``start`` to ``end`` (one mode only): only the
        timing is free, as in :func:`rpm_casadi.time_optimal`.
    params : Parameters, optional
        With a mode name or None; a Mechanism brings its own.
    compiled : bool, optional
        The NLP's node function and its exact derivatives as C compiled once per (parameters,
        mode) into the cache (default: on unless ``RPM_CASADI_COMPILE=0``), else CasADi's SX
        virtual machine. With a mode name or None; a Mechanism brings its own.
    ipopt : IpoptOptions, optional
        Tolerance, iterations, print level, barrier strategy, jit, further IPOPT options.
    refine : Refinement, optional
        The check between the nodes after each solve and the re-solves with tightened bounds.
    regen : bool
        With the electrical energy (``energy`` with drives that have torque constants and
        resistances): braking power recovered; default False (counted as zero).
    reserve : float in [0, 1)
        The fraction of every bound kept free for feedback (:meth:`ForceSplit.reserved`: a force box
        shrinks about its centre, the drives' peak torques are derated); default 0.
    coarse : int, optional
        Start from the optimum of the same problem on this many intervals per phase (solved once when
        :meth:`solve` runs, not checked between its nodes; its motion at the nodes, its forces and
        its switch configuration are the guess). None (default): a quarter of ``intervals`` for
        ``effort`` and ``energy`` where that is at least :data:`MIN_COARSE`, none for ``time`` or
        with ``ipopt.jit`` (it would compile a second NLP); 0: none. It is skipped once a constraint
        or cost of your own was added (the coarse problem would not have it).

    Attributes
    ----------
    opti : casadi.Opti
        The NLP: add your own variables, parameters, initial values there.
    phases : list of PhaseVariables
        Per phase the decision variables ``q``, ``qd`` (n, N + 1), ``qdd`` (n, N), ``F`` (4, 2N)
        and ``T``, CasADi MX (one column a node; see :class:`~rpm_casadi.optimal.PhaseVariables`).
    mechanisms : list of Mechanism
        The mechanism of each phase.
    split : ForceSplit
        The split the constraints use: ``split`` reserved by ``reserve``.
    objective : str
    reserve : float

    Raises
    ------
    InputError
        Unknown objective, a missing or given-but-unused duration, bad bounds, poses or options,
        equal end poses.
    WorkspaceError
        The start, end or fixed switch pose is out of reach (naming the limb), outside a mechanism
        limit of the parameters (``limit`` names it) or within the margin.
    InfeasibleError
        The static load alone breaks the bounds at an end pose.

    Examples
    --------
    >>> import casadi as ca
    >>> import rpm_casadi as rc
    >>> from rpm_casadi.trajectories import PAPER_POSES
    >>> start, end = PAPER_POSES["1R2T"]
    >>> prob = rc.OptimalProblem("1R2T", start, end, objective="effort", duration=1.0, intervals=10)
    >>> ph = prob.phases[0]
    >>> prob.subject_to(ph.q[2, :] <= 0.26)          # z at most 260 mm at every node
    >>> prob.add_cost(1e-3 * ca.sumsqr(ph.qdd) * ph.h)  # smoother accelerations
    >>> m = prob.solve()                              # doctest: +SKIP
    """

    def __init__(self, mech: MechanismLike | None, start: PoseLike, end: PoseLike, *, objective: str = "time",
                 split: SplitLike = None, duration: float | None = None, vmax: ArrayLike | None = None,
                 margin: float = DEFAULT_MARGIN, limits: Mapping[str, tuple[float, float]] | None = None,
                 intervals: int = DEFAULT_INTERVALS, switch: SwitchLike | None = None, segment: bool = False,
                 params: Parameters | None = None, compiled: bool | None = None, ipopt: IpoptOptions | None = None,
                 refine: Refinement | None = None, regen: bool = False, reserve: float = 0.0,
                 coarse: int | None = None) -> None:
        name = check_objective(objective, duration)
        fs = as_split("exact" if split is None else split).reserved(reserve)
        self.reserve = float(reserve)
        rg = check_regen(regen, name, fs.drives)
        rest = fs.at_rest()  # (without drives: fs; with them the box they admit at rest)
        vm = _check_vmax(vmax)
        _check_options(name, rest, margin, intervals)
        self._coarse = _coarse_intervals(coarse, int(intervals), name)
        # (the coarse problem of _coarse_start: the same options, the split already reserved)
        self._args: dict[str, Any] = {"start": start, "end": end, "objective": objective, "split": fs,
                                      "duration": duration, "vmax": vmax, "margin": margin, "limits": limits,
                                      "switch": switch, "segment": segment, "ipopt": ipopt, "regen": regen}
        self._user_changed = False
        self.ipopt = IpoptOptions() if ipopt is None else ipopt
        self.refine = Refinement() if refine is None else refine
        if not isinstance(self.ipopt, IpoptOptions) or not isinstance(self.refine, Refinement):
            raise InputError("ipopt= takes an IpoptOptions and refine= a Refinement")
        if coarse is None and self.ipopt.jit:  # (a coarse start would compile a second NLP)
            self._coarse = 0
        if mech is None:
            mechs_given: list[Mechanism] | None = None
            mode = None
        else:
            m0 = as_mechanism(mech, params=params, compiled=compiled)
            mechs_given, mode = [m0], m0.mode
        modes, poses, sw = _phase_poses(start, end, mode, switch, segment)
        mechs = mechs_given or [Mechanism(mn, params, compiled=compiled) for mn in modes]
        p = mechs[0].params
        _check_ends(mechs, poses, sw, rest, margin, DEFAULT_LIMITS if limits is None else limits)

        N = int(intervals)
        T = None if name == "time" or duration is None else float(duration)  # (check_objective: a duration unless time)
        specs = []
        for j, (mn, (q0, q1)) in enumerate(zip(modes, poses, strict=True)):
            first, last = j == 0, j == len(modes) - 1
            specs.append(PhaseSpec(mode=mn, start=q0 if (first or sw is not None) else None,
                                   end=q1 if (last or sw is not None) else None, duration=T, segment=segment))
        t_setup = time.perf_counter()
        warm_motions = [_warm_motion(mc, q0, q1, T, rest, warm_vmax(fs, vm))
                        for mc, (q0, q1) in zip(mechs, poses, strict=True)]
        warm = [_warm_start(mc, wm, N, rest) for mc, wm in zip(mechs, warm_motions, strict=True)]
        fscale, vscale, scales = _scales(mechs, warm, name, rest)
        t_warm = time.perf_counter() - t_setup
        t1 = time.perf_counter()
        jit = self.ipopt.jit
        wish = {mn: False if jit else mc.compiled for mn, mc in zip(modes, mechs, strict=True)}  # (jit: the SX graphs)
        nodes = {mn: optimiser_node_function(p, mn, c) for mn, c in wish.items()}
        mechanical = name == "energy" and not is_electrical(name, fs.drives)
        mids = {mn: optimiser_midpoint_function(p, mn, c) for mn, c in wish.items()} if mechanical else {}
        nulls = {mn: optimiser_null_function(p, mn, c) for mn, c in wish.items()} if uses_null_form(name, fs.drives) \
            else {}
        tr = Transcription(specs, objective=name, params=p, intervals=N, fmin=fs.lower, fmax=fs.upper, vmax=vm,
                           margin=margin, weights=fs.w, switch=sw, fscale=fscale, vscale=vscale, scales=scales,
                           limits=limits, node_functions=nodes, drives=fs.drives, regen=rg, midpoint_functions=mids,
                           null_functions=nulls)
        tr.set_initial(warm, sw if sw is not None else PAPER_SWITCH)
        self._tr, self._sw, self._vm, self._poses, self._modes = tr, sw, vm, poses, modes
        self._timings = {"warm_start": t_warm, "build": time.perf_counter() - t1}
        self.mechanisms = mechs
        self.split = fs
        self.objective = name
        self.margin = float(margin)

    def __repr__(self) -> str:
        return (f"OptimalProblem({' -> '.join(self._modes)}, objective {self.objective}, "
                f"{self._tr.N} intervals per phase)")

    @property
    def opti(self) -> ca.Opti:
        """The :class:`casadi.Opti` of the transcription."""
        return self._tr.opti

    @property
    def phases(self) -> list[PhaseVariables]:
        """The decision variables of each phase (see :class:`~rpm_casadi.optimal.PhaseVariables`)."""
        return self._tr.variables

    def subject_to(self, constraint: Any) -> None:
        """Add a constraint of the decision variables, e.g. ``prob.subject_to(ph.q[2, :] >= 0.2)``.

        It holds where it is written: a constraint on the node columns holds at the nodes; to hold it
        between them too, constrain :meth:`PhaseVariables.between` as well.
        """
        try:
            self._tr.opti.subject_to(constraint)
        except (RuntimeError, NotImplementedError, TypeError) as exc:
            raise InputError(f"subject_to needs a constraint (==, <= or >=) of the problem's variables such as "
                             f"ph.q[2, :] >= 0.2, got {type(constraint).__name__} {str(constraint)[:60]}") from exc
        self._user_changed = True

    def add_cost(self, expr: Any) -> None:
        """Add a scalar expression of the decision variables to the objective, in its units (s, N^2 s or J).

        The result reports the objective without it (:attr:`OptimalMotion.objective_value`) and its
        value apart (:attr:`OptimalMotion.added_cost`).
        """
        self._tr.add_cost(expr)
        self._user_changed = True

    def solve(self, *, progress: bool = False) -> OptimalMotion:
        """Solve with IPOPT, check the motion between the nodes, re-solve with tightened bounds until it holds.

        Parameters
        ----------
        progress : bool
            Draw a progress bar of IPOPT's iterations on a terminal.

        Returns
        -------
        OptimalMotion

        Raises
        ------
        InfeasibleError
            IPOPT finds the problem infeasible.
        ConvergenceError
            IPOPT stops without converging (status and iteration count in the message), or the motion
            between the nodes still breaks the force bounds or a mechanism limit after
            ``refine.max_solves`` solves.
        SolverError
            IPOPT could not be started (e.g. the jit compile failed).
        """
        tr = self._tr
        t_coarse = 0.0
        if self._coarse and not self._user_changed:
            t_coarse = time.perf_counter()
            self._coarse_start()
            t_coarse = time.perf_counter() - t_coarse
        with progress_bar(None, desc="optimize", progress=progress, unit="iter") as bar:
            if shows_progress(progress):
                tr.opti.callback(lambda i: bar.update(1) if i > 0 else None)  # (0: the starting point)
            try:
                run = self._refine()
            finally:
                if shows_progress(progress):
                    tr.opti.callback()
        value = run.value
        assert value is not None  # (_refine returns after a successful solve only)
        swv = tr.switch_value(value) if self._sw is None else self._sw  # (None in one mode only)
        objective = tr.objective_value(value)
        check, timings = None, {**self._timings, "coarse": t_coarse, "solve": run.solve_time}
        if self.objective == "energy":  # (the energy against its exact resampling)
            t_check = time.perf_counter()
            check = energy_check(run.phases, self.mechanisms, tr.drives, regen=tr.regen, objective=objective)
            timings["energy_check"] = time.perf_counter() - t_check
        return OptimalMotion(
            run.phases, objective=self.objective, objective_value=objective, energy_check=check,
            added_cost=tr.added_cost_value(value), switch_pose=None if swv is None else switch_q4(*swv),
            iterations=run.iterations, status=run.status, solve_time=run.solve_time, max_violation=run.violation,
            shrink=run.shrink, solves=run.solves, split=self.split, vmax=self._vm, margin=self.margin,
            timings=timings, reserve=self.reserve)

    def _coarse_start(self) -> None:
        """Start from the optimum of the same problem on ``self._coarse`` intervals per phase (solved once, not
        checked between its nodes): its motion sampled at this problem's nodes, the forces split by ``exact`` there,
        its switch configuration. A coarse solve that fails leaves the default guess."""
        mechs = self.mechanisms
        given: dict[str, Any] = {"params": mechs[0].params, "compiled": mechs[0].compiled} if len(mechs) == 2 else {}
        coarse = OptimalProblem(None if len(mechs) == 2 else mechs[0], intervals=self._coarse, refine=self.refine,
                                **given, **self._args)
        tr, fs, vm = coarse._tr, self.split, self._vm
        if coarse._coarse:
            coarse._coarse_start()
        shrink = self.refine.start_shrink
        lo, hi = _shrunk(fs.lower, fs.upper, shrink)
        tr.set_bounds(lo, hi, None if vm is None else (1 - shrink) * vm)
        tr.set_drive_shrink(0.0)
        tr.set_limit_tightening(np.zeros(len(LIMIT_NAMES)), np.zeros(len(LIMIT_NAMES)))
        tr.configure(self.ipopt)
        ok, stats, value = tr.solve()
        LOG.debug("optimize: coarse start on %d intervals: %s after %d iterations", self._coarse,
                  stats.get("return_status"), int(stats.get("iter_count", 0)))
        if not ok:
            return
        phases = _phases(self._modes, tr.phase_values(value))
        self._tr.set_initial([_refined(ph, self._tr.N) for ph in phases], tr.switch_value(value))

    def _refine(self) -> _Run:
        """Solve, check between the nodes, tighten and solve again (warm) until the motion holds; raise if not."""
        tr, fs, vm, rf = self._tr, self.split, self._vm, self.refine
        run = _Run(shrink=rf.start_shrink)
        lo_s, hi_s = _shrunk(fs.lower, fs.upper, run.shrink)
        tr.set_bounds(lo_s, hi_s, None if vm is None else (1 - run.shrink) * vm)
        tr.set_drive_shrink(0.0)
        tight_lo, tight_hi = np.zeros(len(LIMIT_NAMES)), np.zeros(len(LIMIT_NAMES))
        tr.set_limit_tightening(tight_lo, tight_hi)
        tr.configure(self.ipopt)
        while True:
            t1 = time.perf_counter()
            ok, stats, run.value = tr.solve()
            run.solve_time += time.perf_counter() - t1
            run.solves += 1
            run.iterations += int(stats.get("iter_count", 0))
            run.status = str(stats.get("return_status", "unknown"))
            LOG.debug("optimize: solve %d: %s after %d iterations in %.3f s", run.solves, run.status,
                      int(stats.get("iter_count", 0)), time.perf_counter() - t1)
            if not ok:
                _raise_failure(run.status, stats, run.iterations, self._poses)
            run.phases = _phases(self._modes, tr.phase_values(run.value))
            # The range limits between the nodes first (the split of a motion outside them is not defined).
            excess = [_limit_excess(ph, mc, rf.points) for ph, mc in zip(run.phases, self.mechanisms, strict=True)]
            below, above = np.max([e[0] for e in excess], axis=0), np.max([e[1] for e in excess], axis=0)
            if np.any(below > 0) or np.any(above > 0):  # (the nodes within, the motion between them not)
                if run.solves >= rf.max_solves:
                    k = int(np.argmax(np.maximum(below, above)))
                    raise ConvergenceError(
                        f"the motion between the nodes still leaves the mechanism limit {LIMIT_NAMES[k]} by "
                        f"{max(below[k], above[k]):.3g} [m or rad] after {run.solves} solves; use more intervals",
                        residual=float(max(below[k], above[k])), iterations=run.iterations)
                tight_lo += np.where(below > 0, 2.5 * below + LIMIT_MARGIN, 0.0)
                tight_hi += np.where(above > 0, 2.5 * above + LIMIT_MARGIN, 0.0)
                LOG.info("optimize: the motion between the nodes leaves a mechanism limit; keeping the nodes "
                         "further inside and solving again")
                tr.set_limit_tightening(tight_lo, tight_hi)
            else:
                run.violation = max(_violation(ph, mc, fs, vm, rf.points)
                                    for ph, mc in zip(run.phases, self.mechanisms, strict=True))
                if fs.drives is not None:  # the drive limits on the exact model (optimal/drive_terms.py)
                    run.violation = max(run.violation, drive_excess(run.phases, self.mechanisms, fs, rf.points).worst)
                if run.violation <= rf.tolerance:
                    return run
                if run.solves >= rf.max_solves:
                    raise ConvergenceError(
                        f"the forces between the nodes still exceed the bounds by {run.violation:.3g} of their range "
                        f"after {run.solves} solves (bounds tightened by {run.shrink:.3g}); use more intervals",
                        residual=run.violation, iterations=run.iterations)
                run.shrink = min(run.shrink + 2.5 * run.violation + 1e-9, 0.5)
                LOG.info("optimize: forces between the nodes exceed the bounds by %.3g of their range; "
                         "tightening the bounds by %.3g and solving again", run.violation, run.shrink)
                lo_s, hi_s = _shrunk(fs.lower, fs.upper, run.shrink)
                tr.set_bounds(lo_s, hi_s, None if vm is None else (1 - run.shrink) * vm)
                tr.set_drive_shrink(run.shrink)
            tr.set_initial_from(tr.values(run.value))
            if not self.ipopt.jit:  # (a new solver: with jit it would compile again)
                tr.configure(self.ipopt, WARM_RESTART)


@dataclass
class _Run:
    """The state of the solves of one :meth:`OptimalProblem.solve`."""

    value: Value | None = None
    phases: list[OptimalPhase] = field(default_factory=list)
    status: str = "not solved"
    solves: int = 0
    iterations: int = 0
    solve_time: float = 0.0
    shrink: float = 0.0
    violation: float = math.inf


def optimize(mech: MechanismLike | None, start: PoseLike, end: PoseLike, *, objective: str = "time",
             split: SplitLike = None, duration: float | None = None, vmax: ArrayLike | None = None,
             margin: float = DEFAULT_MARGIN, limits: Mapping[str, tuple[float, float]] | None = None,
             intervals: int = DEFAULT_INTERVALS, switch: SwitchLike | None = None, segment: bool = False,
             params: Parameters | None = None, compiled: bool | None = None, ipopt: IpoptOptions | None = None,
             refine: Refinement | None = None, regen: bool = False, reserve: float = 0.0,
             progress: bool = False, coarse: int | None = None) -> OptimalMotion:
    """The optimal rest-to-rest motion between two poses, or through the mode switch: build and solve.

    ``optimize(mech, start, end, **options)`` is ``OptimalProblem(mech, start, end, **options).solve(progress=...)``;
    see :class:`OptimalProblem` for the parameters and the errors, :class:`OptimalMotion` for the result.

    Examples
    --------
    >>> import rpm_casadi as rc
    >>> from rpm_casadi.trajectories import PAPER_POSES
    >>> m = rc.optimize("1R2T", *PAPER_POSES["1R2T"], split=rc.ForceSplit("exact", fmin=-5, fmax=5),
    ...                 intervals=10)  # doctest: +SKIP
    """
    problem = OptimalProblem(mech, start, end, objective=objective, split=split, duration=duration, vmax=vmax,
                             margin=margin, limits=limits, intervals=intervals, switch=switch, segment=segment,
                             params=params, compiled=compiled, ipopt=ipopt, refine=refine, regen=regen,
                             reserve=reserve, coarse=coarse)
    return problem.solve(progress=progress)

def _phases(modes: list[str], raw: list[dict[str, Any]]) -> list[OptimalPhase]:
    """The phases of one solve, t running on over the switch."""
    phases, t0 = [], 0.0
    for mn, r in zip(modes, raw, strict=True):
        phases.append(OptimalPhase(mode=get_mode(mn), t0=t0, duration=r["duration"], q=r["q"], qd=r["qd"], qdd=r["qdd"],
                                   F=r["F"]))
        t0 += r["duration"]
    return phases


def _raise_failure(status: str, stats: dict[str, Any], iterations: int,
                   poses: Sequence[tuple[NDArray, NDArray]]) -> NoReturn:
    if status == "Infeasible_Problem_Detected":
        raise InfeasibleError(
            f"IPOPT found no motion within the bounds (status {status} after {iterations} iterations); the static "
            "load at the start and end poses is within the bounds, so the limit is the motion itself: widen the "
            "bounds, give a longer duration, lower the margin or the speed bounds",
            s=0.0, pose=poses[0][0])
    inf_pr = stats.get("iterations", {}).get("inf_pr", [float("nan")])
    residual = float(inf_pr[-1]) if len(inf_pr) else float("nan")
    raise ConvergenceError(
        f"IPOPT did not converge: status {status} after {iterations} iterations (constraint violation "
        f"{residual:.3g}); try more or fewer intervals, wider bounds or a longer duration",
        residual=residual, iterations=iterations)
