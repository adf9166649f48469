"""Options and output shared by the subcommands that write a CSV and a figure.

Every output path is checked before any work (:func:`check_outputs`): the figure
format, a folder that exists and can be written, and no file named by two options.
``--out -`` (or ``/dev/stdout``) writes the CSV to standard output; the command's
report then goes to standard error (see :func:`rpm_casadi.cli.main.main`).

Light to import (the parsers use :func:`add_motion_options` and :func:`add_output_options`):
the modules that read parameters and write files are imported by the functions that use them.
"""

from __future__ import annotations

import argparse
import functools
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from ..errors import InputError
from .checks import output_path
from .names import PAPER_DURATION

if TYPE_CHECKING:
    from ..description.parameters import Parameters

__all__ = ["add_motion_options", "add_output_options", "check_outputs", "load_params", "plot_format",
           "write_outputs"]


def add_motion_options(p: argparse.ArgumentParser, *, rate_help: str = "samples per second (default 1000)") -> None:
    """``--mode``, ``--duration S`` and ``--rate HZ``: which paper motion, how long, how finely sampled."""
    p.add_argument("--mode", help="1R2T or 2R1T (any case); omitted: the paper scenario")
    p.add_argument("--duration", type=float, default=PAPER_DURATION, metavar="S",
                   help="duration td of each motion [s] (default 5)")
    p.add_argument("--rate", type=float, default=1000.0, metavar="HZ", help=rate_help)


def add_output_options(p: argparse.ArgumentParser, *, csv: str, plot: str) -> None:
    """``--params FILE``, ``--out FILE`` (default ``csv``), ``--plot FILE`` (default ``plot``) / ``--no-plot``."""
    p.add_argument("--params", metavar="FILE", help="mechanism parameters (TOML, see `rpm-casadi params`)")
    p.add_argument("--out", type=output_path, metavar="FILE",
                   help=f"CSV output (default {csv}; - for standard output)")
    p.set_defaults(out_default=csv)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--plot", type=output_path, default=plot, metavar="FILE", help=f"figure output (default {plot})")
    g.add_argument("--no-plot", action="store_true", help="do not draw the figure")


def load_params(args: argparse.Namespace) -> Parameters:
    """The parameters named by ``--params``, or the defaults."""
    from ..description.parameters import DEFAULT_PARAMETERS, load_parameters

    return DEFAULT_PARAMETERS if args.params is None else load_parameters(args.params)


def plot_format(args: argparse.Namespace) -> str | None:
    """The figure format of ``--plot`` (checked, so a bad one fails before any work), None with ``--no-plot``."""
    if args.no_plot:
        return None
    from ..plotting.backend import checked_figure_format  # imports no matplotlib

    return checked_figure_format(args.plot)


def check_outputs(args: argparse.Namespace, *, csv: bool = True, plot: bool = True,
                  derived: Sequence[Callable[[str], str]] = ()) -> str | None:
    """Check ``--out`` (if ``csv``) and ``--plot`` (if ``plot`` and not ``--no-plot``) before any work.

    ``derived``: functions of the ``--plot`` path giving the further figures drawn with
    it (e.g. ``forces.png`` -> ``forces-phase.png``); their paths are checked too.
    Fills in ``args.out`` with the command's default when it was not given. Returns
    the figure format (None when no figure is drawn). Raises
    :class:`~rpm_casadi.errors.InputError` for an unknown figure format, a folder
    that does not exist or cannot be written, or two options naming the same file.
    """
    from ..io.targets import check_output_paths, is_stdout

    outputs = []
    if csv:
        if getattr(args, "out", None) is None:
            args.out = args.out_default
        outputs.append(("--out", args.out))
    fmt = None
    if plot and not getattr(args, "no_plot", False):
        fmt = plot_format(args)
        outputs.append(("--plot", args.plot))
        for name in derived:
            if is_stdout(args.plot):
                raise InputError("--plot -: this run draws two figures, which cannot both go to standard output; "
                                 "name a file")
            outputs.append((f"--plot (derived {name(args.plot)})", name(args.plot)))
    check_output_paths(outputs)
    return fmt


def _draw(render: Callable[[str, str], object], tmp: str, fmt: str) -> None:
    render(tmp, fmt)


def write_outputs(args: argparse.Namespace, csv_text: Callable[[], str], render: Callable[[str, str], object],
                  fmt: str | None, more: Sequence[tuple[str, Callable[[str, str], object]]] = ()) -> str:
    """Write ``csv_text()`` to ``--out`` and ``render(path, fmt)`` to ``--plot``: all whole, or none.

    ``more``: further figures drawn with ``--plot``, pairs ``(path, render)``; each is
    called as ``render(tmp_path, fmt)``. Returns the ``wrote ...`` line for the summary.
    """
    from ..io.atomic import atomic_write_files, write_text
    from ..io.targets import is_stdout

    items: list[tuple[str, Callable[[str], None]]] = [(args.out, lambda tmp: write_text(tmp, csv_text()))]
    figures = [] if fmt is None else [(args.plot, render), *more]
    for path, draw in figures:
        assert fmt is not None
        items.append((path, functools.partial(_draw, draw, fmt=fmt)))
    atomic_write_files(items)
    names = ["standard output" if is_stdout(p) else p for p in [args.out] + [p for p, _ in figures]]
    return "wrote " + ", ".join(names)
