"""``rpm-casadi``: the command line. One module per subcommand, registered here.

Only the module of the command that runs is imported (``rpm-casadi --help`` and a mistyped
command import none): :data:`COMMANDS` holds each command's name, module and one-line help,
and the other commands are registered by name and help line alone.

Exit status: see :mod:`.exit_codes`.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import logging
import os
import re
import signal
import sys
from collections.abc import Iterable, Iterator
from types import FrameType, ModuleType
from typing import NoReturn

from .._version import __version__
from ..errors import InputError, RpmError, WorkspaceError
from ..logs import LOGGER
from .exit_codes import (
    EXIT_BROKEN_PIPE,
    EXIT_ERROR,
    EXIT_INFEASIBLE,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_TERMINATED,
    EXIT_USAGE,
)
from .units import bare_length_hint

__all__ = ["main", "build_parser", "EXIT_OK", "EXIT_ERROR", "EXIT_USAGE", "EXIT_INFEASIBLE",
           "EXIT_INTERRUPTED", "EXIT_BROKEN_PIPE", "EXIT_TERMINATED"]

_LOG = logging.getLogger(__name__)

#: Each command's name -> (module in this package, one-line help), in the order ``--help`` lists them.
#: A module has ``register(subparsers)`` adding its parser under that name with that help line and
#: setting ``func(args) -> int``; tests/test_cli_startup.py checks that the two agree.
COMMANDS: dict[str, tuple[str, str]] = {
    "solve": ("solve_cmd", "solve the actuator forces along a motion"),
    "optimize": ("optimize_cmd", "optimal motion between two poses, or through the mode switch (IPOPT)"),
    "dme": ("dme_cmd", "map the dynamic manipulability indices over the workspace"),
    "capability": ("capability_cmd", "map the force capability (wrench-feasible region, accelerations from rest)"),
    "verify": ("verify_cmd", "check the model's forces against independent multibody models"),
    "codegen": ("codegen_cmd", "write the C code of the kinematics, dynamics and force distribution"),
    "params": ("params_cmd", "print the mechanism parameters as TOML"),
    "sweep": ("sweep_cmd", "evaluate designs over a grid of parameter values (locally or on a Dask cluster)"),
    "view": ("view_cmd", "draw the mechanism at a pose (3-D, two or four views)"),
    "animate": ("animate_cmd", "animate a motion CSV (GIF or MP4)"),
    "export": ("export_cmd", "write the mechanism as a MuJoCo (MJCF) or URDF model"),
    "identify": ("identify_cmd", "fit masses and inertias to measured forces"),
    "excite": ("excite_cmd", "an excitation trajectory for identification"),
    "track": ("track_cmd", "simulate a tracking controller following a trajectory on a mismatched plant"),
}


def command_module(name: str) -> ModuleType:
    """The module of command ``name`` (a key of :data:`COMMANDS`), imported on this first use."""
    return importlib.import_module(f"{__package__}.{COMMANDS[name][0]}")


def command_in(argv: list[str]) -> str | None:
    """The command that ``argv`` names, or None (``--help``, ``--version``, no or an unknown command).

    The top-level options take no value, so the first token that is not an option is the command.
    """
    for tok in argv:
        if tok == "--":
            continue
        if not tok.startswith("-"):
            return tok if tok in COMMANDS else None
    return None


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr, exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see --help)\n")


def build_parser(commands: Iterable[str] | None = None) -> argparse.ArgumentParser:
    """The parser of the command line.

    ``commands``: the names whose modules are imported and whose parsers are built in full; the
    others are registered by name and help line only (enough for ``--help`` and for an unknown
    command's error). None: all of them (the tests parse every documented command line so).
    """
    full = set(COMMANDS) if commands is None else set(commands)
    parser = _Parser(prog="rpm-casadi", description="Dynamics and actuator-force distribution "
                     "of the 2PRU-PUU reconfigurable parallel mechanism.")
    parser.add_argument("--version", action="version", version=f"rpm-casadi {__version__}")
    talk = parser.add_mutually_exclusive_group()
    talk.add_argument("-v", "--verbose", action="count", default=0,
                      help="more messages on stderr (-v: also the debugging details)")
    talk.add_argument("-q", "--quiet", action="store_true", help="errors only on stderr (no notes)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, (_, line) in COMMANDS.items():
        if name in full:
            command_module(name).register(sub)
        else:
            sub.add_parser(name, help=line)
    parser.set_defaults(_subparsers=sub.choices)
    return parser


def _parse(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.Namespace:
    """Parse ``argv``; an unknown option is reported by the subcommand's parser (``rpm-casadi solve: ...``)."""
    args, extra = parser.parse_known_args(attach_negative_values(argv))
    if extra:
        args._subparsers[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    del args._subparsers
    return args


class _StderrHandler(logging.StreamHandler):
    """Writes each record to the ``sys.stderr`` of the moment (a test's capture, a redirection)."""

    def __init__(self) -> None:
        super().__init__(sys.stderr)

    @property
    def stream(self) -> object:
        return sys.stderr

    @stream.setter
    def stream(self, value: object) -> None:
        pass


def log_level(verbose: int, quiet: bool) -> int:
    """The level of the package's messages shown on stderr: ``-q`` errors only, default notes, ``-v`` details."""
    if quiet:
        return logging.ERROR
    return logging.DEBUG if verbose else logging.INFO


@contextlib.contextmanager
def stderr_messages(level: int) -> Iterator[None]:
    """Show the package's log records of ``level`` and above on stderr as ``rpm-casadi: <message>`` lines.

    The handler sits on the ``rpm_casadi`` logger for the duration only (``main`` may run many
    times in one process, as the tests do), and the logger's own level is restored after.
    """
    handler = _StderrHandler()
    handler.setFormatter(logging.Formatter("rpm-casadi: %(message)s"))
    handler.setLevel(level)
    previous = LOGGER.level
    LOGGER.addHandler(handler)
    LOGGER.setLevel(level)
    try:
        yield
    finally:
        LOGGER.removeHandler(handler)
        LOGGER.setLevel(previous)


class Terminated(BaseException):
    """Raised in the main thread on SIGTERM, so that clean-up code runs as for Ctrl-C."""


def _raise_terminated(signum: int, frame: FrameType | None) -> NoReturn:
    raise Terminated()


def _quiet_stdout() -> None:
    """Point file descriptor 1 at /dev/null, so the interpreter's last flush meets no broken pipe."""
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


_NEGATIVE_VALUE = re.compile(r"^-(\.?\d|inf\b)", re.IGNORECASE)


def attach_negative_values(argv: list[str]) -> list[str]:
    """Join ``--option -15deg,15deg`` into ``--option=-15deg,15deg``.

    argparse takes a token that starts with ``-`` and is not a plain number for an
    option, so a value such as ``-15deg,15deg`` or ``-0.05,0.05`` after an option would
    be refused; a long option followed by a token that starts like a negative number
    gets it as its value.
    """
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if (tok.startswith("--") and len(tok) > 2 and "=" not in tok and i + 1 < len(argv)
                and _NEGATIVE_VALUE.match(argv[i + 1])):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
        else:
            out.append(tok)
            i += 1
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    With ``--out -`` or ``--plot -`` (or ``/dev/stdout``) that output is written to file
    descriptor 1 and everything the command prints goes to standard error. The package's log
    messages go to standard error (notes by default, errors only with ``-q``, details with ``-v``).
    """
    command = "rpm-casadi"
    previous = None
    with contextlib.suppress(ValueError):  # not in the main thread: leave SIGTERM alone
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        argv = sys.argv[1:] if argv is None else list(argv)
        name = command_in(argv)
        args = _parse(build_parser(() if name is None else (name,)), argv)
        command = f"rpm-casadi {args.command}"
        from ..io.targets import is_stdout  # after parsing: ``--help`` imports no more than the parser needs

        outputs = [getattr(args, "out", None)] + ([] if getattr(args, "no_plot", True) else [args.plot])
        report = sys.stderr if any(is_stdout(p) for p in outputs if p) else sys.stdout
        with stderr_messages(log_level(args.verbose, args.quiet)), contextlib.redirect_stdout(report):
            _LOG.debug("%s: rpm-casadi %s, Python %s, cache folder %s", command, __version__,
                       sys.version.split()[0], os.environ.get("RPM_CASADI_CACHE") or "the default")
            status = _run(args, command)
            sys.stdout.flush()
        return status
    except KeyboardInterrupt:
        print(f"{command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Terminated:
        print(f"{command}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except BrokenPipeError:
        _quiet_stdout()
        return EXIT_BROKEN_PIPE
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _run(args: argparse.Namespace, command: str) -> int:
    """Call the subcommand; the package's errors become one line on stderr and an exit status."""
    try:
        return int(args.func(args))
    except InputError as exc:
        print(f"{command}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except RpmError as exc:
        hint = None
        if isinstance(exc, WorkspaceError):  # z=250 given for 250 mm
            hint = bare_length_hint(getattr(args, "start", None), getattr(args, "end", None))
            if hint is None and (exc.shortfall or 0.0) > 1.0:  # metres short: a file's millimetres read as metres
                hint = "lengths are SI (m): a value such as z = 250 in a file is 250 m; convert the file to metres"
        print(f"{command}: error: {_one_line(exc)}" + ("" if hint is None else f"; {hint}"), file=sys.stderr)
        return EXIT_ERROR
    except BrokenPipeError:
        raise
    except OSError as exc:
        print(f"{command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
