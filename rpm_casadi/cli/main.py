"""``rpm-casadi``: the command line. One module per subcommand, registered here.

Exit status: 0 success, 1 a model or solver error (pose out of reach,
singularity, solver failure), 2 bad usage or input, 3 an infeasible force
distribution (the output is still written).
"""

from __future__ import annotations

import argparse
import sys

from ..errors import InputError, RpmError
from . import params_cmd, solve_cmd, verify_cmd

__all__ = ["main", "build_parser", "EXIT_OK", "EXIT_ERROR", "EXIT_USAGE", "EXIT_INFEASIBLE"]

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_INFEASIBLE = 0, 1, 2, 3

#: Subcommand modules; each has ``register(subparsers)`` setting ``func(args) -> int``.
COMMANDS = [solve_cmd, params_cmd, verify_cmd]


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr, exit status 2."""

    def error(self, message: str):  # noqa: D102
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="rpm-casadi", description="Dynamics and actuator-force distribution "
                     "of the 2PRU-PUU reconfigurable parallel mechanism.")
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"rpm-casadi {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for cmd in COMMANDS:
        cmd.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except InputError as exc:
        print(f"rpm-casadi {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except RpmError as exc:
        print(f"rpm-casadi {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_ERROR
    except OSError as exc:
        print(f"rpm-casadi {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
