"""``rpm-casadi solve``: actuator forces along the paper's (or a quintic) motion."""

from __future__ import annotations

import math
import time

from ..errors import InputError
from ..io.forces_csv import forces_csv_text
from ..model.modes import OPERATION_MODES, get_mode
from ..solution import solve_trajectories
from ..trajectories import PAPER_DURATION, QuinticMotion, paper_motion, paper_scenario
from .outputs import add_output_options, load_params, plot_format, write_outputs
from .units import parse_floats, parse_pose


def register(sub) -> None:
    p = sub.add_parser(
        "solve", help="solve the actuator forces along a motion",
        description="Solve the actuator forces along the paper's reconfiguration scenario "
        "(1R2T on [0, td], then 2R1T on [td, 2 td]), one mode's paper motion (--mode), "
        "or a quintic between two poses (--mode with --start and --end). Writes a CSV "
        "(SI units) and a plot, and prints the peak forces.")
    p.add_argument("--mode", help="1R2T or 2R1T (any case); omitted: the paper scenario")
    p.add_argument("--duration", type=float, default=PAPER_DURATION, metavar="S",
                   help="duration td of each motion [s] (default 5)")
    p.add_argument("--rate", type=float, default=1000.0, metavar="HZ",
                   help="samples per second, both ends of each motion included (default 1000)")
    p.add_argument("--start", metavar="POSE", help="start pose, e.g. theta=10deg,x=-30mm,z=250mm (with --mode)")
    p.add_argument("--end", metavar="POSE", help="end pose, e.g. theta=0,x=0,z=0.23 (with --mode)")
    p.add_argument("--weights", metavar="W1,W2,W3,W4", help="diagonal of W (positive; default 1,1,1,1)")
    add_output_options(p, csv="forces.csv", plot="forces.png")
    p.set_defaults(func=run)


def motions_from_args(args) -> tuple[list[QuinticMotion], str]:
    """The motions the options ask for, and a one-line description."""
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise InputError(f"--duration must be a positive number of seconds, got {args.duration}")
    if not (math.isfinite(args.rate) and args.rate > 0):
        raise InputError(f"--rate must be a positive number of samples per second, got {args.rate}")
    if (args.start is None) != (args.end is None):
        raise InputError("--start and --end go together")
    if args.mode is None:
        if args.start is not None:
            raise InputError("--start/--end need --mode (1R2T or 2R1T)")
        return paper_scenario(args.duration), f"paper scenario (1R2T then 2R1T), td = {args.duration:g} s"
    mode = get_mode(args.mode)
    if mode.name not in OPERATION_MODES:
        raise InputError(f"--mode must be one of {', '.join(OPERATION_MODES)}, got {args.mode!r}")
    if args.start is None:
        eq = "37" if mode.name == "1R2T" else "38"
        return [paper_motion(mode.name, args.duration)], f"{mode.name} paper motion (Eq. {eq}), td = {args.duration:g} s"
    start, end = parse_pose(args.start, mode), parse_pose(args.end, mode)
    return [QuinticMotion(mode, start, end, args.duration)], f"{mode.name} quintic, td = {args.duration:g} s"


def _pose_text(mode, q) -> str:
    parts = []
    for c, v in zip(mode.coordinates, q):
        parts.append(f"{c}={math.degrees(v):.3f}deg" if c in ("theta", "phi") else f"{c}={v * 1e3:.2f}mm")
    return ",".join(parts)


def summary(solutions, header: str) -> str:
    """The printed summary: peak |f_i| per mode and where it occurs."""
    lines = [header, "peak |f_i| per mode (signed value at the peak):",
             f"  {'mode':<5} {'actuator':<9} {'peak':>12} {'t [s]':>9}  pose"]
    units = ("N", "N", "N", "N m")
    for sol in solutions:
        for i, (val, t, k) in enumerate(sol.peaks()):
            lines.append(f"  {sol.mode.name:<5} {f'f{i + 1} [{units[i]}]':<9} {val:>12.6g} {t:>9.4f}  "
                         f"{_pose_text(sol.mode, sol.trajectory.q[k])}")
    return "\n".join(lines)


def run(args) -> int:
    from .main import EXIT_OK

    from ..plotting.forces import render_forces

    params = load_params(args)
    weights = parse_floats(args.weights, 4, "--weights") if args.weights else None
    motions, what = motions_from_args(args)
    fmt = plot_format(args)
    t0 = time.perf_counter()
    trajectories = [m.sample(args.rate) for m in motions]
    solutions = solve_trajectories(trajectories, params, weights=weights)
    elapsed = time.perf_counter() - t0
    n = sum(len(s.t) for s in solutions)
    wrote = write_outputs(args, lambda: forces_csv_text(solutions),
                          lambda tmp, f: render_forces(solutions, tmp, fmt=f), fmt)

    w = ",".join(f"{x:g}" for x in (weights or (1, 1, 1, 1)))
    print(summary(solutions, f"{what}, {args.rate:g} Hz, {n} samples, method pinv, weights {w}; "
                             f"solved in {elapsed * 1e3:.1f} ms"))
    print(wrote)
    return EXIT_OK
