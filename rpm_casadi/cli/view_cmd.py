"""``rpm-casadi view``: a 3-D picture of the mechanism at one pose, the actuator forces optional."""

from __future__ import annotations

import argparse
import math

from ..errors import InputError, WorkspaceError
from .checks import operation_mode
from .outputs import load_params
from .units import bare_length_hint, parse_pose

__all__ = ["register", "run", "parse_views", "VIEW_NAMES"]

#: The keys of :data:`rpm_casadi.visualization.VIEWS`, spelled out here so that registering the
#: options imports no matplotlib (tests/test_cli_startup.py checks that the two agree).
VIEW_NAMES = ("iso", "front", "side", "top")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view", help="draw the mechanism at a pose (3-D, two or four views)",
        description="Draw the mechanism at a pose in 3-D: the base and its slider rails, the sliders, the links "
        "(each limb coloured and numbered), the rotary input of limb 3, the platform and the frames, in two or "
        "four views (isometric, front, side, top). With --forces, the actuator forces as labelled arrows: at rest, "
        "or for the velocity --qd and acceleration --qdd. Poses take units: theta=10deg,x=-30mm,z=250mm (bare "
        "numbers are m and rad).")
    p.add_argument("--mode", required=True, help="1R2T or 2R1T (any case)")
    p.add_argument("--pose", metavar="POSE",
                   help="the pose, e.g. theta=10deg,x=-30mm,z=250mm (1R2T) or theta=5deg,phi=5deg,z=240mm (2R1T); "
                        "default the paper motion's pose away from the switch configuration (1R2T: its start, "
                        "2R1T: its end)")
    p.add_argument("--forces", action="store_true", help="draw the actuator forces (default split) as arrows")
    p.add_argument("--qd", metavar="RATES", help="with --forces: the velocity, e.g. "
                   "theta=10deg/s,x=5mm/s,z=0 (SI: rad/s, m/s; the /s may be left out; default 0)")
    p.add_argument("--qdd", metavar="RATES", help="with --forces: the acceleration, e.g. "
                   "theta=50deg/s^2,x=0,z=0 (SI: rad/s^2, m/s^2; the /s^2 may be left out; default 0)")
    p.add_argument("--views", default="4", metavar="V",
                   help=f"2, 4, or view names separated by commas ({', '.join(VIEW_NAMES)}); default 4")
    p.add_argument("--params", metavar="FILE", help="mechanism parameters (TOML, see `rpm-casadi params`)")
    p.add_argument("--out", default="pose.png", metavar="FILE",
                   help="figure output (png, pdf, svg, ...; default pose.png; - for standard output)")
    p.add_argument("--dpi", type=int, default=120, help="resolution of a raster figure (default 120)")
    p.set_defaults(func=run)


def parse_views(text: str) -> tuple[str, ...]:
    """``--views``: ``1``, ``2``, ``4`` or names such as ``iso,top``."""
    from ..visualization import view_names

    text = text.strip()
    if text.isdigit():
        return view_names(int(text))
    return view_names([v for v in text.split(",") if v.strip()])


def run(args: argparse.Namespace) -> int:
    from ..io.targets import check_output_paths, is_stdout
    from ..plotting.backend import checked_figure_format
    from ..trajectories import PAPER_POSES
    from ..visualization import write_pose

    mode = operation_mode(args.mode)
    fmt = checked_figure_format(args.out, "--out")
    check_output_paths([("--out", args.out)])
    if not (10 <= args.dpi <= 600):
        raise InputError(f"--dpi must be in [10, 600], got {args.dpi}")
    views = parse_views(args.views)
    params = load_params(args)
    q = parse_pose(args.pose, mode) if args.pose else PAPER_POSES[mode.name][0 if mode.name == "1R2T" else 1]
    if (args.qd or args.qdd) and not args.forces:
        raise InputError("--qd and --qdd go with --forces")
    qd = parse_pose(args.qd, mode, per="/s") if args.qd else None
    qdd = parse_pose(args.qdd, mode, per="/s^2") if args.qdd else None
    try:
        write_pose(mode, q, args.out, forces=True if args.forces else None, qd=qd, qdd=qdd, views=views,
                   params=params, dpi=args.dpi)
    except WorkspaceError as exc:
        hint = bare_length_hint(args.pose)
        if hint is None:
            raise
        raise WorkspaceError(f"{exc}; {hint}", limb=exc.limb, shortfall=exc.shortfall, index=exc.index,
                             limit=exc.limit, value=exc.value, bound=exc.bound) from None
    where = "standard output" if is_stdout(args.out) else args.out
    pose = ", ".join(f"{c}={math.degrees(v) if c in ('theta', 'phi') else v * 1e3:.4g}"
                     f"{'deg' if c in ('theta', 'phi') else 'mm'}" for c, v in zip(mode.coordinates, q, strict=True))
    print(f"{mode.name} pose {pose}: wrote {where} ({fmt}, {len(views)} views)")
    return 0
