"""Options shared by the commands that draw maps over the workspace grid (``dme``, ``capability``).

``--mode`` / ``--both``, ``--z``, ``--grid``, ``--theta-range``, ``--x-range``,
``--phi-range``: the same defaults, parsing and checks for every map command.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ..errors import InputError
from .checks import operation_mode
from .names import DEFAULT_MAP_GRID as DEFAULT_GRID
from .names import MAX_MAP_GRID as MAX_GRID
from .names import OPERATION_MODES
from .units import parse_quantity, parse_range

if TYPE_CHECKING:
    from ..analysis.maps import Grid

__all__ = ["add_map_options", "map_requests", "parse_grid"]


def add_map_options(p: argparse.ArgumentParser) -> None:
    """Add ``--mode``/``--both``, ``--z``, ``--grid`` and the three range options to parser ``p``."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--mode", help="1R2T or 2R1T (any case); omitted: both modes")
    g.add_argument("--both", action="store_true", help="both modes, four panels (the default)")
    p.add_argument("--z", default="230mm", metavar="Z", help="height of the platform origin (default 230mm)")
    p.add_argument("--grid", default=str(DEFAULT_GRID), metavar="N",
                   help=f"points per axis, N x N (2 to {MAX_GRID}; default {DEFAULT_GRID})")
    p.add_argument("--theta-range", metavar="A,B", help="theta range (default -15deg,15deg)")
    p.add_argument("--x-range", metavar="A,B", help="x range of the 1R2T map (default -50mm,50mm)")
    p.add_argument("--phi-range", metavar="A,B", help="phi range of the 2R1T map (default -15deg,15deg)")


def parse_grid(text: str) -> int:
    """``--grid N``: a whole number of points per axis, 2 to MAX_GRID."""
    try:
        n = int(text)
    except ValueError:
        raise InputError(f"--grid: expected a whole number of points per axis, got {text!r}") from None
    if not 2 <= n <= MAX_GRID:
        raise InputError(f"--grid must be from 2 to {MAX_GRID} points per axis, got {n}")
    return n


def map_requests(args: argparse.Namespace) -> list[tuple[str, Grid]]:
    """The maps the options ask for: (mode name, its :class:`~rpm_casadi.analysis.Grid`), checked."""
    from ..analysis.maps import Grid, map_grid

    if args.mode is not None:
        modes = [operation_mode(args.mode).name]
    else:
        modes = list(OPERATION_MODES)
    for opt, owner in (("x_range", "1R2T"), ("phi_range", "2R1T")):
        if getattr(args, opt) is not None and owner not in modes:
            flag = "--" + opt.replace("_", "-")
            raise InputError(f"{flag} applies to the {owner} map, not to --mode {modes[0]}")
    z = parse_quantity(args.z, "m", "--z")
    grid = parse_grid(args.grid)
    theta = parse_range(args.theta_range, "rad", "--theta-range") if args.theta_range else None
    second = {"1R2T": parse_range(args.x_range, "m", "--x-range") if args.x_range else None,
              "2R1T": parse_range(args.phi_range, "rad", "--phi-range") if args.phi_range else None}
    flags = {"1R2T": "--x-range", "2R1T": "--phi-range"}
    out = []
    for m in modes:
        try:
            g = Grid(z=z, size=grid, theta_range=theta, second_range=second[m])
            map_grid(m, g.replace(size=2))  # the second range's bounds need the mode
        except InputError as exc:
            text = str(exc)
            for name, flag in (("theta", "--theta-range"), ("x", flags["1R2T"]), ("phi", flags["2R1T"]),
                               ("z", "--z")):
                if text.startswith(f"{name} "):
                    text = f"{flag}: {text}"
                    break
            raise InputError(text) from None
        out.append((m, g))
    return out
