"""``rpm-casadi excite``: an excitation trajectory for identification (docs/identification.md)."""

from __future__ import annotations

import argparse

from .checks import check_duration, check_rate, operation_mode, output_path
from .outputs import load_params
from .units import parse_floats

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "excite", help="an excitation trajectory for identification",
        description="A finite-Fourier-series motion, at rest at its start and end, inside the mechanism "
        "limits (and --fmin/--fmax if given) that minimises the condition number of the base regressor. "
        "Written as a CSV that `solve --trajectory` reads (SI units).")
    p.add_argument("--mode", required=True, help="1R2T or 2R1T (any case)")
    p.add_argument("--duration", type=float, required=True, metavar="S", help="period of the motion [s]")
    p.add_argument("--out", type=output_path, required=True, metavar="FILE", help="trajectory CSV")
    p.add_argument("--harmonics", type=int, default=5, metavar="H", help="harmonics of the series (default 5)")
    p.add_argument("--rate", type=float, default=1000.0, metavar="HZ", help="samples per second (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the start coefficients (default 0)")
    p.add_argument("--params", metavar="FILE", help="mechanism parameters (TOML, see `rpm-casadi params`)")
    p.add_argument("--fmin", metavar="V", help="lower force bound: one number or four (N for f1-f3, N m for "
                   "f4); the motion's forces can be split within the bounds (the exact split)")
    p.add_argument("--fmax", metavar="V", help="upper force bound: one number or four")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..distribution.force_split import ForceSplit
    from ..identification import excitation
    from ..identification.excitation import write_trajectory_csv
    from ..io.targets import check_output_paths

    mode = operation_mode(args.mode)
    duration = check_duration(args.duration)
    rate = check_rate(args.rate)
    check_output_paths([("--out", args.out)])
    lo = parse_floats(args.fmin, 4, "--fmin", allow_single=True, allow_inf=True) if args.fmin else None
    hi = parse_floats(args.fmax, 4, "--fmax", allow_single=True, allow_inf=True) if args.fmax else None
    # The bounds on some split of the forces (exact), as in solve --time-optimal, track and optimize.
    split = ForceSplit("exact", fmin=lo, fmax=hi) if lo is not None or hi is not None else None
    res = excitation(mode.name, params=load_params(args), duration=duration, harmonics=args.harmonics,
                     split=split, seed=args.seed)
    tr = res.motion.sample(rate)
    write_trajectory_csv(args.out, tr)
    print(f"excitation {mode.name}, {duration:g} s, {args.harmonics} harmonics: condition number "
          f"{res.cond:.4g} of the base regressor ({res.base.count} identifiable combinations)")
    print(f"wrote {args.out} ({len(tr)} samples)")
    return 0
