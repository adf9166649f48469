"""``rpm-casadi identify``: fit the masses and inertias to measured forces (docs/identification.md)."""

from __future__ import annotations

import argparse
import functools
import os
from typing import TYPE_CHECKING

from ..errors import InputError
from .checks import operation_mode, output_path
from .outputs import load_params

if TYPE_CHECKING:
    from ..identification import Identification

__all__ = ["drives_out_path", "fitted_toml", "register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "identify", help="fit masses and inertias to measured forces",
        description="Fit the body masses and inertias to measured motions: CSV files in the format of "
        "`rpm-casadi solve` (t, the mode's pose columns, rate columns optional, measured f1..f4; SI). "
        "Prints the identifiable combinations with their standard deviations, those the data cannot "
        "identify, and the residual RMS per actuator against the noise estimated from the data. "
        "Writes a parameter file that --params loads back.")
    p.add_argument("data", nargs="+", metavar="DATA.csv", help="measured motions (one mode)")
    p.add_argument("--mode", help="1R2T or 2R1T (any case); default the mode the first file names (its pose "
                   "columns or its mode column)")
    p.add_argument("--params", metavar="FILE",
                   help="prior parameters: geometry, g, and the values of what the data cannot identify")
    p.add_argument("--out", type=output_path, required=True, metavar="FILE", help="fitted parameters (TOML)")
    p.add_argument("--plot", type=output_path, metavar="FILE", help="figure of measured and fitted forces")
    p.add_argument("--validate", metavar="FILE", action="append", default=[],
                   help="held-out motion: report the fitted model's residuals on it (repeatable)")
    p.add_argument("--drives", metavar="FILE",
                   help="drives file (docs/drives.md): the data may give motor torques tm1..tm4 or currents "
                   "i1..i4 instead of f1..f4; fits the friction (and from torques the rotor inertias) and "
                   "writes a fitted drives file (--drives-out)")
    p.add_argument("--drives-out", type=output_path, metavar="FILE",
                   help="the fitted drives file (with --drives; default: --out's name with -drives before its "
                   "extension); loads back with --drives")
    p.add_argument("--fit", choices=("all", "drives"), default="all",
                   help="all (default): masses, inertias and the drive terms; drives: from motor torques, only the "
                   "rotor inertias and friction, the masses and inertias held at --params (a rotor's reflected "
                   "inertia moves like its slider's mass: the data give only their sum)")
    p.add_argument("--friction", action="store_true",
                   help="also fit viscous and Coulomb friction at each actuator (joint side; reported in the "
                   "summary and the file's comment block, which --params does not read)")
    p.set_defaults(func=run)


def fitted_toml(result: Identification, sources: list[str]) -> str:
    """The fitted parameters as TOML, preceded by a comment block with the fit quality."""
    head = ["# Fitted by `rpm-casadi identify` from " + ", ".join(sources) + "."]
    head += ["# " + line for line in result.summary().splitlines()]
    return "\n".join(head) + "\n\n" + result.params.to_toml()


def drives_out_path(out: str) -> str:
    """The default fitted drives file next to ``out``: ``fitted.toml`` -> ``fitted-drives.toml``."""
    root, ext = os.path.splitext(out)
    return f"{root}-drives{ext or '.toml'}"


def run(args: argparse.Namespace) -> int:
    from ..drives import load_drives
    from ..identification import identify, read_measurement
    from ..io.atomic import atomic_write_files, write_text
    from ..io.targets import check_output_paths

    asked = operation_mode(args.mode).name if args.mode is not None else None
    if args.drives_out and not args.drives:
        raise InputError("--drives-out needs --drives FILE (the drives to fit)")
    if args.fit == "drives" and not args.drives:
        raise InputError("--fit drives needs --drives FILE and measured motor torques")
    drives_out = (args.drives_out or drives_out_path(args.out)) if args.drives else None
    fmt = None
    if args.plot:
        from ..plotting.backend import checked_figure_format  # matplotlib only when a figure is drawn

        fmt = checked_figure_format(args.plot)
    outputs = [("--out", args.out)] + ([("--plot", args.plot)] if args.plot else [])
    if drives_out:
        outputs.append(("--drives-out", drives_out))
    check_output_paths(outputs)
    for f in [*args.data, *args.validate, *([args.drives] if args.drives else [])]:
        if f in (args.out, args.plot, drives_out):
            raise InputError(f"{f} is both an input and an output")
    prior = load_params(args)
    drives = load_drives(args.drives) if args.drives else None
    data = [read_measurement(args.data[0], mode=asked, drives=drives, params=prior)]
    mode = data[0].mode  # given, or the first file's: the others must be in it
    data += [read_measurement(f, mode=mode.name, drives=drives, params=prior) for f in args.data[1:]]
    held = [read_measurement(f, mode=mode.name, drives=drives, params=prior) for f in args.validate]
    result = identify(mode.name, data, params=prior, validate=held or None, friction=args.friction, drives=drives,
                      fit=args.fit)
    items = [(args.out, lambda tmp: write_text(tmp, fitted_toml(result, list(args.data))))]
    if drives_out:
        items.append((drives_out, lambda tmp: write_text(tmp, result.drives_toml(list(args.data)))))
    if args.plot:
        from ..plotting.identification import render_fit

        preds = result.predictions(data + held)
        items.append((args.plot, functools.partial(render_fit, preds, fmt=fmt or "png")))
    atomic_write_files(items)
    print(result.summary())
    print("wrote " + ", ".join(p for _, p in outputs))
    return 0
