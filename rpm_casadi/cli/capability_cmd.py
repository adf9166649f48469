"""``rpm-casadi capability``: where the static load is within the force bounds, and the accelerations available."""

from __future__ import annotations

import argparse
import time
from typing import TYPE_CHECKING

from ..errors import InputError
from .exit_codes import EXIT_OK
from .limits import BYTES_PER_CAPABILITY_CELL, check_memory
from .map_options import add_map_options, map_requests
from .outputs import add_output_options, check_outputs, load_params, write_outputs
from .units import parse_floats, parse_quantity

if TYPE_CHECKING:
    from ..distribution.force_split import ForceSplit


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "capability", help="map the force capability (wrench-feasible region, accelerations from rest)",
        description="Map the force capability at rest over a grid at fixed z (the grids of `rpm-casadi dme`): "
        "whether the static load lies within the feasible generalised forces {J^T F : fmin <= F <= fmax}, "
        "its signed distance to their boundary (margin), the largest acceleration available in every "
        "direction from rest (accel_iso) and along each coordinate. Writes a CSV (SI units; NaN where out "
        "of reach) and a figure, and prints the feasible share and the extremes. Values take units (mm, m, "
        "deg, rad, kg, g; bare numbers are SI).")
    add_map_options(p)
    p.add_argument("--fmin", required=True, metavar="V",
                   help="lower force bound: one number or four (N for f1-f3, N m for f4); finite")
    p.add_argument("--fmax", required=True, metavar="V",
                   help="upper force bound: one number or four (N for f1-f3, N m for f4); finite")
    p.add_argument("--payload", default="0", metavar="KG", help="point mass at the platform centre (default 0)")
    p.add_argument("--length", default="1m", metavar="L",
                   help="characteristic length of the norm of margin and accel_iso: moments count as force "
                   "/ L, angular accelerations as L x acceleration (default 1m: the plain Euclidean norm)")
    add_output_options(p, csv="capability.csv", plot="capability.png")
    p.set_defaults(func=run)


def _split(args: argparse.Namespace) -> ForceSplit:
    """The bounds of --fmin/--fmax as a ForceSplit (bounds beyond ForceSplit.INFINITE are infinite: refused)."""
    from ..distribution.force_split import ForceSplit

    split = ForceSplit(fmin=parse_floats(args.fmin, 4, "--fmin", allow_single=True, allow_inf=True),
                       fmax=parse_floats(args.fmax, 4, "--fmax", allow_single=True, allow_inf=True))
    if not split.finite:
        raise InputError(f"--fmin and --fmax must be finite on every actuator (the capability measures the distance "
                         f"to the boundary of the feasible forces; bounds beyond {ForceSplit.INFINITE:g} count as "
                         f"infinite), got fmin = {args.fmin}, fmax = {args.fmax}")
    return split


def run(args: argparse.Namespace) -> int:
    from ..force_capability.maps import capability_map
    from ..force_capability.pose import check_length
    from ..force_capability.summary import capability_summary
    from ..io.capability_csv import capability_csv_text

    requests = map_requests(args)
    split = _split(args)
    payload = parse_quantity(args.payload, "kg", "--payload")
    if not payload >= 0:
        raise InputError(f"--payload must be a mass >= 0, got {args.payload!r}")
    length = parse_quantity(args.length, "m", "--length")
    try:
        check_length(length)
    except InputError as exc:
        raise InputError(f"--length: {exc}") from None
    fmt = check_outputs(args)
    check_memory(sum(g.shape[0] * g.shape[1] for _, g in requests), BYTES_PER_CAPABILITY_CELL, "cells", "lower --grid")
    params = load_params(args)
    t0 = time.perf_counter()
    maps = [capability_map(mode, split=split, grid=g, payload=payload, length=length, params=params, progress=True)
            for mode, g in requests]
    elapsed = time.perf_counter() - t0
    def figure(tmp: str, f: str) -> None:
        from ..plotting.capability import render_capability  # matplotlib only when a figure is drawn

        render_capability(maps, tmp, fmt=f)

    wrote = write_outputs(args, lambda: capability_csv_text(maps), figure, fmt)
    n = sum(m.counts()["total"] for m in maps)
    print(f"force capability maps: {n} poses in {elapsed * 1e3:.1f} ms (building the CasADi graphs included)")
    print(capability_summary(maps))
    print(wrote)
    return EXIT_OK
