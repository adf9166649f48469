"""``rpm-casadi params``: print the default (or a loaded) parameter set as TOML."""

from __future__ import annotations

import argparse
import sys

from .outputs import load_params


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("params", help="print the mechanism parameters as TOML",
                       description="Print the mechanism parameters as a TOML file that "
                       "--params FILE loads back unchanged.")
    p.add_argument("--params", metavar="FILE", help="print this file's parameters (with defaults filled in)")
    p.add_argument("--drives", action="store_true",
                   help="print a complete, commented example drives file (TOML; example values, not the paper's "
                   "hardware) instead")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if getattr(args, "drives", False):
        from ..drives import EXAMPLE_DRIVES_TOML

        sys.stdout.write(EXAMPLE_DRIVES_TOML)
        return 0
    sys.stdout.write(load_params(args).to_toml())
    return 0
