"""``rpm-casadi optimize``: the optimal motion between two poses, or through the mode switch (IPOPT)."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

from ..errors import InfeasibleError, InputError
from .animate_cmd import add_animate_option, animate_output
from .checks import check_rate, operation_mode
from .exit_codes import EXIT_INFEASIBLE, EXIT_OK
from .limits import BYTES_PER_SAMPLE, check_memory, sample_count
from .names import OBJECTIVES
from .names import OPTIMAL_INTERVALS as DEFAULT_INTERVALS
from .names import OPTIMAL_MARGIN as DEFAULT_MARGIN
from .outputs import add_output_options, check_outputs, load_params
from .units import parse_floats, parse_pose, parse_quantity

if TYPE_CHECKING:  # the library is imported when the command runs (the parser stays light)
    from ..description import Mode
    from ..distribution import ForceSplit
    from ..drives import DriveOutputs, Drives
    from ..mechanism import ForceSolution
    from ..optimal import OptimalMotion

__all__ = ["register", "run", "parse_switch"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "optimize", help="optimal motion between two poses, or through the mode switch (IPOPT)",
        description="Find the optimal rest-to-rest motion between two poses of one mode (--mode), or, without "
        "--mode, a reconfiguration from a 1R2T --start to a 2R1T --end through a switch configuration "
        "(phi = 0, x = z tan(theta)) where the mechanism stops; the optimiser chooses the path and the timing "
        "with the exact redundant-actuation condition (forces as variables, J^T F = tau, fmin <= F <= fmax). "
        "Writes the same CSV as solve (sampled at --rate, forces recomputed by the model with --method), a force "
        "figure and a path figure, and prints a summary. Exit status 3: no motion within the bounds.")
    p.add_argument("--mode", help="1R2T or 2R1T (any case); omitted: a reconfiguration 1R2T -> 2R1T")
    p.add_argument("--start", metavar="POSE",
                   help="start pose (default: the paper's), e.g. theta=10deg,x=-30mm,z=250mm")
    p.add_argument("--end", metavar="POSE", help="end pose (default: the paper's), e.g. theta=10deg,phi=10deg,z=250mm")
    p.add_argument("--switch", metavar="POSE", help="fix the switch configuration, e.g. theta=0,z=230mm "
                   "(x = z tan(theta) and phi = 0 follow); default: the optimiser chooses it")
    p.add_argument("--objective", default="time", metavar="NAME",
                   help=f"{', '.join(OBJECTIVES)} (default time): shortest motion, integral of F^T W F, or "
                        "integral of sum |f_i d_i'| over --duration")
    p.add_argument("--duration", type=float, metavar="S", help="duration of each phase [s] (effort and energy)")
    p.add_argument("--fmin", metavar="V", help="lower force bound: one number or four (N for f1-f3, N m for f4)")
    p.add_argument("--fmax", metavar="V", help="upper force bound: one number or four (N for f1-f3, N m for f4)")
    p.add_argument("--vmax", metavar="V", help="actuator speed bound: one number or four (m/s for d1-d3, rad/s for d4)")
    p.add_argument("--margin", default=f"{DEFAULT_MARGIN * 1e3:g}mm", metavar="D",
                   help="workspace margin: each square root of Eq. (6) stays at least D long "
                        f"(e.g. 5mm; default {DEFAULT_MARGIN * 1e3:g}mm)")
    p.add_argument("--weights", metavar="W1,W2,W3,W4",
                   help="diagonal of W (positive; default 1,1,1,1), or 'drives' (W from 1/(r eta tm_rated)^2)")
    p.add_argument("--drives", metavar="FILE",
                   help="drives file (TOML, see 'rpm-casadi params --drives'): the drive limits hold at and between "
                        "the nodes (motor speed, torque-speed envelope, RMS torque against the rated torque; "
                        "--fmin/--fmax optional), energy becomes the electrical energy when kt and R are given, "
                        "and the CSV gets the drive columns and the sizing table is printed")
    p.add_argument("--regen", action="store_true",
                   help="with the electrical energy (--objective energy, --drives with kt and R): braking power is "
                        "recovered (default: counted as zero)")
    p.add_argument("--reserve", type=float, default=0.0, metavar="R",
                   help="fraction in [0, 1) of every bound kept free for feedback: force boxes shrink about their "
                        "centre, the drives' peak torques are derated (default 0)")
    p.add_argument("--intervals", type=int, default=DEFAULT_INTERVALS, metavar="N",
                   help=f"intervals per phase (default {DEFAULT_INTERVALS})")
    p.add_argument("--rate", type=float, default=1000.0, metavar="HZ", help="output samples per second (default 1000)")
    p.add_argument("--method", default="exact", metavar="NAME",
                   help="distribution method of the output forces (default exact: min F^T W F within the bounds)")
    p.add_argument("--jit", action="store_true", help="compile the NLP's derivatives to C before solving")
    add_output_options(p, csv="optimal.csv", plot="optimal.png")
    add_animate_option(p)
    p.set_defaults(func=run)


def parse_switch(text: str) -> dict[str, float]:
    """``theta=0,z=230mm`` (optionally phi and x, which must fit) -> a mapping [rad, m]."""
    out: dict[str, float] = {}
    for part in filter(None, (s.strip() for s in text.split(","))):
        if "=" not in part:
            raise InputError(f"--switch {text!r}: expected name=value, got {part!r}")
        key, val = (s.strip().lower() for s in part.split("=", 1))
        if key not in ("theta", "phi", "x", "z"):
            raise InputError(f"--switch {text!r}: {key!r} is not a coordinate; use theta and z")
        out[key] = parse_quantity(val, "rad" if key in ("theta", "phi") else "m", key)
    return out


def _pose_text(mode: Mode, q: Sequence[float]) -> str:
    return ",".join(f"{c}={math.degrees(v):.3f}deg" if c in ("theta", "phi") else f"{c}={v * 1e3:.2f}mm"
                    for c, v in zip(mode.coordinates, q, strict=True))


def _poses(args: argparse.Namespace) -> tuple[str | None, Sequence[float], Sequence[float]]:
    from ..trajectories import PAPER_POSES

    if args.mode is not None:
        mode = operation_mode(args.mode)
        if args.switch is not None:
            raise InputError("--switch is for a reconfiguration (no --mode); drop --switch or --mode")
        s0, e0 = PAPER_POSES[mode.name]
        return mode.name, (parse_pose(args.start, mode) if args.start else s0), (
            parse_pose(args.end, mode) if args.end else e0)
    m1, m2 = operation_mode("1R2T"), operation_mode("2R1T")
    start = parse_pose(args.start, m1) if args.start else PAPER_POSES["1R2T"][0]
    end = parse_pose(args.end, m2) if args.end else PAPER_POSES["2R1T"][1]
    return None, start, end


def _summary(motion: OptimalMotion, solutions: Sequence[ForceSolution], what: str, wall: float) -> str:
    import numpy as np

    units = {"time": "s", "effort": "N^2 s", "energy": "J"}
    lines = [what,
             f"objective {motion.objective}: {motion.objective_value:.6g} {units[motion.objective]}; "
             f"duration {motion.duration:.6g} s (" + ", ".join(
                 f"{p.mode.name} {p.duration:.6g} s" for p in motion.phases) + ")"]
    if motion.energy_check is not None:
        dr = motion.split.drives
        kind = "electrical" if dr is not None and dr.kt is not None and dr.R is not None else "mechanical"
        lines.append(f"{kind} energy resampled at 20 kHz on the exact model: {motion.energy_check:.6g} J")
    if motion.switch_pose is not None:
        th, _, x, z = motion.switch_pose
        lines.append(f"switch configuration: theta={math.degrees(th):.4f}deg, phi=0, x={x * 1e3:.3f}mm, "
                     f"z={z * 1e3:.3f}mm at t = {motion.phases[0].duration:.6g} s")
    lines.append(f"IPOPT: {motion.status}, {motion.iterations} iterations in {motion.solves} solve(s), "
                 f"{motion.solve_time:.3f} s (all {wall:.3f} s)")
    extra = f", bounds tightened internally by {motion.shrink:.3g}" if motion.shrink else ""
    if motion.reserve:
        lines.append(f"reserved for feedback: {motion.reserve:g} of every bound")
    lines.append(f"largest bound violation between the nodes: {motion.max_violation:.3g} of the range{extra}")
    F = np.vstack([s.F for s in solutions])
    units4 = ("N", "N", "N", "N m")
    lines.append("peak |f_i|: " + ", ".join(f"f{i + 1} {np.max(np.abs(F[:, i])):.6g} {units4[i]}" for i in range(4)))
    return "\n".join(lines)


def _split(args: argparse.Namespace, drives: Drives | None) -> ForceSplit:
    """The ForceSplit of --method, --weights, --fmin/--fmax and --drives."""
    from ..distribution import ForceSplit
    from .drives_opts import weights_option

    weights = weights_option(args, drives) if drives is not None else (
        parse_floats(args.weights, 4, "--weights") if args.weights else None)
    return ForceSplit(
        args.method, weights=weights,
        fmin=parse_floats(args.fmin, 4, "--fmin", allow_single=True, allow_inf=True) if args.fmin else None,
        fmax=parse_floats(args.fmax, 4, "--fmax", allow_single=True, allow_inf=True) if args.fmax else None,
        drives=drives)


def _csv_text(solutions: Sequence[ForceSolution], outs: list[DriveOutputs] | None) -> str:
    from ..io.forces_csv import forces_csv_text
    from .drives_opts import drive_csv_text

    text = forces_csv_text(solutions)
    return text if outs is None else drive_csv_text(text, outs)


def _check_args(args: argparse.Namespace) -> tuple[str, float]:
    """The objective and the margin [m], with --rate and --intervals checked."""
    from ..optimal import check_objective

    objective = check_objective(args.objective, args.duration)
    check_rate(args.rate)
    margin = parse_quantity(args.margin, "m", "--margin")
    if not (math.isfinite(margin) and margin >= 0):
        raise InputError(f"--margin must be a non-negative length, got {args.margin!r}")
    if not 2 <= args.intervals <= 100_000:
        raise InputError(f"--intervals must be from 2 to 100000, got {args.intervals}")
    return objective, margin


def run(args: argparse.Namespace) -> int:
    import time

    from ..io.atomic import atomic_write_files, write_text
    from ..io.targets import check_output_paths, is_stdout
    from ..mechanism import solve_trajectories
    from ..optimal import IpoptOptions, optimize
    from .drives_opts import drive_outputs_of, drive_sizing_text, load_drive_option

    fmt = check_outputs(args)
    path_plot = None
    if fmt is not None:
        from ..plotting.optimal import path_figure_name  # matplotlib only when a figure is drawn

        path_plot = path_figure_name(args.plot)
        if is_stdout(args.plot):
            raise InputError("--plot -: the optimize figures need file names (forces and path)")
        check_output_paths([("--out", args.out), ("--plot", args.plot), ("--plot (path figure)", path_plot)])
    objective, margin = _check_args(args)
    params = load_params(args)
    drives = load_drive_option(args)
    split = _split(args, drives)
    vmax = parse_floats(args.vmax, 4, "--vmax", allow_single=True, allow_inf=True) if args.vmax else None
    mode, start, end = _poses(args)
    switch = parse_switch(args.switch) if args.switch else None
    if objective == "time" and not split.finite and drives is None:
        raise InputError("--objective time needs finite --fmin and --fmax or --drives (else the motion could be "
                         "arbitrarily fast)")

    t0 = time.perf_counter()
    try:
        motion = optimize(mode, start, end, objective=objective, split=split, duration=args.duration, vmax=vmax,
                          margin=margin, params=params, intervals=args.intervals, switch=switch,
                          ipopt=IpoptOptions(jit=args.jit), regen=args.regen, reserve=args.reserve, progress=True)
    except InfeasibleError as exc:
        print(f"rpm-casadi optimize: infeasible: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_INFEASIBLE
    check_memory(sum(sample_count(p.duration, args.rate) for p in motion.phases), BYTES_PER_SAMPLE["solve"])
    solutions = solve_trajectories(motion.sample(args.rate), params=params, split=motion.split)  # (as reserved)
    wall = time.perf_counter() - t0

    outs = None if drives is None else drive_outputs_of(solutions, drives, params)
    csv_text = _csv_text(solutions, outs)
    items = [(args.out, lambda tmp: write_text(tmp, csv_text))]
    if fmt is not None:
        from ..plotting.forces import render_forces
        from ..plotting.optimal import render_optimal_path

        title = f"Actuator forces along the optimal motion ({objective}; split {args.method})"
        items.append((args.plot, lambda tmp: render_forces(solutions, tmp, fmt=fmt, title=title)))
        items.append((path_plot, lambda tmp: render_optimal_path(solutions, motion, tmp, fmt=fmt)))
    atomic_write_files(items)
    names = ["standard output" if is_stdout(args.out) else args.out] + ([] if fmt is None else [args.plot, path_plot])

    if mode is None:
        what = (f"reconfiguration 1R2T ({_pose_text(operation_mode('1R2T'), start)}) -> switch -> 2R1T "
                f"({_pose_text(operation_mode('2R1T'), end)})")
    else:
        m = operation_mode(mode)
        what = f"{m.name} ({_pose_text(m, start)}) -> ({_pose_text(m, end)})"
    what += f", {args.intervals} intervals per phase, {args.rate:g} Hz output, forces split by {args.method}"
    print(_summary(motion, solutions, what, wall))
    if drives is not None and outs is not None:
        print(drive_sizing_text(solutions, drives, outs))
    print("wrote " + ", ".join(names))
    animate_output(args)
    spans = [(s.mode.name, a, b) for s in solutions for a, b in s.infeasible_spans()]
    if spans:
        print(f"INFEASIBLE with --method {args.method}: the output forces violate the bounds on " + "; ".join(
            f"{m} t = {a:.4f}..{b:.4f} s" for m, a, b in spans))
        return EXIT_INFEASIBLE
    return EXIT_OK
