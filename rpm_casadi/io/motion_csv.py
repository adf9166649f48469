"""Reading motions a user gives as CSV: waypoints of a path, or a timed trajectory.

- **Waypoints** (``--path FILE``): a header naming one mode's coordinates, e.g.
  ``theta,x,z`` (1R2T) or ``theta,phi,z`` (2R1T), in any order, then one pose a row,
  SI units [rad, m]. At least two rows.
- **Trajectory** (``--trajectory FILE``): ``t`` [s] and the mode's coordinates,
  optionally their velocities ``d<name>`` and accelerations ``dd<name>`` (``dtheta,dx,dz``
  and ``ddtheta,ddx,ddz`` for 1R2T), the names of the force CSV's rate columns: each
  group complete or absent, accelerations only with velocities. ``t`` strictly increasing.
  A file with a ``mode`` column, such as a force CSV of ``rpm-casadi solve``, is read as
  a trajectory of that mode when every row names the same mode: the mode's coordinates,
  ``t`` and its rate columns are taken, every other column is ignored. A file of two
  modes (the paper scenario) is refused: split it per mode.

The file is read whole (at most :data:`~rpm_casadi.io.inputs.MOTION_FILE_LIMIT` bytes;
a regular file, or ``-`` for standard input) and decoded as UTF-8; a leading
byte-order mark, as spreadsheets write it, is ignored. Rate columns that are not the
derivative of the positions (velocities twice too large, times in ms) are reported by
:func:`warn_inconsistent_rates` through logging.

Every value must be a finite number. Errors are :class:`~rpm_casadi.errors.InputError`
naming the file, the line (1 is the header) and the column. Numpy and the standard
library only: the mode's coordinate names are passed in by the caller.
"""

from __future__ import annotations

import csv
import io
import logging
import math
import os
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .inputs import MOTION_FILE_LIMIT, read_input_bytes

__all__ = ["MotionTable", "RATE_TOLERANCE", "rate_deviation", "read_motion_csv", "warn_inconsistent_rates"]

LOGGER = logging.getLogger(__name__)

#: A file's rate column is reported when it departs from the derivative of the column it is
#: the rate of by more than this share of that derivative's largest magnitude over the file.
RATE_TOLERANCE = 0.25


@dataclass(frozen=True)
class MotionTable:
    """A motion file read: the mode, the values per row and the file line of each row.

    mode : str                     the mode whose coordinates the header names
    q : array, shape (N, n)        poses in the mode's coordinate order [rad, m]
    t : array, shape (N,) or None  times [s] (trajectory files)
    qd, qdd : array, shape (N, n) or None   rates, if the file gives them
    lines : array of int, shape (N,)        file line of each row (the header is line 1)
    coordinates : tuple of str              the mode's coordinate names, the order of q's columns
    """

    mode: str
    q: np.ndarray
    t: np.ndarray | None
    qd: np.ndarray | None
    qdd: np.ndarray | None
    lines: np.ndarray
    coordinates: tuple[str, ...] = ()


def _number(text: str, where: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{where}: {text.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise InputError(f"{where}: {text.strip()!r} is not a finite number")
    return v


class _Reader:
    """One file being read: its name, the option, the header and the messages' prefixes."""

    def __init__(self, path: str | os.PathLike, modes: dict[str, tuple[str, ...]], timed: bool, option: str) -> None:
        self.name, self.modes, self.timed, self.option = os.fspath(path), modes, timed, option
        data = read_input_bytes(path, limit=MOTION_FILE_LIMIT, what=option)
        try:
            text = data.decode("utf-8-sig")  # a spreadsheet's byte-order mark is not part of the header
            rows = list(csv.reader(io.StringIO(text, newline="")))
        except UnicodeDecodeError as exc:
            raise InputError(f"{option} {self.name}: the file is not a UTF-8 text CSV (byte "
                             f"0x{exc.object[exc.start]:02x} at offset {exc.start})") from None
        except csv.Error as exc:
            raise InputError(f"{option} {self.name}: the file is not a text CSV ({exc})") from None
        self.numbered = [(i + 1, r) for i, r in enumerate(rows) if r and any(c.strip() for c in r)]
        if not self.numbered:
            raise InputError(f"{option} {self.name}: the file is empty; it needs a header line such as theta,x,z")
        self.head_line, header = self.numbered[0]
        self.cols = [c.strip().lower() for c in header]
        self.lead = ("t",) if timed else ()
        # Which file columns are read (0-based) and how many fields a row has: all of them,
        # unless select() keeps a part (a force CSV read as a trajectory).
        self.keep = list(range(len(self.cols)))
        self.width = len(self.cols)

    def colnum(self, j: int) -> int:
        """The file column (1-based) of the j-th column read."""
        return self.keep[j] + 1

    def mode_column(self, mode: str | None) -> str:
        """The one mode every row of a ``mode`` column names (a force CSV); then only its columns are read."""
        k = self.cols.index("mode")
        found: dict[str, int] = {}
        for line, row in self.numbered[1:]:
            if len(row) != self.width:
                raise self.error(f"{len(row)} fields, the header has {self.width}", line)
            found.setdefault(row[k].strip(), line)
        if not found:
            raise self.error("0 samples after the header; a trajectory needs at least 2")
        if len(found) > 1:
            listed = " and ".join(f"{v} (from line {ln})" for v, ln in found.items())
            raise self.error(f"the mode column names {listed}; a trajectory is one mode: split the file per "
                             "mode (the rows of each mode, with the header) and solve each")
        (value, line), = found.items()
        m = next((name for name in self.modes if name.upper() == value.upper()), None)
        if m is None:
            raise self.error(f"mode {value!r} is not a mode; expected {' or '.join(self.modes)}", line,
                             k + 1)
        if mode is not None and mode != m:
            raise self.error(f"the file is a {m} trajectory (its mode column), not {mode}", line, k + 1)
        want = self.modes[m]
        used = self.lead + want + tuple("d" + c for c in want) + tuple("dd" + c for c in want)
        self.keep = [j for j, c in enumerate(self.cols) if c in used]
        self.cols = [self.cols[j] for j in self.keep]
        return m

    def error(self, text: str, line: int | None = None, column: int | None = None) -> InputError:
        where = "" if line is None else f" line {line}" + ("" if column is None else f" column {column}")
        return InputError(f"{self.option} {self.name}{where}: {text}")

    def listing(self) -> str:
        return "; ".join(f"{m}: {','.join(self.lead + c)}" for m, c in self.modes.items())

    def check_repeats(self) -> None:
        for j, c in enumerate(self.cols):
            if c in self.cols[:j]:
                raise self.error(f"column {c!r} appears twice", self.head_line, j + 1)

    def header_mode(self) -> str:
        """The mode whose coordinates the header names all of (other columns are checked later)."""
        have = set(self.cols)
        candidates = [k for k, c in self.modes.items() if set(c) <= have]
        if len(candidates) > 1:
            raise self.error(f"the header {','.join(self.cols)} names the coordinates of {' and '.join(candidates)}; "
                             f"give one mode's ({self.listing()})", self.head_line)
        if not candidates:
            near = max(self.modes, key=lambda k: len(set(self.modes[k]) & have))
            miss = [c for c in self.modes[near] if c not in have]
            raise self.error(f"the header {','.join(self.cols)} names no mode's coordinates (missing "
                             f"{', '.join(miss)} for {near}); expected {self.listing()}", self.head_line)
        return candidates[0]

    def check_columns(self, m: str) -> None:
        want = self.modes[m]
        needed = self.lead + want
        missing = [c for c in needed if c not in self.cols]
        if missing:
            raise self.error(f"missing column {', '.join(missing)}; the header names {','.join(self.cols)}, a {m} "
                             f"file needs {','.join(needed)}", self.head_line)
        rates = tuple("d" + c for c in want) + tuple("dd" + c for c in want) if self.timed else ()
        for j, c in enumerate(self.cols):
            if c not in needed + rates:
                optional = f" and optionally {','.join(rates)}" if rates else ""
                raise self.error(f"unknown column {c!r}; a {m} {'trajectory' if self.timed else 'waypoint'} file "
                                 f"has {','.join(needed)}{optional}", self.head_line, j + 1)

    def rate_groups(self, m: str) -> dict[str, bool]:
        """Which rate groups (``d``: velocities, ``dd``: accelerations) the header gives, each whole or not at all."""
        want = self.modes[m]
        groups = {}
        for prefix in ("d", "dd"):
            have = [prefix + c in self.cols for c in want]
            if any(have) and not all(have):
                miss = [prefix + c for c, h in zip(want, have, strict=True) if not h]
                raise self.error(f"missing column {', '.join(miss)} (give all of "
                                 f"{','.join(prefix + c for c in want)} or none)", self.head_line)
            groups[prefix] = all(have)
        if groups["dd"] and not groups["d"]:
            raise self.error(f"accelerations {','.join('dd' + c for c in want)} need the velocities "
                             f"{','.join('d' + c for c in want)} too", self.head_line)
        return groups

    def values(self) -> tuple[np.ndarray, np.ndarray]:
        """The body as floats (rows, columns) and the file line of each row."""
        body = self.numbered[1:]
        values = np.empty((len(body), len(self.cols)))
        for r, (line, row) in enumerate(body):
            if len(row) != self.width:
                raise self.error(f"{len(row)} fields, the header has {self.width}", line)
            for j, k in enumerate(self.keep):
                values[r, j] = _number(row[k], f"{self.option} {self.name} line {line} column {k + 1} ({self.cols[j]})")
        if len(body) < 2:
            kind = ("sample" if self.timed else "waypoint") + ("" if len(body) == 1 else "s")
            raise self.error(f"{len(body)} {kind} after the header; a {'trajectory' if self.timed else 'path'} "
                             "needs at least 2")
        return values, np.array([line for line, _ in body])

    def check_times(self, t: np.ndarray, lines: np.ndarray) -> None:
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            k = int(bad[0]) + 1
            raise self.error(f"t = {t[k]:g} s does not come after t = {t[k - 1]:g} s on line {lines[k - 1]}; "
                             "times must increase strictly", int(lines[k]), self.colnum(self.cols.index("t")))


def read_motion_csv(path: str | os.PathLike, modes: dict[str, tuple[str, ...]], *, mode: str | None = None,
                    timed: bool = False, option: str = "--path") -> MotionTable:
    """Read a waypoint file (``timed=False``) or a trajectory file (``timed=True``).

    Parameters
    ----------
    path : file name
    modes : dict
        Mode name -> its coordinate names, e.g. ``{"1R2T": ("theta", "x", "z"), ...}``.
    mode : str, optional
        The mode asked for; the header must name its coordinates. Without it the mode is
        the one whose coordinates the header names (or, in a trajectory file with a
        ``mode`` column, the one mode it names).
    timed : bool
        A trajectory file: ``t`` and optional rates.
    option : str
        The option named in messages.

    Raises
    ------
    InputError
        A file that cannot be read, a missing, unknown or repeated column, a header of
        another mode than ``mode``, a row with the wrong number of fields, a value that
        is not a finite number, too few rows, times not strictly increasing.
    """
    rd = _Reader(path, modes, timed, option)
    rd.check_repeats()
    if timed and "mode" in rd.cols:
        m = rd.mode_column(mode)
    else:
        m = mode if mode is not None else rd.header_mode()
    rd.check_columns(m)
    groups = rd.rate_groups(m) if timed else {"d": False, "dd": False}
    values, lines = rd.values()
    want = modes[m]

    def pick(names: tuple[str, ...] | list[str]) -> np.ndarray:
        return values[:, [rd.cols.index(c) for c in names]]

    t = None
    if timed:
        t = values[:, rd.cols.index("t")]
        rd.check_times(t, lines)
    qd = pick(["d" + c for c in want]) if groups["d"] else None
    qdd = pick(["dd" + c for c in want]) if groups["dd"] else None
    return MotionTable(mode=m, q=pick(want), t=t, qd=qd, qdd=qdd, lines=lines, coordinates=tuple(want))


def rate_deviation(t: np.ndarray, q: np.ndarray, rate: np.ndarray) -> tuple[int, int, float]:
    """Where ``rate`` departs most from the time derivative of ``q``: (row, column, relative deviation).

    The derivative is that of the quintic spline through the samples (not-a-knot, as
    :func:`rpm_casadi.trajectories.sampled_trajectory` makes it), or a second-order
    finite difference for fewer than 6 samples. The deviation of a column is
    ``|rate - dq/dt|`` over the largest ``|dq/dt|`` of that column (at least 1e-9 per
    second, so a column at rest is measured against that floor).

    t : array, shape (N,) [s];  q, rate : arrays, shape (N, n), rate in q's units per second
    """
    if len(t) >= 6:
        from scipy.interpolate import make_interp_spline

        deriv = make_interp_spline(t, q, k=5, axis=0).derivative()(t)
    elif len(t) >= 3:
        deriv = np.gradient(q, t, axis=0, edge_order=2)
    else:
        deriv = np.gradient(q, t, axis=0)
    scale = np.maximum(np.max(np.abs(deriv), axis=0), 1e-9)
    dev = np.abs(rate - deriv) / scale
    k, j = np.unravel_index(int(np.argmax(dev)), dev.shape)
    return int(k), int(j), float(dev[k, j])


def warn_inconsistent_rates(table: MotionTable, name: str, option: str = "--trajectory") -> list[str]:
    """Log a warning for each rate group of ``table`` that is not the derivative of the previous one.

    Velocities are compared with the derivative of the positions, accelerations with
    that of the velocities (see :func:`rate_deviation`); a group departing by more than
    :data:`RATE_TOLERANCE` is reported with its worst line, e.g. for velocities twice
    the derivative or times written in ms. Returns the messages logged.
    """
    messages: list[str] = []
    if table.t is None:
        return messages
    cols = table.coordinates
    pairs = [("velocities", table.q, table.qd, cols, ["d" + c for c in cols]),
             ("accelerations", table.qd, table.qdd, ["d" + c for c in cols], ["dd" + c for c in cols])]
    for what, base, rate, base_names, rate_names in pairs:
        if base is None or rate is None:
            continue
        k, j, dev = rate_deviation(table.t, base, rate)
        if dev > RATE_TOLERANCE:
            msg = (f"{option} {name}: the {what} are not the time derivative of {','.join(base_names)}: "
                   f"worst on line {table.lines[k]}, {rate_names[j]} departs from d({base_names[j]})/dt by "
                   f"{dev:.3g} of its largest value (tolerance {RATE_TOLERANCE:g}); check the rate columns "
                   "and that t is in seconds")
            LOGGER.warning(msg)
            messages.append(msg)
    return messages
