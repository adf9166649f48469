"""``rpm-casadi animate``: a motion CSV as a GIF or MP4; ``--animate FILE``, its shortcut in ``solve``, ``optimize``."""

from __future__ import annotations

import argparse
import time

from ..errors import InputError
from .outputs import load_params
from .view_cmd import VIEW_NAMES, parse_views

__all__ = ["register", "run", "add_animate_option", "animate_output"]

_DEFAULT_FPS = 20.0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "animate", help="animate a motion CSV (GIF or MP4)",
        description="Animate a motion CSV as the toolkit writes it (solve, solve --time-optimal, optimize): the "
        "mechanism moving in 3-D, both modes and the switch, the time, phase and mode in the title, and under it "
        "the time line of the forces with a moving cursor. GIF through Pillow; MP4 needs the video extra "
        "(pip install \"rpm-casadi[video]\").")
    p.add_argument("motion", metavar="MOTION.csv", help="the motion: a CSV with t, mode, theta, phi, x, z (and "
                                                        "f1..f4), e.g. forces.csv of `rpm-casadi solve`")
    p.add_argument("--out", default="motion.gif", metavar="FILE", help="output, .gif or .mp4 (default motion.gif)")
    _add_video_options(p)
    p.add_argument("--params", metavar="FILE", help="mechanism parameters (TOML, see `rpm-casadi params`)")
    p.add_argument("--progress", action="store_true", help="show a progress bar while frames render (on a terminal)")
    p.set_defaults(func=run)


def _add_video_options(p: argparse._ActionsContainer, prefix: str = "") -> None:
    p.add_argument(f"--{prefix}fps", type=float, default=_DEFAULT_FPS, metavar="N",
                   help=f"frames per second (default {_DEFAULT_FPS:g})")
    p.add_argument(f"--{prefix}speed", type=float, default=1.0, metavar="X",
                   help="motion seconds per video second (default 1: real time; 0.5 slows down)")
    p.add_argument(f"--{prefix}forces", action="store_true", help="draw the forces as arrows on the mechanism")
    p.add_argument(f"--{prefix}views", default="1", metavar="V",
                   help=f"1 or 2 (iso; iso and front) or one or two of {', '.join(VIEW_NAMES)} (default 1)")
    p.add_argument(f"--{prefix}dpi", type=int, default=80, metavar="DPI", help="pixels per inch (default 80)")


def _write(args: argparse.Namespace, motion: str, out: str, prefix: str = "") -> str:
    """Render ``motion`` into ``out`` with the options (named ``prefix...``) of ``args``; the report line."""
    from ..visualization import animate

    opt = {k: getattr(args, f"{prefix}{k}") for k in ("fps", "speed", "forces", "views", "dpi")}
    start = time.perf_counter()
    n = animate(motion, out, params=load_params(args), fps=opt["fps"], speed=opt["speed"], forces=opt["forces"],
                views=parse_views(opt["views"]), dpi=opt["dpi"], progress=getattr(args, "progress", False))
    elapsed = time.perf_counter() - start
    return f"wrote {out}: {n} frames at {opt['fps']:g} fps ({elapsed:.1f} s to render)"


def run(args: argparse.Namespace) -> int:
    from ..io.targets import check_output_paths
    from ..visualization import check_video_format

    check_video_format(args.out, "--out")
    check_output_paths([("--out", args.out)])
    parse_views(args.views)
    print(_write(args, args.motion, args.out))
    return 0


def add_animate_option(p: argparse.ArgumentParser) -> None:
    """``--animate FILE`` (and ``--animate-fps``, ...): after the command wrote its CSV, animate it."""
    g = p.add_argument_group("animation (--animate)")
    g.add_argument("--animate", metavar="FILE", type=_animation_path,
                   help="also animate the motion into FILE (.gif or .mp4), as `rpm-casadi animate` does with the "
                        "CSV written")
    _add_video_options(g, "animate-")


def _animation_path(text: str) -> str:
    """``--animate FILE``: a .gif or .mp4 path, checked when the options are read (before any work)."""
    from ..visualization import check_video_format  # only when --animate is given

    try:
        check_video_format(text, "--animate")
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def animate_output(args: argparse.Namespace) -> None:
    """With ``--animate FILE``: animate the CSV the command wrote to ``--out``; prints the report line."""
    out = getattr(args, "animate", None)
    if not out:
        return
    from ..io.targets import is_stdout

    if is_stdout(args.out):
        raise InputError("--animate reads the CSV back from --out: name a file, not standard output")
    print(_write(args, args.out, out, "animate_"))
