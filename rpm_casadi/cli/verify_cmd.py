"""``rpm-casadi verify``: the model against independent multibody computations."""

from __future__ import annotations

import argparse
import time
from typing import cast

from ..errors import InputError, SingularityError
from .checks import check_duration, check_rate, operation_mode, output_path
from .exit_codes import EXIT_ERROR, EXIT_OK
from .limits import BYTES_PER_SAMPLE, check_memory, check_samples
from .mujoco_verify import add_mujoco_option, run_mujoco
from .outputs import add_motion_options, check_outputs, load_params
from .units import parse_weights


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "verify", help="check the model's forces against independent multibody models",
        description="Run every verification check (full-coordinate multibody model, Pinocchio if "
        "installed, the paper's protocol, the power balance, forward simulation) on the paper "
        "scenario or one mode's paper motion; print the table, draw the Fig. 3 comparison, and exit "
        "with status 1 if any check exceeds its tolerance.")
    add_motion_options(p)
    p.add_argument("--method", default="pinv", metavar="NAME",
                   help="force distribution: pinv (default) or zero-reaction")
    p.add_argument("--sim-steps", type=int, default=200, metavar="K", help="RK4 steps per motion (default 200)")
    p.add_argument("--weights", metavar="W1,W2,W3,W4", help="diagonal of W (pinv only; default 1,1,1,1)")
    p.add_argument("--cond-max", type=float, metavar="C",
                   help="largest condition number of J^T W^-1 J accepted in the model's forces before a pose "
                        "counts as singular (default 1e8)")
    p.add_argument("--params", metavar="FILE", help="mechanism parameters (TOML)")
    add_mujoco_option(p)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--plot", type=output_path, default="verify.png", metavar="FILE",
                   help="figure output (default verify.png)")
    g.add_argument("--no-plot", action="store_true", help="do not draw the figure")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..distribution.closed_form import DEFAULT_COND_MAX
    from ..io.atomic import atomic_write_files
    from ..trajectories import QuinticMotion, paper_motion, paper_scenario
    from ..verification.harness.report import check_sim_steps, format_report, verify_motions
    from ..verification.independent.multibody import METHODS
    from ..verification.independent.pinocchio_check import PINOCCHIO_MISSING, available

    if args.method not in METHODS:
        raise InputError(f"--method {args.method!r} is not available for verification; use one of {', '.join(METHODS)}")
    check_duration(args.duration)
    check_rate(args.rate)
    check_sim_steps(args.sim_steps, "--sim-steps")  # before anything is allocated
    fmt = check_outputs(args, csv=False)
    params = load_params(args)
    weights = parse_weights(args.weights) if args.weights else None
    cond_max = DEFAULT_COND_MAX if args.cond_max is None else args.cond_max
    if not cond_max > 1:
        raise InputError(f"--cond-max must be a number above 1, got {cond_max:g}")
    if args.mode is None:
        motions = cast(list[QuinticMotion], list(paper_scenario(args.duration)))
        what = "paper scenario (1R2T then 2R1T)"
    else:
        mode = operation_mode(args.mode)
        motions, what = [paper_motion(mode.name, args.duration)], f"{mode.name} paper motion"
    counts = check_samples([m.t_end - m.t0 for m in motions], args.rate)
    check_memory(sum(counts), BYTES_PER_SAMPLE["verify"])
    t0 = time.perf_counter()
    try:
        reports = verify_motions(motions, params=params, method=args.method, weights=weights, rate=args.rate,
                                 sim_steps=args.sim_steps, cond_max=cond_max, progress=True)
    except SingularityError as exc:
        limit = f"{cond_max:g}"
        raise SingularityError(f"{exc} (on the command line: --cond-max, now {limit})",
                               condition_number=exc.condition_number, index=exc.index) from None
    elapsed = time.perf_counter() - t0
    header = (f"verify: {what}, td = {args.duration:g} s, {args.rate:g} Hz, method {args.method}, "
              f"{args.sim_steps} RK4 steps a motion; {elapsed:.1f} s"
              + ("" if available() else f"\n  note: {PINOCCHIO_MISSING}; its check is skipped"))
    print(format_report(reports, header))
    if fmt is not None:
        from ..plotting.verify import render_verification  # matplotlib only when a figure is drawn

        atomic_write_files([(args.plot, lambda tmp: render_verification(reports, tmp, fmt=fmt))])
        print(f"wrote {args.plot}")
    mujoco_ok = run_mujoco(args, params) if args.mujoco else True
    return EXIT_OK if all(r.passed for r in reports) and mujoco_ok else EXIT_ERROR
