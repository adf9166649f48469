"""Checks of the options several subcommands share: output paths, ``--mode``, ``--duration``, ``--rate``.

The numbers typed at the command line get plausible bounds, so that a slip (``--duration
1e300``, ``--rate 1e-300``) is one clear message rather than a sample count of hundreds of
digits or a run that never ends: durations from :data:`MIN_DURATION` to :data:`MAX_DURATION`,
rates up to :data:`MAX_RATE`, lengths typed in a range within :data:`MAX_LENGTH` of the origin
and angles within :data:`MAX_ANGLE` (see :func:`check_range`).
"""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING

from ..errors import InputError
from .names import OPERATION_MODES

if TYPE_CHECKING:
    from ..description.modes import Mode

__all__ = ["MAX_ANGLE", "MAX_DURATION", "MAX_LENGTH", "MAX_RATE", "MIN_DURATION", "check_duration", "check_range",
           "check_rate", "operation_mode", "output_path"]

#: Shortest motion a command accepts [s].
MIN_DURATION = 1e-3
#: Longest motion a command accepts [s] (about 28 hours).
MAX_DURATION = 1e5
#: Highest sample rate a command accepts [Hz].
MAX_RATE = 1e6
#: Largest magnitude of a length in a range option [m] (the mechanism spans about half a metre).
MAX_LENGTH = 10.0
#: Largest magnitude of an angle in a range option [rad] (one turn).
MAX_ANGLE = 2 * math.pi


def output_path(text: str) -> str:
    """The ``type=`` of every output path option: the path as given, refused (exit 2) when empty.

    An empty path (``--out ""``) would otherwise name the current folder: checked while
    the arguments are parsed, before any work.
    """
    if text.strip() == "":
        raise argparse.ArgumentTypeError("the path is empty; give a file or folder name")
    return text


def operation_mode(text: str, option: str = "--mode") -> Mode:
    """The operation mode named by ``text`` (1R2T or 2R1T, any case), else an InputError naming ``option``."""
    if text.strip().upper() not in OPERATION_MODES:
        raise InputError(f"{option} must be one of {', '.join(OPERATION_MODES)}, got {text!r}")
    from ..description.modes import get_mode

    return get_mode(text)


def check_duration(seconds: float, option: str = "--duration") -> float:
    """A duration from MIN_DURATION to MAX_DURATION [s]."""
    if not (math.isfinite(seconds) and seconds > 0):
        raise InputError(f"{option} must be a positive number of seconds, got {seconds:g}")
    if not MIN_DURATION <= seconds <= MAX_DURATION:
        raise InputError(f"{option} {seconds:g} s is not a plausible duration; give {MIN_DURATION:g} to "
                         f"{MAX_DURATION:g} s")
    return seconds


def check_rate(hz: float, option: str = "--rate") -> float:
    """A positive sample rate up to MAX_RATE [Hz]."""
    if not (math.isfinite(hz) and hz > 0):
        raise InputError(f"{option} must be a positive number of samples per second, got {hz:g}")
    if hz > MAX_RATE:
        raise InputError(f"{option} {hz:g} Hz is not a plausible sample rate; give at most {MAX_RATE:g} Hz")
    return hz


def check_range(lo: float, hi: float, kind: str, option: str) -> tuple[float, float]:
    """A range typed at the command line: finite, ``lo < hi``, within MAX_LENGTH [m] or MAX_ANGLE [rad].

    ``kind`` is ``"m"`` (a length) or ``"rad"`` (an angle).
    """
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InputError(f"{option}: values must be finite, got {lo:g},{hi:g}")
    if not lo < hi:
        raise InputError(f"{option}: the first value must be below the second, got {lo:g},{hi:g}")
    most, unit, shown = ((MAX_LENGTH, "m", f"{MAX_LENGTH:g} m") if kind == "m"
                         else (MAX_ANGLE, "rad", f"{MAX_ANGLE:.4g} rad (one turn, 360deg)"))
    if max(abs(lo), abs(hi)) > most:
        raise InputError(f"{option}: {lo:g},{hi:g} {unit} is not a plausible range; each end must be within "
                         f"{shown} of zero")
    return lo, hi
