"""The work of ``rpm-casadi solve`` (its parser: :mod:`.solve_cmd`): actuator forces along the paper's motion,
a quintic, a path file, a trajectory file, or the time-optimal motion along one of these paths."""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence

import numpy as np

from ..backend import cores_state, load_cores, one_shot_compiled
from ..description import DEFAULT_PARAMETERS, Mode, Parameters
from ..distribution.force_split import UNWEIGHTED_METHODS, ForceSplit
from ..distribution.methods import SX_METHODS
from ..drives import DriveOutputs
from ..errors import InfeasibleError, InputError, SingularityError
from ..io.atomic import atomic_write_text
from ..io.forces_csv import forces_csv_text
from ..io.table import table_text
from ..mechanism import ForceSolution, MinDuration, available_methods, compare_methods, min_duration, solve_trajectories
from ..plotting.forces import ForcesFigure, forces_figure, render_forces
from ..plotting.helper import started
from ..trajectories import (
    PAPER_DURATION,
    Motion,
    MotionLike,
    QuinticLaw,
    QuinticMotion,
    SplinePath,
    Trajectory,
    paper_motion,
    paper_scenario,
)
from .animate_cmd import animate_output
from .checks import check_duration, check_rate, operation_mode
from .drives_opts import (
    drive_csv_text,
    drive_outputs_of,
    drive_sizing_text,
    load_drive_option,
    weights_option,
)
from .exit_codes import EXIT_INFEASIBLE, EXIT_OK
from .limits import BYTES_PER_SAMPLE, check_memory, check_samples, sample_count
from .motion_files import load_path, load_trajectory
from .names import COMPARE_HEADER
from .outputs import check_outputs, load_params, write_outputs
from .time_optimal_run import (
    check_grid_option,
    size_time_optimal,
    smooth_report,
    smooth_requested,
    smooth_solutions,
    solve_time_optimal,
    time_optimal_paths,
    time_optimal_report,
)
from .units import parse_floats, parse_pose

#: Sample rate [Hz] when --rate is not given.
DEFAULT_RATE = 1000.0

#: Longest duration tried by --min-duration [s].
MAX_DURATION = 10_000.0


def _given(args: argparse.Namespace, name: str) -> bool:
    return getattr(args, name) not in (None, False)


#: Options that do not go together (argparse destinations).
CONFLICTS = (("path", "start"), ("trajectory", "start"), ("trajectory", "path"), ("trajectory", "time_optimal"),
             ("trajectory", "duration"), ("trajectory", "min_duration"), ("time_optimal", "min_duration"),
             ("time_optimal", "compare_methods"), ("time_optimal", "duration"), ("min_duration", "compare_methods"))


def _check_conflicts(args: argparse.Namespace) -> None:
    why = {"trajectory": " (the file's times fix the motion)", "time_optimal": " (the bounds fix the timing)"}
    for a, b in CONFLICTS:
        if _given(args, a) and _given(args, b):
            raise InputError(f"--{a.replace('_', '-')} and --{b.replace('_', '-')} do not go together"
                             + (why.get(a, "") if b in ("duration", "min_duration") else ""))


def check_options(args: argparse.Namespace) -> None:
    """Refuse options that do not go together (exit 2); fill in the defaults that depend on others."""
    if (args.start is None) != (args.end is None):
        raise InputError("--start and --end go together")
    _check_conflicts(args)
    if args.trajectory is not None and args.rate is not None:
        raise InputError("--trajectory is solved at the file's own sample times; --rate does not apply "
                         "(resample the file to change them)")
    for name in ("vmax", "grid", "force_rate", "jerk", "reserve"):
        if _given(args, name) and not args.time_optimal:
            raise InputError(f"--{name} needs --time-optimal")
    if args.time_optimal and (args.fmin is None or args.fmax is None) and args.drives is None:
        raise InputError("--time-optimal needs finite --fmin and --fmax (one number or four each)")
    if args.mode is None and args.start is not None:
        raise InputError("--start/--end need --mode (1R2T or 2R1T)")
    if args.method is None:
        args.method = "exact" if args.time_optimal else "pinv"
    if args.duration is None:
        args.duration = PAPER_DURATION
    args.rate_given = args.rate is not None
    if args.rate is None:
        args.rate = DEFAULT_RATE


def _infer_mode(args: argparse.Namespace) -> None:
    """--path/--trajectory without --mode: the mode the file's header names."""
    if args.mode is None and (args.path or args.trajectory):
        from ..io.motion_csv import read_motion_csv
        from .motion_files import _modes

        file = args.path or args.trajectory
        args.mode = read_motion_csv(file, _modes(), timed=bool(args.trajectory),
                                    option="--path" if args.path else "--trajectory").mode


def motions_from_args(args: argparse.Namespace, duration: float | None = None,
                      params: Parameters = DEFAULT_PARAMETERS) -> tuple[list[MotionLike], str]:
    """The motions the options ask for (with td = ``duration`` if given), and a description."""
    td = args.duration if duration is None else duration
    check_duration(td)
    check_rate(args.rate)
    if args.mode is None:
        return list(paper_scenario(td)), f"paper scenario (1R2T then 2R1T), td = {td:g} s"
    mode = operation_mode(args.mode)
    if args.path is not None:
        path = load_path(args.path, mode.name, params)
        return ([Motion(path, QuinticLaw(td))],
                f"{mode.name} spline through the {len(path.waypoints)} waypoints of {args.path}, quintic, "
                f"td = {td:g} s")
    if args.start is None:
        eq = "37" if mode.name == "1R2T" else "38"
        return [paper_motion(mode.name, td)], f"{mode.name} paper motion (Eq. {eq}), td = {td:g} s"
    start, end = parse_pose(args.start, mode), parse_pose(args.end, mode)
    return [QuinticMotion(mode, start, end, duration=td)], f"{mode.name} quintic, td = {td:g} s"


def _pose_text(mode: Mode, q: Sequence[float]) -> str:
    parts = []
    for c, v in zip(mode.coordinates, q, strict=True):
        parts.append(f"{c}={math.degrees(v):.3f}deg" if c in ("theta", "phi") else f"{c}={v * 1e3:.2f}mm")
    return ",".join(parts)


def summary(solutions: Sequence[ForceSolution], header: str) -> str:
    """The printed summary: peak |f_i| per mode and where it occurs."""
    lines = [header, "peak |f_i| per mode (signed value at the peak):",
             f"  {'mode':<5} {'actuator':<9} {'peak':>12} {'t [s]':>9}  pose"]
    units = ("N", "N", "N", "N m")
    for sol in solutions:
        for i, (val, t, k) in enumerate(sol.peaks()):
            lines.append(f"  {sol.mode.name:<5} {f'f{i + 1} [{units[i]}]':<9} {val:>12.6g} {t:>9.4f}  "
                         f"{_pose_text(sol.mode, sol.trajectory.q[k])}")
    return "\n".join(lines)


def _sized(motions: Sequence[MotionLike], rate: float, *, min_samples: bool = True) -> None:
    """Refuse a run with too few samples a motion or too many for the memory budget (before sampling)."""
    durations = [m.t_end - m.t0 for m in motions]
    counts = check_samples(durations, rate) if min_samples else [sample_count(td, rate) for td in durations]
    check_memory(sum(counts), BYTES_PER_SAMPLE["solve"])


def trajectories_from_args(args: argparse.Namespace, params: Parameters, duration: float | None = None, *,
                           min_samples: bool = True) -> tuple[list[Trajectory], str]:
    """The sampled motions the options ask for and a description (a --trajectory file as it is)."""
    if args.trajectory is not None:
        tr, rates = load_trajectory(args.trajectory, args.mode and operation_mode(args.mode).name, params)
        check_memory(len(tr), BYTES_PER_SAMPLE["solve"])
        return [tr], f"{tr.mode.name} trajectory {args.trajectory} at its own {len(tr)} sample times, {rates}"
    motions, what = motions_from_args(args, duration, params)
    _sized(motions, args.rate, min_samples=min_samples)
    return [m.sample(args.rate) for m in motions], what


def _cond_max_named(exc: SingularityError, split: ForceSplit) -> SingularityError:
    """The singularity error with the command line's way to change the limit."""
    return SingularityError(f"{exc} (on the command line: --cond-max, now {split.cond_max:g})",
                            condition_number=exc.condition_number, index=exc.index)


def _solve_samples(args: argparse.Namespace, trajectories: list[Trajectory], params: Parameters,
                   split: ForceSplit) -> list[ForceSolution]:
    """:func:`solve_trajectories` with --no-compile; a singularity names --cond-max."""
    try:
        compiled = _compiled(args, params, sum(len(t.t) for t in trajectories))
        return solve_trajectories(trajectories, split=split, params=params, compiled=compiled)
    except SingularityError as exc:
        raise _cond_max_named(exc, split) from None


def _compiled(args: argparse.Namespace, params: Parameters, samples: int) -> bool:
    """False with --no-compile; else the compiled core if built (or worth the wait), see one_shot_compiled.

    When compiled, the cores are loaded (or compiled) here, and the time that took is added to
    ``args.core_load`` (seconds, what it was), so that the summary gives it apart from the solve.
    """
    if args.no_compile:
        return False
    state, t0 = cores_state(params), time.perf_counter()
    if not one_shot_compiled(params, samples):  # loads cores found whole in the cache
        return False
    load_cores(params)
    if state != "loaded":
        seconds, what = getattr(args, "core_load", (0.0, "loading" if state == "cached" else "compiling"))
        args.core_load = (seconds + time.perf_counter() - t0, what)
    return True


def _core_seconds(args: argparse.Namespace) -> float:
    """Seconds spent loading or compiling the compiled cores so far in this run."""
    return float(getattr(args, "core_load", (0.0, ""))[0])


def _min_duration(args: argparse.Namespace, params: Parameters, split: ForceSplit) -> tuple[MinDuration, str]:
    """:func:`rpm_casadi.min_duration` on the motion of the options (to 1 ms), and its description."""
    described: list[str] = []

    def build(td: float) -> list[MotionLike]:
        motions, what = motions_from_args(args, td, params)
        _sized(motions, args.rate, min_samples=not described)
        described.append(what)
        return motions

    samples = sum(sample_count(m.t_end - m.t0, args.rate) for m in build(args.duration))
    try:
        found = min_duration(build, split=split, rate=args.rate, start=args.duration, resolution=1e-3,
                             max_duration=MAX_DURATION, params=params, compiled=_compiled(args, params, samples))
    except SingularityError as exc:
        raise _cond_max_named(exc, split) from None
    return found, motions_from_args(args, found.duration, params)[1]


def _compare(args: argparse.Namespace, params: Parameters, split: ForceSplit) -> int:
    trajectories, what = trajectories_from_args(args, params)
    n = sum(len(t) for t in trajectories)
    rate = "" if args.trajectory else f"{args.rate:g} Hz, "
    print(f"{what}, {rate}{n} samples; bounds fmin = {_fmt4(split.fmin)}, fmax = {_fmt4(split.fmax)}")
    try:
        rows = compare_methods(trajectories, split=split, params=params, compiled=_compiled(args, params, n))
    except SingularityError as exc:
        raise _cond_max_named(exc, split) from None
    head = (f"{'method':<14} {'|f1| [N]':>9} {'|f2| [N]':>9} {'|f3| [N]':>9} {'|f4| [N m]':>10} "
            f"{'|reaction| [N m]':>17} {'infeasible':>10} {'us/sample':>10}")
    print(head)
    print("-" * len(head))
    by_method = {r.method: r for r in rows}
    for method in available_methods():
        r = by_method.get(method)
        if r is None:
            print(f"{method:<14} (needs finite --fmin and --fmax)")
            continue
        p = r.peaks
        react = ("nan" if math.isnan(r.peak_reaction) else f"{r.peak_reaction:.3g}") + (
            f" (+{r.reaction_inf} inf)" if r.reaction_inf else "")
        print(f"{method:<14} {p[0]:>9.4f} {p[1]:>9.4f} {p[2]:>9.4f} {p[3]:>10.4f} "
              f"{react:>17} {r.infeasible:>10d} {r.seconds_per_sample * 1e6:>10.2f}")
    print("reaction: load on the reconfigurable joint of limb 3; inf where the motion reaches the "
          "switch configuration with a split that loads it. Time per sample includes inverse dynamics.")
    if args.out is not None:
        table = [(r.method, *r.peaks, r.peak_reaction, r.reaction_inf, r.infeasible, r.seconds_per_sample * 1e6)
                 for r in rows]
        cols = ([np.array(c) for c in zip(*table, strict=True)] if table
                else [np.array([])] * len(COMPARE_HEADER))
        atomic_write_text(args.out, table_text(COMPARE_HEADER, cols))
        print(f"wrote {args.out}")
    return 0


def _fmt4(v: Sequence[float]) -> str:
    return ",".join(f"{x:g}" for x in v)


def _check_method(method: str) -> None:
    """Raise :class:`InputError` for a method not usable here; a known QP solver not installed names its extra."""
    from ..distribution.qp import EXTRA_FOR, QP_SETTINGS

    if method in SX_METHODS:  # always available: the QP solvers (qpsolvers, 0.2 s to import) are not asked
        return
    avail = available_methods()
    if method in avail:
        return
    solver = method[3:] if method.startswith("qp:") else None
    if solver in EXTRA_FOR:
        raise InputError(f"--method {method}: the QP solver {solver} is not installed; install it with "
                         f"pip install 'rpm-casadi[{EXTRA_FOR[solver]}]'")
    if solver in QP_SETTINGS:
        raise InputError(f"--method {method}: the QP solver {solver} is not installed; install it with "
                         f"pip install 'qpsolvers[{solver}]'")
    raise InputError(f"unknown --method {method!r}; available here: {', '.join(avail)}")


def split_from_args(args: argparse.Namespace, *, method: str | None = None) -> ForceSplit:
    """The :class:`ForceSplit` of --method (or ``method``), --weights, --fmin, --fmax and --cond-max."""
    method = args.method if method is None else method
    _check_method(method)
    if args.weights and method in UNWEIGHTED_METHODS:
        raise InputError(f"--weights does not go with --method {method}: its forces do not depend on W "
                         "(leave --weights out, or choose pinv, exact, min-max or qp:<solver>)")
    weights = weights_option(args, getattr(args, "drive_set", None))
    if args.cond_max is not None and not args.cond_max > 1:
        raise InputError(f"--cond-max must be a number above 1, got {args.cond_max:g}")
    fmin = parse_floats(args.fmin, 4, "--fmin", allow_single=True, allow_inf=True) if args.fmin else None
    fmax = parse_floats(args.fmax, 4, "--fmax", allow_single=True, allow_inf=True) if args.fmax else None
    extra = {} if args.cond_max is None else {"cond_max": args.cond_max}
    return ForceSplit(method, weights=weights, fmin=fmin, fmax=fmax, drives=getattr(args, "drive_set", None), **extra)


def run(args: argparse.Namespace) -> int:
    check_options(args)
    if args.compare_methods:
        if args.out is not None:
            check_outputs(args, plot=False)
        fmt = None
    else:
        _check_method(args.method)
        fmt = check_outputs(args, derived=(_phase_plot_path,) if args.time_optimal else ())
    _infer_mode(args)
    args.drive_set = load_drive_option(args)
    split = split_from_args(args, method="pinv" if args.compare_methods and args.method in UNWEIGHTED_METHODS else None)
    params = load_params(args)
    if args.compare_methods:
        return _compare(args, params, split)
    if args.time_optimal:
        return _run_time_optimal(args, params, split, fmt)

    prefix = ""
    if args.min_duration:
        if args.fmin is None and args.fmax is None:
            raise InputError("--min-duration needs --fmin and/or --fmax")
        t0 = time.perf_counter()
        try:
            found, what = _min_duration(args, params, split)
        except InfeasibleError as exc:
            print(f"rpm-casadi solve: infeasible: {exc}", file=sys.stderr)
            return EXIT_INFEASIBLE
        td, solutions = found.duration, found.solutions
        below = f"not at {td - 0.001:.3f} s" if td > 0.001 else "the shortest duration tried"
        prefix = f"minimum duration td = {td:.3f} s (to 1 ms; feasible there, {below})\n"
    else:
        trajectories, what = trajectories_from_args(args, params)
        t0 = time.perf_counter()  # the solve alone: reading a --trajectory file is not timed
        solutions = _solve_samples(args, trajectories, params, split)
    elapsed = time.perf_counter() - t0 - _core_seconds(args)  # the compile or load is reported apart
    drawn = None if fmt is None else _forces_started(args, forces_figure(solutions), fmt)

    def figure(tmp: str, f: str) -> None:  # drawn by the figure helper meanwhile, if there is one
        assert drawn is not None
        _write_bytes(tmp, drawn())

    outs = _drive_outputs(args, solutions, params)
    wrote = write_outputs(args, lambda: _csv_text(solutions, outs), figure, fmt)
    print(prefix + summary(solutions, _headline(args, what, solutions, split, elapsed)))
    _print_sizing(args, solutions, outs)
    print(wrote)
    animate_output(args)
    return _infeasible_status(solutions)


def _headline(args: argparse.Namespace, what: str, solutions: Sequence[ForceSolution], split: ForceSplit,
              elapsed: float) -> str:
    n = sum(len(s.t) for s in solutions)
    w = _fmt4(split.weights or (1, 1, 1, 1))
    bounds = f", bounds [{_fmt4(split.fmin)}] .. [{_fmt4(split.fmax)}]" if split.bounded else ""
    rate = "" if args.trajectory else f"{args.rate:g} Hz, "
    core = getattr(args, "core_load", None)
    took = "" if core is None else f" ({core[1]} the C core took {core[0] * 1e3:.1f} ms more)"
    return (f"{what}, {rate}{n} samples, method {split.method}, weights {w}{bounds}; "
            f"solved in {elapsed * 1e3:.1f} ms{took}")


def _run_time_optimal(args: argparse.Namespace, params: Parameters, split: ForceSplit, fmt: str | None) -> int:
    mode = None if args.mode is None else operation_mode(args.mode).name
    paths = time_optimal_paths(args, lambda: load_path(args.path, mode, params))
    grid = check_grid_option(args, len(paths))
    done = solve_time_optimal(args, paths, params=params, split=split,
                              compiled=_compiled(args, params, 3 * grid * len(paths)))
    if isinstance(done, int):
        return done
    motions, seconds = done
    size_time_optimal(motions, args.rate)
    t0, core0 = time.perf_counter(), _core_seconds(args)
    solutions = _solve_samples(args, [m.sample(args.rate) for m in motions], params, split)
    smooth = smooth_requested(args)  # the smooth law (--force-rate, --jerk): its own split of the forces
    if smooth:
        solutions = smooth_solutions(motions, solutions)
    elapsed = time.perf_counter() - t0 - (_core_seconds(args) - core0)
    saturated = None if smooth else [m.saturated_spans() for m in motions]

    def figure(tmp: str, f: str) -> None:
        if smooth:
            from ..plotting.smooth import render_smooth

            render_smooth(motions, tmp, fmt=f)
            return
        render_forces(solutions, tmp, fmt=f, saturated=saturated)

    def phase_figure(tmp: str, f: str) -> None:
        from ..plotting.phase import render_phase

        render_phase([m.bang_bang for m in motions] if smooth else motions, tmp, fmt=f)

    outs = _drive_outputs(args, solutions, params)
    wrote = write_outputs(args, lambda: _csv_text(solutions, outs), figure, fmt,
                          more=[] if fmt is None else [(_phase_plot_path(args.plot), phase_figure)])
    if args.mode is None:
        what = "paper scenario (1R2T then 2R1T), each phase time-optimal"
    elif isinstance(paths[0], SplinePath):
        what = f"{mode} spline through the {len(paths[0].waypoints)} waypoints of {args.path}, time-optimal"
    else:
        eq = "37" if mode == "1R2T" else "38"
        what = f"{mode} {'segment' if args.start else f'paper motion (Eq. {eq})'}, time-optimal"
    if smooth:
        what += ", smooth (bounded force rate / jerk; forces: the law's own split)"
    print(smooth_report(motions, seconds) if smooth else time_optimal_report(motions, seconds))
    print(summary(solutions, _headline(args, what, solutions, split, elapsed)))
    _print_sizing(args, solutions, outs)
    print(wrote)
    animate_output(args)
    return _infeasible_status(solutions)


def _forces_started(args: argparse.Namespace, data: ForcesFigure, fmt: str) -> Callable[[], bytes]:
    """Start drawing the force figure (in the figure helper :mod:`.solve_cmd` started, if any, while the
    CSV is written); the function returned gives the file's bytes."""
    return started(getattr(args, "figure_helper", None), "rpm_casadi.plotting.forces:render_forces_bytes", data,
                   fmt=fmt)


def _write_bytes(path: str, data: bytes) -> None:
    with open(path, "wb") as f:
        f.write(data)


def _phase_plot_path(plot: str) -> str:
    """The phase-plane figure's path next to ``plot`` (:func:`rpm_casadi.plotting.phase.phase_plot_path`)."""
    from ..plotting.phase import phase_plot_path

    return phase_plot_path(plot)


def _drive_outputs(args: argparse.Namespace, solutions: Sequence[ForceSolution],
                   params: Parameters) -> list[DriveOutputs] | None:
    """With ``--drives``: the drive outputs of the solutions, once for the CSV and the sizing table."""
    return None if args.drive_set is None else drive_outputs_of(solutions, args.drive_set, params)


def _csv_text(solutions: Sequence[ForceSolution], outs: list[DriveOutputs] | None) -> str:
    text = forces_csv_text(solutions)
    return text if outs is None else drive_csv_text(text, outs)


def _print_sizing(args: argparse.Namespace, solutions: Sequence[ForceSolution],
                  outs: list[DriveOutputs] | None) -> None:
    if outs is not None:
        print(drive_sizing_text(solutions, args.drive_set, outs))


def _infeasible_status(solutions: Sequence[ForceSolution]) -> int:
    spans = [(s.mode.name, a, b) for s in solutions for a, b in s.infeasible_spans()]
    if spans:
        print("INFEASIBLE: the forces violate the bounds on " + "; ".join(
            f"{m} t = {a:.4f}..{b:.4f} s" for m, a, b in spans))
        return EXIT_INFEASIBLE
    return EXIT_OK
