"""``rpm-casadi solve --time-optimal``: the fastest motion along the selected path(s) within the force bounds.

The paths: the paper motion of ``--mode`` (its segment), the ``--start``/``--end``
segment, the spline through ``--path FILE``'s waypoints, or, without ``--mode``, the
paper scenario's two segments, each retimed on its own (at rest at the switch
configuration), the second starting when the first ends.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..description.parameters import Parameters
from ..distribution.force_split import ForceSplit, check_reserve
from ..distribution.split import FEAS_TOL
from ..errors import InfeasibleError, InputError
from ..mechanism import ForceSolution
from ..mechanism.drive_bounds import drive_bounds
from ..topp import (
    BYTES_PER_GRIDPOINT,
    DEFAULT_GRID,
    DEFAULT_SMOOTH_GRID,
    MAX_GRID,
    MAX_SMOOTH_GRID,
    MIN_GRID,
    ActuatorSpeed,
    SmoothTimeOptimalMotion,
    TimeOptimalMotion,
    drive_time_optimal,
    smooth_time_optimal,
    time_optimal,
)
from ..topp.smooth import VERIFY_RATE, right_inverse
from ..trajectories import PAPER_POSES, Path, Scenario, SegmentPath
from .checks import operation_mode
from .exit_codes import EXIT_INFEASIBLE
from .limits import BYTES_PER_SAMPLE, MIN_SAMPLES, check_memory, sample_count
from .units import is_bare_number, parse_floats, parse_quantity

__all__ = ["check_grid_option", "parse_force_rate", "parse_jerk", "parse_vmax",
           "saturation_text", "size_time_optimal", "smooth_report", "smooth_requested", "smooth_solutions",
           "solve_time_optimal", "switch_forces", "time_optimal_paths", "time_optimal_report"]

_RATE_UNITS = {"m": {"m/s": 1.0, "mm/s": 1e-3, "cm/s": 1e-2}, "rad": {"rad/s": 1.0, "deg/s": math.pi / 180}}
#: Most spans listed per actuator in the summary.
MAX_SPANS = 6


_JERK_UNITS = {"m": {"m/s^3": 1.0, "mm/s^3": 1e-3, "cm/s^3": 1e-2}, "rad": {"rad/s^3": 1.0, "deg/s^3": math.pi / 180}}


def _rate_value(text: str, kind: str, option: str, units: dict[str, dict[str, float]]) -> float:
    """One value of a per-actuator rate option, with an optional unit of ``units[kind]``."""
    t = text.strip().lower()
    if t in ("inf", "+inf"):
        return math.inf
    for unit, factor in sorted(units[kind].items(), key=lambda kv: -len(kv[0])):
        if t.endswith(unit):
            return parse_quantity(t[: -len(unit)], kind, option) * factor
    other = "m" if kind == "rad" else "rad"
    if any(t.endswith(u) for u in units[other]):
        lin, ang = (", ".join(units[k]) for k in ("m", "rad"))
        raise InputError(f"{option}: {text.strip()!r} has a unit of the wrong kind; d1-d3 take {lin}, d4 {ang}")
    return parse_quantity(t, kind, option)


def _actuator_rates(text: str | None, option: str, units: dict[str, dict[str, float]]) -> np.ndarray | None:
    """One bare number for all four actuators or four, each with an optional unit of ``units``; positive."""
    if text is None:
        return None
    parts = [p for p in text.split(",")]
    lin, ang = next(iter(units["m"])), next(iter(units["rad"]))
    si = f"{lin}, {lin}, {lin}, {ang}"
    if len(parts) == 1:
        if not is_bare_number(parts[0]):  # 1e-2 and inf are bare numbers, 0.2m/s is not
            raise InputError(f"{option} {text!r}: one value applies to all four actuators and takes no unit; "
                             f"give four values to use units ({si})")
        vals = [_rate_value(parts[0], "m", option, units)] * 4
    elif len(parts) == 4:
        vals = [_rate_value(p, "m", option, units) for p in parts[:3]] + [_rate_value(parts[3], "rad", option, units)]
    else:
        raise InputError(f"{option}: expected one value or four ({si}), got {len(parts)} in {text!r}")
    if any(math.isnan(v) or not v > 0 for v in vals):
        raise InputError(f"{option}: values must be positive, got {text!r}")
    return np.array(vals)


def parse_vmax(text: str | None) -> np.ndarray | None:
    """``--vmax``: one bare number for all four actuators (m/s for d1-d3, rad/s for d4) or four, each
    with an optional unit (``mm/s``, ``cm/s``, ``m/s``; ``deg/s``, ``rad/s`` for the fourth); positive, inf allowed."""
    return _actuator_rates(text, "--vmax", _RATE_UNITS)


def parse_jerk(text: str | None) -> np.ndarray | None:
    """``--jerk``: one bare number for all four actuators (m/s^3 for d1-d3, rad/s^3 for d4) or four, each
    with an optional unit (``mm/s^3``, ``cm/s^3``, ``m/s^3``; ``deg/s^3``, ``rad/s^3``); positive, inf allowed."""
    return _actuator_rates(text, "--jerk", _JERK_UNITS)


def parse_force_rate(text: str | None) -> np.ndarray | None:
    """``--force-rate``: one number for all four actuators or four [N/s for f1-f3, N m/s for f4]; positive."""
    if text is None:
        return None
    vals = np.array(parse_floats(text, 4, "--force-rate", allow_single=True, allow_inf=True))
    if np.any(np.isnan(vals)) or np.any(vals <= 0):
        raise InputError(f"--force-rate: rates must be positive (N/s for f1-f3, N m/s for f4), got {text!r}")
    return vals


def smooth_requested(args: argparse.Namespace) -> bool:
    """Whether ``--force-rate`` or ``--jerk`` asks for the smooth law."""
    return getattr(args, "force_rate", None) is not None or getattr(args, "jerk", None) is not None


def time_optimal_paths(args: argparse.Namespace, path_from_file: Callable[[], Path]) -> list[Path]:
    """The path of each phase, in order (one, or two for the paper scenario)."""
    from .units import parse_pose

    if args.mode is None:
        return [SegmentPath(*PAPER_POSES[m], mode=m) for m in ("1R2T", "2R1T")]
    mode = operation_mode(args.mode)
    if args.path is not None:
        return [path_from_file()]
    if args.start is not None:
        return [SegmentPath(parse_pose(args.start, mode), parse_pose(args.end, mode), mode=mode.name)]
    return [SegmentPath(*PAPER_POSES[mode.name], mode=mode.name)]


def saturation_text(motion: TimeOptimalMotion, *, speed: bool = False) -> str:
    """``f1 t = a..b s, ...; f4 ...``: the spans where each actuator is at a bound (gridpoint times)."""
    spans = motion.saturated_spans(speed=speed)
    if not spans:
        return "none"
    parts = []
    for i in range(4):
        mine = [(a, b) for j, a, b in spans if j == i]
        if not mine:
            continue
        shown = ", ".join(f"{a:.4f}..{b:.4f}" for a, b in mine[:MAX_SPANS])
        more = f" (+{len(mine) - MAX_SPANS} more)" if len(mine) > MAX_SPANS else ""
        parts.append(f"{'d' if speed else 'f'}{i + 1} t = {shown} s{more}")
    return "; ".join(parts)


def check_grid_option(args: argparse.Namespace, phases: int) -> int:
    """``--grid``: the gridpoints per path, checked (range and memory) before any work."""
    smooth = smooth_requested(args)
    grid = (DEFAULT_SMOOTH_GRID if smooth else DEFAULT_GRID) if args.grid is None else args.grid
    if smooth and grid > MAX_SMOOTH_GRID:
        raise InputError(f"--grid {grid}: the smooth law (--force-rate, --jerk) takes at most {MAX_SMOOTH_GRID} "
                         "gridpoints per path (an NLP over them)")
    if grid < MIN_GRID:
        raise InputError(f"--grid must be at least {MIN_GRID} gridpoints (a rest-to-rest motion needs one between "
                         f"its ends), got {grid}")
    if grid > MAX_GRID:
        raise InputError(f"--grid {grid}: at most {MAX_GRID} gridpoints per path are accepted (1000 to 10000 "
                         "converge to 1e-4 and better)")
    check_memory(grid * phases, BYTES_PER_GRIDPOINT, "gridpoints", hint="lower --grid")
    return int(grid)


def _finite_split(split: ForceSplit) -> ForceSplit:
    """The split, if its bounds are finite on every actuator (the time-optimal law needs a bounded zonotope)."""
    if not split.finite:
        raise InputError(f"--time-optimal needs finite --fmin and --fmax (one number or four each); bounds beyond "
                         f"{ForceSplit.INFINITE:g} in magnitude are numerically infinite, got --fmin "
                         f"{','.join(f'{v:g}' for v in split.fmin)} --fmax {','.join(f'{v:g}' for v in split.fmax)}")
    return split


def solve_time_optimal(args: argparse.Namespace, paths: list[Path], *, params: Parameters, split: ForceSplit,
                       compiled: bool | None) -> tuple[Scenario[Any], float] | int:
    """Retime each path; returns (the phases, seconds taken) or EXIT_INFEASIBLE (after printing one line).

    The phases follow each other (each starts at rest where the one before ends): a Scenario of
    :class:`TimeOptimalMotion`, or of :class:`SmoothTimeOptimalMotion` with ``--force-rate``/``--jerk``.
    """
    drives = getattr(args, "drive_set", None)
    smooth = smooth_requested(args)
    rates = (parse_force_rate(args.force_rate), parse_jerk(args.jerk)) if smooth else (None, None)
    if drives is None:  # with --drives the bounds may be infinite: the drives bound the motion (issue 20)
        split = _finite_split(split)
    vmax = parse_vmax(args.vmax)
    constraints = [ActuatorSpeed(vmax)] if vmax is not None else []
    grid = check_grid_option(args, len(paths))
    try:
        reserve = 0.0 if args.reserve is None else check_reserve(args.reserve)
    except InputError as exc:
        raise InputError(f"--reserve: {exc}") from None
    motions: list[Any] = []
    t0 = 0.0
    start = time.perf_counter()
    switch = switch_forces(paths, split, params=params, compiled=compiled) if smooth and len(paths) == 2 else None
    for k, path in enumerate(paths):
        m: TimeOptimalMotion | SmoothTimeOptimalMotion
        try:
            if smooth:
                ends = (switch if k == 1 else None, switch if k == 0 else None)
                m = smooth_time_optimal(path, path.mode or "", split=split, constraints=constraints,
                                        force_rate=rates[0], jerk=rates[1], grid=grid, end_forces=ends, t0=t0,
                                        params=params, compiled=compiled, reserve=reserve, progress=True)
            elif drives is not None:
                m = drive_time_optimal(path, path.mode or "", drives, split=split, constraints=constraints,
                                       grid=grid, t0=t0, params=params, compiled=compiled, reserve=reserve,
                                       progress=True).motion
            else:
                m = time_optimal(path, path.mode or "", split=split, constraints=constraints, grid=grid, t0=t0,
                                 params=params, compiled=compiled, reserve=reserve, progress=True)
        except InfeasibleError as exc:
            where = "" if len(paths) == 1 else f"{path.mode} phase: "
            print(f"rpm-casadi solve: infeasible: {where}{' '.join(str(exc).split())}", file=sys.stderr)
            return EXIT_INFEASIBLE
        motions.append(m)
        t0 = m.t_end
    return Scenario(motions), time.perf_counter() - start


def switch_forces(paths: Sequence[Path], split: ForceSplit, *, params: Parameters,
                  compiled: bool | None) -> np.ndarray | None:
    """The zero-reaction split of the static load at the switch (the first path's end), if within the bounds.

    It holds the mechanism at rest in both modes (no load on the reconfigurable joint), so the
    smooth laws of the two phases can end and start on it: the forces run on over the switch
    without a step. None (the ends left free) where it breaks the bounds.
    """
    from ..mechanism import Mechanism, distribute_state

    mech = Mechanism(paths[0].mode or "1R2T", params, compiled=compiled)
    q = paths[0].derivatives(np.array([1.0]))[0]
    zero = np.zeros_like(q)
    F = distribute_state(mech.state(q, zero, zero), split=ForceSplit("zero-reaction"), compiled=compiled).F[0]
    rest = split.at_rest()  # with drives: |F_i| <= r_i eta_i tm_peak_i at rest (no Coulomb term)
    return F if np.all(F >= rest.lower) and np.all(F <= rest.upper) else None


def size_time_optimal(motions: Sequence[TimeOptimalMotion | SmoothTimeOptimalMotion], rate: float) -> None:
    """Refuse a ``--rate`` that gives too few samples of the retimed motions, or too many for the memory budget.

    The duration is the result here, not an option (``--duration`` does not go with ``--time-optimal``):
    the advice is a higher rate, or tighter bounds for a slower motion.
    """
    counts = [sample_count(m.duration, rate) for m in motions]
    n = min(counts)
    if n < MIN_SAMPLES:
        m = motions[counts.index(n)]
        need = (MIN_SAMPLES - 1) / m.duration
        raise InputError(f"the time-optimal motion ({m.mechanism.mode.name}) lasts only {m.duration:.3g} s: --rate "
                         f"{rate:g} Hz gives {n} samples, at least {MIN_SAMPLES} are needed; raise --rate (to "
                         f"{math.ceil(need):g} Hz or more) or tighten --fmin/--fmax (or add --vmax) for a slower "
                         "motion")
    check_memory(sum(counts), BYTES_PER_SAMPLE["solve"], hint="lower --rate")


def time_optimal_report(motions: Sequence[TimeOptimalMotion], seconds: float) -> str:
    """The lines printed about the retiming: durations, shrink, saturated actuators."""
    lines = []
    for m in motions:
        name = m.mechanism.mode.name
        lines.append(f"{name}: time-optimal duration: {m.duration:.6g} s (t = {m.t0:.6g}..{m.t_end:.6g} s, "
                     f"{len(m.gridpoints)} gridpoints)")
    if len(motions) > 1:
        lines.append(f"total: time-optimal duration: {sum(m.duration for m in motions):.6g} s")
    tm = {k: 1e3 * sum(m.timings[k] for m in motions)
          for k in ("dynamics", "constraints", "reachability", "verification")}
    lines.append(f"retimed in {seconds * 1e3:.1f} ms: dynamics along the path {tm['dynamics']:.1f} ms, facet rows "
                 f"{tm['constraints']:.1f} ms, reachability {tm['reachability']:.1f} ms, verification of the exact "
                 f"split between gridpoints {tm['verification']:.1f} ms; the rest is setting up the model")
    for m in motions:
        name = m.mechanism.mode.name
        if m.reserve:
            lines.append(f"{name}: planned with {m.reserve:g} of every bound kept free for feedback (the CSV's "
                         "forces are split within the full bounds)")
        if m.shrink > 0:
            speed = " (and vmax^2 by as much)" if m.vmax is not None else ""
            lines.append(f"{name}: force ranges shrunk internally by {m.shrink:.3g} of their width about their "
                         f"centres{speed} in {m.iterations} solves so that the motion between gridpoints stays "
                         "within the bounds")
        lines.append(f"{name}: at a force bound: {saturation_text(m)}")
        if m.vmax is not None:
            lines.append(f"{name}: at a speed bound: {saturation_text(m, speed=True)}")
    return "\n".join(lines)


def smooth_report(motions: Sequence[SmoothTimeOptimalMotion], seconds: float) -> str:
    """The lines printed about the smooth law: durations against the bang-bang law, peak rates, timings."""
    lines = []
    for m in motions:
        name, bb = m.mechanism.mode.name, m.bang_bang
        lines.append(f"{name}: smooth time-optimal duration: {m.duration:.6g} s (t = {m.t0:.6g}..{m.t_end:.6g} s, "
                     f"{len(m.gridpoints)} gridpoints, {m.iterations} IPOPT solves); bang-bang {bb.duration:.6g} s "
                     f"({len(bb.gridpoints)} gridpoints), ratio {m.duration / bb.duration:.4f}")
        c = m.check
        lines.append(f"{name}: at {VERIFY_RATE / 1e3:g} kHz ({c.samples} samples): peak |dF/dt| "
                     + ", ".join(f"{v:.4g}" for v in c.max_force_rate) + " N/s (N m/s for f4), peak |d'''| "
                     + ", ".join(f"{v:.4g}" for v in c.max_jerk) + " m/s^3 (rad/s^3 for d4)")
        if m.shrink > 0 or m.rate_shrink > 0:
            lines.append(f"{name}: bounds tightened internally so that the motion between gridpoints keeps them: "
                         f"force ranges by {m.shrink:.3g}, force-rate and jerk bounds by {m.rate_shrink:.3g}")
    for m1, m2 in zip(motions[:-1], motions[1:], strict=True):
        f1, f2 = m1.forces(np.array([m1.t_end]))[0], m2.forces(np.array([m2.t0]))[0]
        step = float(np.max(np.abs(f2 - f1)))
        lines.append(f"switch {m1.mechanism.mode.name} -> {m2.mechanism.mode.name}: " + (
            "the forces run on without a step (both phases rest on the zero-reaction split of the static load)"
            if step <= 1e-9 * (1 + float(np.max(np.abs(f1)))) else
            f"the forces step by up to {step:.4g} N (N m) at rest (the zero-reaction split is outside the bounds)"))
    if len(motions) > 1:
        total, bb_total = sum(m.duration for m in motions), sum(m.bang_bang.duration for m in motions)
        lines.append(f"total: smooth time-optimal duration: {total:.6g} s, bang-bang {bb_total:.6g} s")
    tm = {k: 1e3 * sum(m.timings[k] for m in motions) for k in ("bang_bang", "nlp", "verification")}
    lines.append(f"retimed in {seconds * 1e3:.1f} ms: bang-bang law (start) {tm['bang_bang']:.1f} ms, IPOPT "
                 f"{tm['nlp']:.1f} ms, verification {tm['verification']:.1f} ms")
    return "\n".join(lines)


def smooth_solutions(motions: Sequence[SmoothTimeOptimalMotion], solutions: Sequence[ForceSolution],
                     ) -> list[ForceSolution]:
    """The solutions with the smooth laws' own split of the forces (the one whose rate is bounded).

    ``solutions[k]`` is the split of ``motions[k]`` sampled; F is replaced by
    :meth:`SmoothTimeOptimalMotion.forces` at its times (the same tau, ``J^T F = tau``), and
    ``feasible``, ``margin``, the null-space parameter ``s`` and the joint reaction follow.
    """
    out = []
    for m, sol in zip(motions, solutions, strict=True):
        tr = sol.trajectory
        F = m.forces(tr.t)
        st = m.mechanism.state(tr.q, tr.qd, tr.qdd)
        lo, hi = m.split.lower, m.split.upper
        if m.split.drives is not None:  # the drive envelope's box at each sample as well
            lo, hi = drive_bounds(m.mechanism, m.split, st.J, q=tr.q, qd=tr.qd, qdd=tr.qdd)
        tol = FEAS_TOL * (1 + np.abs(F))
        feasible = np.all((F >= lo - tol) & (F <= hi + tol), axis=1)
        margin = np.min(np.minimum(F - lo, hi - F), axis=1)
        n = right_inverse(st.J)[1]
        s = sol.s + np.einsum("ni,ni->n", F - sol.F, n)
        reaction = sol.reaction
        if reaction is not None and st.J4 is not None and st.grad_g is not None and st.tau4 is not None:
            r = st.tau4 - np.einsum("nji,nj->ni", st.J4, F)
            g2 = np.einsum("ni,ni->n", st.grad_g, st.grad_g)
            unloaded = np.linalg.norm(r, axis=1) <= 1e-10 * (1 + np.linalg.norm(st.tau4, axis=1))
            with np.errstate(divide="ignore", invalid="ignore"):
                mu = np.where(np.sqrt(g2) > 1e-12, np.einsum("ni,ni->n", st.grad_g, r) / g2, np.inf)
            reaction = np.where(unloaded, 0.0, mu)
        out.append(dataclasses.replace(sol, F=F, feasible=feasible, margin=margin, s=s, reaction=reaction))
    return out
