"""``rpm-casadi solve --time-optimal``: the fastest motion along the selected path(s) within the force bounds.

The paths: the paper motion of ``--mode`` (its segment), the ``--start``/``--end``
segment, the spline through ``--path FILE``'s waypoints, or, without ``--mode``, the
paper scenario's two segments, each retimed on its own (at rest at the switch
configuration), the second starting when the first ends.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence

import numpy as np

from ..description.parameters import Parameters
from ..distribution.force_split import ForceSplit
from ..errors import InfeasibleError, InputError
from ..topp import (
    BYTES_PER_GRIDPOINT,
    DEFAULT_GRID,
    MAX_GRID,
    MIN_GRID,
    ActuatorSpeed,
    TimeOptimalMotion,
    drive_time_optimal,
    time_optimal,
)
from ..trajectories import PAPER_POSES, Path, Scenario, SegmentPath
from .checks import operation_mode
from .exit_codes import EXIT_INFEASIBLE
from .limits import BYTES_PER_SAMPLE, MIN_SAMPLES, check_memory, sample_count
from .units import is_bare_number, parse_quantity

__all__ = ["check_grid_option", "parse_vmax", "saturation_text", "size_time_optimal", "solve_time_optimal",
           "time_optimal_paths", "time_optimal_report"]

_RATE_UNITS = {"m": {"m/s": 1.0, "mm/s": 1e-3, "cm/s": 1e-2}, "rad": {"rad/s": 1.0, "deg/s": math.pi / 180}}
#: Most spans listed per actuator in the summary.
MAX_SPANS = 6


def _speed(text: str, kind: str) -> float:
    t = text.strip().lower()
    if t in ("inf", "+inf"):
        return math.inf
    for unit, factor in sorted(_RATE_UNITS[kind].items(), key=lambda kv: -len(kv[0])):
        if t.endswith(unit):
            return parse_quantity(t[: -len(unit)], kind, "--vmax") * factor
    other = "m" if kind == "rad" else "rad"
    if any(t.endswith(u) for u in _RATE_UNITS[other]):
        raise InputError(f"--vmax: {text.strip()!r} has a unit of the wrong kind; d1-d3 take m/s (mm/s, cm/s), "
                         "d4 rad/s (deg/s)")
    return parse_quantity(t, kind, "--vmax")


def parse_vmax(text: str | None) -> np.ndarray | None:
    """``--vmax``: one bare number for all four actuators (m/s for d1-d3, rad/s for d4) or four, each
    with an optional unit (``mm/s``, ``cm/s``, ``m/s``; ``deg/s``, ``rad/s`` for the fourth); positive, inf allowed."""
    if text is None:
        return None
    parts = [p for p in text.split(",")]
    if len(parts) == 1:
        if not is_bare_number(parts[0]):  # 1e-2 and inf are bare numbers, 0.2m/s is not
            raise InputError(f"--vmax {text!r}: one value applies to all four actuators and takes no unit; "
                             "give four values to use units (e.g. 200mm/s,200mm/s,200mm/s,90deg/s)")
        vals = [_speed(parts[0], "m")] * 4
    elif len(parts) == 4:
        vals = [_speed(p, "m") for p in parts[:3]] + [_speed(parts[3], "rad")]
    else:
        raise InputError(f"--vmax: expected one value or four (m/s, m/s, m/s, rad/s), got {len(parts)} in {text!r}")
    if any(math.isnan(v) or not v > 0 for v in vals):
        raise InputError(f"--vmax: speeds must be positive, got {text!r}")
    return np.array(vals)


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
    grid = DEFAULT_GRID if args.grid is None else args.grid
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
                       compiled: bool | None) -> tuple[Scenario[TimeOptimalMotion], float] | int:
    """Retime each path; returns (the phases, seconds taken) or EXIT_INFEASIBLE (after printing one line).

    The phases follow each other (each starts at rest where the one before ends): a Scenario.
    """
    drives = getattr(args, "drive_set", None)
    if drives is None:  # with --drives the bounds may be infinite: the drives bound the motion (issue 20)
        split = _finite_split(split)
    vmax = parse_vmax(args.vmax)
    constraints = [ActuatorSpeed(vmax)] if vmax is not None else []
    grid = check_grid_option(args, len(paths))
    motions = []
    t0 = 0.0
    start = time.perf_counter()
    for path in paths:
        try:
            if drives is not None:
                m = drive_time_optimal(path, path.mode or "", drives, split=split, constraints=constraints,
                                       grid=grid, t0=t0, params=params, compiled=compiled, progress=True).motion
            else:
                m = time_optimal(path, path.mode or "", split=split, constraints=constraints, grid=grid, t0=t0,
                                 params=params, compiled=compiled, progress=True)
        except InfeasibleError as exc:
            where = "" if len(paths) == 1 else f"{path.mode} phase: "
            print(f"rpm-casadi solve: infeasible: {where}{' '.join(str(exc).split())}", file=sys.stderr)
            return EXIT_INFEASIBLE
        motions.append(m)
        t0 = m.t_end
    return Scenario(motions), time.perf_counter() - start


def size_time_optimal(motions: Sequence[TimeOptimalMotion], rate: float) -> None:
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
        if m.shrink > 0:
            lines.append(f"{name}: force ranges shrunk internally by {m.shrink:.3g} of their width about their "
                         f"centres (and vmax^2 by as much; {m.iterations} solves) so that the motion between "
                         "gridpoints stays within the bounds")
        lines.append(f"{name}: at a force bound: {saturation_text(m)}")
        if m.vmax is not None:
            lines.append(f"{name}: at a speed bound: {saturation_text(m, speed=True)}")
    return "\n".join(lines)
