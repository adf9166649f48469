"""``rpm-casadi dme``: dynamic manipulability maps (the paper's Figs. 4 and 5)."""

from __future__ import annotations

import argparse
import time

from .exit_codes import EXIT_OK
from .limits import BYTES_PER_CELL, check_memory
from .map_options import add_map_options, map_requests
from .outputs import add_output_options, check_outputs, load_params, write_outputs


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "dme", help="map the dynamic manipulability indices over the workspace",
        description="Map the rotational and translational dynamic manipulability indices "
        "(Eqs. 42, 43) over a grid at fixed z: 1R2T over (theta, x), 2R1T over (theta, phi). "
        "Writes a CSV (SI units; NaN where masked) and a figure, and prints the best and worst "
        "index per map, the share of the grid within reach and a test of the paper's claim that "
        "isotropy is better for theta in (-10, 10) deg. Values take units (mm, m, deg, rad; bare "
        "numbers are SI).")
    add_map_options(p)
    add_output_options(p, csv="dme.csv", plot="dme.png")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..analysis.maps import dme_map
    from ..analysis.summary import summary_text
    from ..io.dme_csv import dme_csv_text

    requests = map_requests(args)
    fmt = check_outputs(args)
    check_memory(sum(g.shape[0] * g.shape[1] for _, g in requests), BYTES_PER_CELL, "cells", "lower --grid")
    params = load_params(args)
    t0 = time.perf_counter()
    maps = [dme_map(mode, params=params, grid=g, progress=True) for mode, g in requests]
    elapsed = time.perf_counter() - t0
    def figure(tmp: str, f: str) -> None:
        from ..plotting.dme import render_dme  # matplotlib only when a figure is drawn

        render_dme(maps, tmp, fmt=f)

    wrote = write_outputs(args, lambda: dme_csv_text(maps), figure, fmt)

    n = sum(m.counts()["total"] for m in maps)
    print(f"dynamic manipulability maps: {n} poses in {elapsed * 1e3:.1f} ms (building the CasADi graphs included)")
    print(summary_text(maps))
    print(wrote)
    return EXIT_OK
