"""Optimal motions between poses and through the mode switch: :func:`optimize`."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any, NoReturn

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.limits import check_bounds, check_weights
from ..description.modes import Mode, get_mode
from ..description.parameters import DEFAULT_PARAMETERS, Parameters
from ..description.workspace import LIMIT_NAMES
from ..distribution.force_split import ForceSplit
from ..errors import ConvergenceError, InfeasibleError, InputError, RpmError, WorkspaceError
from ..mechanism import Mechanism, distribute_state
from ..model.batch import evaluate
from ..topp import time_optimal
from ..trajectories.motion import Motion
from ..trajectories.paths import SegmentPath
from ..trajectories.quintic import QuinticMotion
from .compiled import optimiser_node_function
from .objectives import check_objective
from .problem import DEFAULT_LIMITS, LIMIT_MARGIN, PhaseSpec, Transcription, WarmStart, limit_sides
from .result import OptimalMotion, OptimalPhase
from .switch import PAPER_SWITCH, check_switch, switch_poses, switch_q4

__all__ = ["DEFAULT_INTERVALS", "DEFAULT_MARGIN", "VIOLATION_TOL", "optimize"]

#: Default workspace margin [m]: each square root of Eq. (6) at least this long. Without one the effort and
#: energy optima ride on the workspace boundary, where a link stands normal to its slider (a singularity).
DEFAULT_MARGIN = 0.01
#: Default number of intervals per phase.
DEFAULT_INTERVALS = 100
#: Largest accepted force (and speed) excess between the nodes, relative to each bound's range: the split's own
#: feasibility tolerance, so that every output sample counts as feasible (the bounds are tightened until then).
VIOLATION_TOL = 1e-9
#: IPOPT options of a re-solve from the previous solution (primal and dual), after the bounds were tightened a little.
WARM_RESTART = {"warm_start_init_point": "yes", "mu_init": 1e-7, "warm_start_bound_push": 1e-9,
                "warm_start_mult_bound_push": 1e-9, "warm_start_slack_bound_push": 1e-9, "warm_start_bound_frac": 1e-9,
                "warm_start_slack_bound_frac": 1e-9}
#: Points per interval at which the motion is checked after a solve (both ends included: CHECK + 1).
CHECK = 8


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


def _check_static(mech: Mechanism, q: NDArray, what: str, lo: NDArray, hi: NDArray) -> None:
    """The load of gravity at rest at ``q`` must have a split within the bounds (G in the feasible-force
    zonotope; the exact split decides it for infinite bounds too)."""
    rest = mech.distribute(q, np.zeros_like(q), np.zeros_like(q), split=ForceSplit("exact", fmin=lo, fmax=hi))
    if not bool(rest.feasible):
        F = rest.F
        raise InfeasibleError(
            f"the static load alone breaks the force bounds at the {what} pose ({_pose(mech.mode, q)}): no split of "
            f"the forces within fmin..fmax holds the mechanism there at rest (the nearest split is "
            f"F = {np.array2string(F, precision=4)}); widen the bounds or move the pose",
            s=0.0 if what != "end" else 1.0, pose=q)


def _warm_motion(mech: Mechanism, q0: NDArray, q1: NDArray, duration: float | None, lo: NDArray, hi: NDArray,
                 vmax: NDArray | None) -> Motion | QuinticMotion:
    """A guess of one phase: the time-optimal law along the segment (free duration) or the quintic."""
    if duration is None and np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.any(q1 != q0):
        try:
            return time_optimal(SegmentPath(q0, q1, mode=mech.mode.name), mech, lo, hi, vmax, grid=200, verify=False)
        except RpmError:
            pass
    T = duration if duration is not None else 1.0
    return QuinticMotion(mech.mode, tuple(q0), tuple(q1), T)


def _warm_start(mech: Mechanism, motion: Motion | QuinticMotion, N: int, lo: NDArray, hi: NDArray,
                weights: NDArray) -> WarmStart:
    T = motion.duration
    tn = np.linspace(0.0, T, N + 1) + motion.t0
    q, qd, _ = motion.evaluate(tn)
    _, _, qdd = motion.evaluate(0.5 * (tn[:-1] + tn[1:]))
    qq = np.vstack([q[:-1], q[1:]])
    qqd = np.vstack([qd[:-1], qd[1:]])
    qqdd = np.vstack([qdd, qdd])
    F = mech.distribute(qq, qqd, qqdd, split=ForceSplit("exact", weights=weights, fmin=lo, fmax=hi)).F
    return WarmStart(q=q, qd=qd, qdd=qdd, F=F, duration=T)


def _scales(mechs: Sequence[Mechanism], warm: list[WarmStart], objective: str, lo: NDArray, hi: NDArray,
            weights: NDArray) -> tuple[NDArray, NDArray, dict[str, float]]:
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


def _violation(phase: OptimalPhase, mech: Mechanism, lo: NDArray, hi: NDArray, vmax: NDArray | None,
               weights: NDArray) -> float:
    """Largest excess of the exact split's forces (and the speeds) over the bounds between the nodes, relative."""
    _, tr = phase.fine(CHECK)
    st = mech.state(tr.q, tr.qd, tr.qdd, base=False)
    F = distribute_state(st, split=ForceSplit("exact", weights=weights, fmin=lo, fmax=hi), compiled=mech.compiled).F
    scale = _range_scale(lo, hi)
    excess = np.maximum(np.maximum(F - hi, lo - F), 0.0) / scale
    worst = float(np.max(np.where(np.isfinite(excess), excess, 0.0)))
    if vmax is not None:
        v = np.abs(np.einsum("nij,nj->ni", st.J, tr.qd))
        worst = max(worst, float(np.max(np.where(np.isfinite(vmax), (v - vmax) / vmax, 0.0))))
    return max(worst, 0.0)


def _limit_excess(phase: OptimalPhase, mech: Mechanism) -> tuple[NDArray, NDArray]:
    """How far the motion between the nodes goes below each range limit's lower and above its upper bound (11,) each
    [m, rad] (0 where within; z must stay above z_min by LIMIT_MARGIN / 2)."""
    _, tr = phase.fine(CHECK)
    values = evaluate(mech.functions["limits"], len(tr.q), tr.q)[0]
    lo, hi, has_lo, has_hi = limit_sides(mech.params)
    lo = lo.copy()
    lo[0] += 0.5 * LIMIT_MARGIN
    with np.errstate(invalid="ignore"):
        below = np.where(has_lo, np.nanmax(lo - values, axis=0), -np.inf)
        above = np.where(has_hi, np.nanmax(values - hi, axis=0), -np.inf)
    return np.maximum(below, 0.0), np.maximum(above, 0.0)


def _check_options(name: str, lo: NDArray, hi: NDArray, margin: object, intervals: object) -> None:
    if not (isinstance(margin, (int, float)) and math.isfinite(margin) and margin >= 0):
        raise InputError(f"margin must be a non-negative distance in metres, got {margin!r}")
    if not (isinstance(intervals, (int, np.integer)) and 2 <= intervals <= 100_000):
        raise InputError(f"intervals must be an integer from 2 to 100000, got {intervals!r}")
    if name == "time" and not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise InputError("the time objective needs finite fmin and fmax for all four actuators "
                         "(without them the motion could be arbitrarily fast)")


def _phase_poses(start: ArrayLike, end: ArrayLike, mode: str | None,
                 switch: Mapping[str, float] | Sequence[float] | None,
                 segment: bool) -> tuple[list[str], list[tuple[NDArray, NDArray]], tuple[float, float] | None]:
    """The phases' modes, their (start, end) poses (the switch guess where it is free) and the fixed switch."""
    if mode is not None:
        m = get_mode(mode)
        if m.name not in ("1R2T", "2R1T"):
            raise InputError(f"mode must be 1R2T or 2R1T, got {m.name}")
        if switch is not None:
            raise InputError("a switch configuration is for a reconfiguration (no mode); drop the switch or the mode")
        return [m.name], [(_vector(start, 3, f"start ({m.name} {','.join(m.coordinates)})"),
                           _vector(end, 3, f"end ({m.name} {','.join(m.coordinates)})"))], None
    if segment:
        raise InputError("segment keeps one mode's straight path; give a mode")
    sw = check_switch(switch) if switch is not None else None
    s1, s2 = switch_poses(*(sw if sw is not None else PAPER_SWITCH))
    return ["1R2T", "2R1T"], [(_vector(start, 3, "start (1R2T theta,x,z)"), np.array(s1, float)),
                              (np.array(s2, float), _vector(end, 3, "end (2R1T theta,phi,z)"))], sw


def _check_limits(mech: Mechanism, q: NDArray, what: str, limits: Mapping[str, tuple[float, float]]) -> None:
    for c, v in zip(mech.mode.coordinates, q, strict=True):
        lim = limits.get(c)
        if lim is not None and not lim[0] <= v <= lim[1]:
            raise InputError(f"the {what} pose has {c} = {v:.6g}, outside the pose limits {lim[0]:.6g}..{lim[1]:.6g} "
                             f"[{'rad' if c in ('theta', 'phi') else 'm'}]; move it or widen the limits")


def _check_ends(mechs: Sequence[Mechanism], poses: Sequence[tuple[NDArray, NDArray]], sw: tuple[float, float] | None,
                lo: NDArray, hi: NDArray, margin: float, limits: Mapping[str, tuple[float, float]]) -> None:
    """Pose limits, reach, margin and static load at the start, the end and a fixed switch configuration."""
    _check_pose(mechs[0], poses[0][0], "start", margin)
    _check_pose(mechs[-1], poses[-1][1], "end", margin)
    _check_limits(mechs[0], poses[0][0], "start", limits)
    _check_limits(mechs[-1], poses[-1][1], "end", limits)
    if len(mechs) == 2 and sw is not None:
        _check_limits(mechs[0], poses[0][1], "switch", limits)
        _check_limits(mechs[1], poses[1][0], "switch", limits)
    _check_static(mechs[0], poses[0][0], "start", lo, hi)
    _check_static(mechs[-1], poses[-1][1], "end", lo, hi)
    if len(mechs) == 2 and sw is not None:
        _check_pose(mechs[0], poses[0][1], "switch", margin)
        _check_static(mechs[0], poses[0][1], "switch", lo, hi)
        _check_static(mechs[1], poses[1][0], "switch", lo, hi)


def optimize(start: ArrayLike, end: ArrayLike, mode: str | None = None, objective: str = "time",
             duration: float | None = None, fmin: ArrayLike | None = None, fmax: ArrayLike | None = None,
             vmax: ArrayLike | None = None, margin: float = DEFAULT_MARGIN, weights: ArrayLike | None = None,
             params: Parameters | None = None, intervals: int = DEFAULT_INTERVALS,
             switch: Mapping[str, float] | Sequence[float] | None = None, *, segment: bool = False,
             limits: Mapping[str, tuple[float, float]] | None = None, jit: bool = False, max_solves: int = 6,
             compiled: bool | None = None,
             ipopt_options: dict[str, Any] | None = None) -> OptimalMotion:
    """The optimal rest-to-rest motion between two poses, in one mode or through the mode switch.

    Parameters
    ----------
    start, end : array, shape (3,)
        Poses [rad, m] in the mode's coordinates; without ``mode`` ``start`` is a 1R2T pose
        (theta, x, z) and ``end`` a 2R1T pose (theta, phi, z).
    mode : str, optional
        ``1R2T`` or ``2R1T``: one phase. None: a reconfiguration, 1R2T from ``start`` to a switch
        configuration, at rest there, then 2R1T to ``end``.
    objective : str
        ``time`` (shortest; needs finite fmin and fmax), ``effort`` (integral of F^T W F over
        ``duration``) or ``energy`` (integral of sum |f_i d_i'| over ``duration``).
    duration : float [s]
        Duration of each phase, for effort and energy.
    fmin, fmax : float or array of 4
        Force bounds [N, N, N, N m]; default unbounded.
    vmax : float or array of 4, optional
        Actuator speed bounds |d_i'| <= vmax_i [m/s, m/s, m/s, rad/s].
    margin : float [m]
        Each square root of Eq. (6) (the slider-axis component of each link) stays at least
        this long at every node (default 10 mm; 0 still keeps each radicand above (0.1 mm)^2).
    weights : array of 4, optional
        Diagonal of W (effort objective and the split); default ones.
    params : Parameters, optional
    intervals : int
        Intervals per phase (default 100).
    switch : (theta, z), (theta, phi, x, z) or a mapping, optional
        Fix the switch configuration (reconfiguration only); default: the optimiser chooses it.
    segment : bool
        Keep the path on the straight segment from ``start`` to ``end`` (one mode only): the
        optimiser chooses only the timing, as :func:`rpm_casadi.time_optimal` does.
    limits : mapping, optional
        Coordinate name (theta, phi, x, z) -> (lower, upper) [rad, m] at every node; default
        :data:`~rpm_casadi.optimal.problem.DEFAULT_LIMITS` (|theta|, |phi| <= 30 deg, |x| <= 100 mm,
        150 mm <= z <= 300 mm). Coordinates not named are not limited. The mechanism limits of
        ``params`` (z > z_min, strokes d1-d4, joint angles) hold in addition, at every output sample.
    jit : bool
        Compile the whole NLP (functions and derivatives) to C before solving, on every call (CasADi's
        jit, needs a C compiler); it then starts from the SX graphs rather than the cached compiled ones.
    compiled : bool, optional
        Evaluate the NLP's functions and exact derivatives with C compiled once per (parameters, mode)
        into the cache (default: on unless ``RPM_CASADI_COMPILE=0``); else on CasADi's SX virtual machine.
    max_solves : int
        Solves allowed while tightening the bounds (and the mechanism limits) so that the motion between
        the nodes stays within them.

    Returns
    -------
    OptimalMotion

    Raises
    ------
    InputError
        Unknown objective, a missing or given-but-unused duration, bad bounds, poses or options.
    WorkspaceError
        The start, end or fixed switch pose is out of reach (naming the limb), outside a mechanism
        limit of ``params`` (``limit`` names it) or within the margin.
    InfeasibleError
        The static load alone breaks the bounds at an end pose, or IPOPT finds the problem infeasible.
    ConvergenceError
        IPOPT stops without converging (status and iteration count in the message), or the motion
        between the nodes still breaks the force bounds or a mechanism limit after ``max_solves``.
    """
    name = check_objective(objective, duration)
    lo, hi = check_bounds(fmin, fmax)
    w = check_weights(weights)
    vm = _check_vmax(vmax)
    _check_options(name, lo, hi, margin, intervals)
    p = DEFAULT_PARAMETERS if params is None else params
    modes, poses, sw = _phase_poses(start, end, mode, switch, segment)
    mechs = [Mechanism(mn, p, compiled=compiled) for mn in modes]
    _check_ends(mechs, poses, sw, lo, hi, margin, DEFAULT_LIMITS if limits is None else limits)

    N = int(intervals)
    T = None if name == "time" or duration is None else float(duration)  # (check_objective: a duration unless time)
    specs = []
    for j, (mn, (q0, q1)) in enumerate(zip(modes, poses, strict=True)):
        first, last = j == 0, j == len(modes) - 1
        specs.append(PhaseSpec(mode=mn, start=q0 if (first or sw is not None) else None,
                               end=q1 if (last or sw is not None) else None, duration=T, segment=segment))
    t_setup = time.perf_counter()
    warm_motions = [_warm_motion(mc, q0, q1, T, lo, hi, vm) for mc, (q0, q1) in zip(mechs, poses, strict=True)]
    warm = [_warm_start(mc, wm, N, lo, hi, w) for mc, wm in zip(mechs, warm_motions, strict=True)]
    fscale, vscale, scales = _scales(mechs, warm, name, lo, hi, w)
    t_warm = time.perf_counter() - t_setup

    shrink, solves, iterations, solve_time = 0.0, 0, 0, 0.0
    tight_lo, tight_hi = np.zeros(len(LIMIT_NAMES)), np.zeros(len(LIMIT_NAMES))
    viol = math.inf
    t1 = time.perf_counter()
    tr = Transcription(specs, objective=name, params=p, intervals=N, fmin=lo, fmax=hi, vmax=vm, margin=margin,
                       weights=w, switch=sw, fscale=fscale, vscale=vscale, scales=scales, limits=limits,
                       node_functions={mn: optimiser_node_function(p, mn, False if jit else compiled)
                                       for mn in modes})
    tr.configure(jit=jit, ipopt_options=ipopt_options)
    tr.set_initial(warm, sw if sw is not None else PAPER_SWITCH)
    t_build = time.perf_counter() - t1
    while True:
        t1 = time.perf_counter()
        ok, stats, value = tr.solve()
        solve_time += time.perf_counter() - t1
        solves += 1
        iterations += int(stats.get("iter_count", 0))
        status = str(stats.get("return_status", "unknown"))
        if not ok:
            _raise_failure(status, stats, iterations, poses)
        phases = _phases(modes, tr.phase_values(value))
        # The range limits between the nodes first (the split of a motion outside them is not defined).
        excess = [_limit_excess(ph, mc) for ph, mc in zip(phases, mechs, strict=True)]
        below, above = np.max([e[0] for e in excess], axis=0), np.max([e[1] for e in excess], axis=0)
        outside = bool(np.any(below > 0) or np.any(above > 0))
        if outside:  # (the nodes within, the motion between them not: keep the nodes further inside)
            if solves >= max_solves:
                break
            tight_lo += np.where(below > 0, 2.5 * below + LIMIT_MARGIN, 0.0)
            tight_hi += np.where(above > 0, 2.5 * above + LIMIT_MARGIN, 0.0)
            tr.set_limit_tightening(tight_lo, tight_hi)
        else:
            viol = max(_violation(ph, mc, lo, hi, vm, w) for ph, mc in zip(phases, mechs, strict=True))
            if viol <= VIOLATION_TOL or solves >= max_solves:
                break
            shrink = min(shrink + 2.5 * viol + 1e-9, 0.5)
            lo_s, hi_s = _shrunk(lo, hi, shrink)
            tr.set_bounds(lo_s, hi_s, None if vm is None else (1 - shrink) * vm)
        tr.set_initial_from(tr.values(value))
        if not jit:  # (a new solver: with jit it would compile again)
            tr.configure(ipopt_options={**WARM_RESTART, **(ipopt_options or {})})
    swv = tr.switch_value(value) if sw is None else sw  # (None in one mode only)
    if outside:
        k = int(np.argmax(np.maximum(below, above)))
        raise ConvergenceError(
            f"the motion between the nodes still leaves the mechanism limit {LIMIT_NAMES[k]} by "
            f"{max(below[k], above[k]):.3g} [m or rad] after {solves} solves; use more intervals",
            residual=float(max(below[k], above[k])), iterations=iterations)
    if viol > VIOLATION_TOL:
        raise ConvergenceError(
            f"the forces between the nodes still exceed the bounds by {viol:.3g} of their range after {solves} solves "
            f"(bounds tightened by {shrink:.3g}); use more intervals", residual=viol, iterations=iterations)
    return OptimalMotion(
        phases=phases, objective=name, objective_value=tr.objective_value(value),
        switch_pose=None if swv is None else switch_q4(*swv), iterations=iterations,
        status=status, solve_time=solve_time, max_violation=viol, shrink=shrink, solves=solves,
        fmin=lo, fmax=hi, vmax=vm, margin=float(margin), weights=w,
        timings={"warm_start": t_warm, "build": t_build, "solve": solve_time})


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
