"""``rpm-casadi sweep``: evaluate designs over a grid of parameter values, locally or on a Dask cluster."""

from __future__ import annotations

import argparse
import os
import sys
from typing import TYPE_CHECKING, Any

from ..errors import InputError
from .checks import check_duration, check_rate, output_path
from .exit_codes import EXIT_OK
from .names import SWEEP_METRICS as METRICS
from .units import parse_floats, parse_pose, parse_quantity

if TYPE_CHECKING:
    from ..description.modes import Mode
    from ..sweep.run import SweepRun

_MASS = {"kg": 1.0, "g": 1e-3}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep", help="evaluate designs over a grid of parameter values (locally or on a Dask cluster)",
        description="Evaluate every design of a grid (or a Latin hypercube) over keys of the parameters file "
        "on a task: peak forces, time-optimal duration, manipulability statistics. One parametric core "
        "serves every design. Writes one CSV row a design (SI units; written in chunks of whole rows, so "
        "Ctrl-C keeps what is done and --resume continues it), a figure, and the best design per metric. "
        "Runs on a local Dask cluster of --workers processes, on an existing cluster (--scheduler), or in "
        "one process without dask (pip install 'rpm-casadi[sweep]').")
    p.add_argument("--vary", action="append", required=True, metavar="KEY=VALUES",
                   help="a key of the parameters file and its values: lo:hi:n (e.g. a=80mm:100mm:5) or a list "
                   "v1,v2,v3; m_links=... sets all three links, m_links[2]=... one (1-based); repeat per key")
    p.add_argument("--task", default="paper",
                   help="paper (default), MODE:POSE:POSE... (e.g. 1R2T:theta=0,x=0,z=230mm:theta=5deg,x=10mm,"
                   "z=250mm), a file of such lines, or a waypoint CSV (*.csv, the format of solve --path)")
    p.add_argument("--metrics", default="peak-force", help=f"comma-separated, of {', '.join(METRICS)} "
                   "(default peak-force)")
    p.add_argument("--fmin", metavar="F", help="lower force bounds: one number or f1,f2,f3,f4 [N, N m]")
    p.add_argument("--fmax", metavar="F", help="upper force bounds: one number or f1,f2,f3,f4 [N, N m]")
    p.add_argument("--method", default="pinv", help="split of peak-force (default pinv)")
    p.add_argument("--samples", type=int, metavar="N", help="N Latin-hypercube designs instead of the full grid")
    p.add_argument("--seed", type=int, default=0, help="seed of the Latin hypercube (default 0)")
    p.add_argument("--duration", type=float, default=5.0, metavar="S",
                   help="duration of each task segment's motion for peak-force [s] (default 5)")
    p.add_argument("--rate", type=float, default=1000.0, metavar="HZ",
                   help="samples per second of the motions (default 1000)")
    p.add_argument("--topp-grid", type=int, metavar="K", help="gridpoints of time-optimal (default 1000)")
    p.add_argument("--dme-grid", type=int, default=21, metavar="N", help="points per axis of the dme maps "
                   "(default 21)")
    p.add_argument("--params", metavar="FILE", help="the parameters not varied (TOML; default the paper's); "
                   "inertias it leaves out follow the varied masses and lengths")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on this Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--workers", type=int, metavar="N", help="worker processes of the local Dask cluster "
                   "(default: the CPU count)")
    p.add_argument("--serial", action="store_true", help="run in this process, without Dask")
    p.add_argument("--out", type=output_path, default="sweep.csv", metavar="FILE",
                   help="CSV output (default sweep.csv)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--plot", type=output_path, default="sweep.png", metavar="FILE",
                   help="figure output (default sweep.png)")
    g.add_argument("--no-plot", action="store_true", help="do not draw the figure")
    p.add_argument("--resume", action="store_true",
                   help="continue --out: skip the designs already there (the file's record of task, metrics, "
                   "method and bounds, rate, grids, parameters and version must match)")
    p.set_defaults(func=run)


def quantity(text: str, unit: str, name: str) -> float:
    """A value of a parameter key with an optional unit: lengths mm/cm/m, masses g/kg, others SI."""
    if unit == "m":
        return parse_quantity(text, "m", name)
    t = text.strip().lower()
    if unit == "kg":
        for suffix in ("kg", "g"):
            if t.endswith(suffix):
                return parse_quantity(t[: -len(suffix)], "m", name) * _MASS[suffix]
    try:
        return float(t)
    except ValueError:
        raise InputError(f"{name}: cannot read {text!r} as a number in {unit or 'SI units'}") from None


def _pose(text: str, mode: Mode) -> tuple[float, ...]:
    return parse_pose(text, mode)


def _bounds(text: str | None, name: str) -> tuple[float, ...] | None:
    if text is None:
        return None
    vals = parse_floats(text, 4, name, allow_single=True, allow_inf=True)
    return vals


def _check(args: argparse.Namespace) -> str | None:
    """Check the options before any work; the figure format (None without a figure)."""
    from ..io.targets import check_output_paths, is_stdout

    check_duration(args.duration)
    check_rate(args.rate)
    if is_stdout(args.out):
        raise InputError("--out: the sweep table is appended to a file in chunks (for Ctrl-C and --resume); "
                         "name a file, not standard output")
    fmt = None
    outputs = [("--out", args.out)]
    if not args.no_plot:
        from ..plotting.backend import checked_figure_format  # matplotlib only when a figure is drawn

        fmt = checked_figure_format(args.plot)
        outputs.append(("--plot", args.plot))
    check_output_paths(outputs)
    if args.serial and (args.scheduler or args.workers):
        raise InputError("--serial runs in this process; leave out --scheduler and --workers")
    if args.scheduler and args.workers:
        raise InputError("--workers starts a local cluster; with --scheduler the cluster's workers are used")
    return fmt


def _base(args: argparse.Namespace) -> dict[str, Any] | None:
    """The keys of --params (those left out are derived again per design), or None."""
    from ..description.parameters import Parameters, read_parameter_table

    if args.params is None:
        return None
    table = read_parameter_table(args.params)  # read once: a regular file or -, size-capped
    Parameters.from_dict(table, source=args.params)  # a bad file fails here, naming the key
    return table


def _run(args: argparse.Namespace, base: dict[str, Any] | None, workers: int | None) -> SweepRun:
    from ..distribution.force_split import ForceSplit
    from ..sweep.run import Execution, SweepOptions, run_sweep

    split = ForceSplit(args.method, fmin=_bounds(args.fmin, "--fmin"), fmax=_bounds(args.fmax, "--fmax"))
    options = SweepOptions(base=base, rate=args.rate, duration=args.duration, topp_grid=args.topp_grid,
                           dme_grid=args.dme_grid, samples=args.samples, seed=args.seed)
    return run_sweep(args.vary, metrics=args.metrics, task=args.task, split=split, options=options,
                     execution=Execution(workers=workers, scheduler=args.scheduler), out=args.out,
                     resume=args.resume, progress=True, quantity=quantity, pose=_pose)


def run(args: argparse.Namespace) -> int:
    from ..io.atomic import atomic_path
    from ..sweep.summary import summary_lines

    fmt = _check(args)
    if args.resume and not os.path.exists(args.out):
        print(f"rpm-casadi sweep: {args.out} does not exist yet; starting it", file=sys.stderr)
    base = _base(args)
    workers = None
    if not args.serial and not args.scheduler:
        workers = args.workers or os.cpu_count() or 1
    run_ = _run(args, base, workers)  # its notes (e.g. no dask) are logged, shown on stderr
    varied = [ax.name for ax in run_.axes]
    columns = run_.header[len(varied):-1]
    wrote = [args.out]
    if fmt is not None and len(run_.table):
        from ..plotting.sweep import render_sweep

        with atomic_path(args.plot) as tmp:
            render_sweep(run_.table, varied, columns, tmp, fmt)
        wrote.append(args.plot)
    print(f"sweep over {', '.join(varied)} on {run_.executor}: {run_.evaluated} designs evaluated"
          + (f", {run_.skipped} already in {args.out}" if run_.skipped else ""))
    for line in summary_lines(run_.table, varied, run_.metric_names):
        print(line)
    print("wrote " + ", ".join(wrote))
    return EXIT_OK
