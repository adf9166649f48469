"""A motion to animate: times, modes, base coordinates and (optionally) forces, read from any force CSV.

Every CSV the toolkit writes for a motion (``solve``, ``solve --time-optimal``, ``optimize``) has
the force CSV's columns (:mod:`rpm_casadi.io.forces_csv`): ``t``, ``mode``, the base coordinates
``theta, phi, x, z`` and the forces ``f1..f4``. :func:`read_motion_record` needs ``t`` and the
base coordinates; ``mode`` (default ``4DOF``) and ``f1..f4`` are optional, other columns are
ignored. A phase is a run of rows of one mode with increasing ``t``: a new phase starts where
the mode changes or ``t`` does not increase (the switch instant appears once per mode).
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError

__all__ = ["MotionRecord", "read_motion_record", "motion_record"]

_BASE = ("theta", "phi", "x", "z")
_FORCES = ("f1", "f2", "f3", "f4")


@dataclass(frozen=True)
class MotionRecord:
    """A sampled motion.

    t : array, shape (N,) [s]             sample times, non-decreasing
    mode : tuple of N str                 the mode of each sample
    q4 : array, shape (N, 4)              base coordinates (theta, phi, x, z) [rad, rad, m, m]
    F : array, shape (N, 4) or None       actuator forces [N, N, N, N m]
    phase : array of int, shape (N,)      phase index of each sample (0, 1, ...)
    """

    t: NDArray[np.float64]
    mode: tuple[str, ...]
    q4: NDArray[np.float64]
    F: NDArray[np.float64] | None
    phase: NDArray[np.int64]

    @property
    def n_phases(self) -> int:
        return int(self.phase[-1]) + 1

    @property
    def t0(self) -> float:
        return float(self.t[0])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def phase_modes(self) -> list[str]:
        """The mode of each phase."""
        return [self.mode[int(np.argmax(self.phase == k))] for k in range(self.n_phases)]

    def phase_starts(self) -> NDArray[np.float64]:
        """The time each phase after the first starts [s] (the switches), shape (phases - 1,)."""
        return np.array([self.t[int(np.argmax(self.phase == k))] for k in range(1, self.n_phases)])

    def at(self, times: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64] | None,
                                                       NDArray[np.int64]]:
        """q4 (K, 4), F (K, 4) or None and the phase (K,) at ``times`` (K,) [s], linear within a phase.

        A time on a switch belongs to the phase that ends there.
        """
        times = np.asarray(times, dtype=float)
        q4 = np.empty((len(times), 4))
        F = None if self.F is None else np.empty((len(times), 4))
        which = np.empty(len(times), dtype=np.int64)
        ends = np.array([self.t[self.phase == k][-1] for k in range(self.n_phases)])
        idx = np.minimum(np.searchsorted(ends, times, side="left"), self.n_phases - 1)
        for k in range(self.n_phases):
            sel = idx == k
            if not sel.any():
                continue
            rows = self.phase == k
            tk = self.t[rows]
            which[sel] = k
            for j in range(4):
                q4[sel, j] = np.interp(times[sel], tk, self.q4[rows, j])
                if F is not None and self.F is not None:
                    F[sel, j] = np.interp(times[sel], tk, self.F[rows, j])
        return q4, F, which


def _phases(t: NDArray[np.float64], mode: Sequence[str]) -> NDArray[np.int64]:
    new = np.concatenate([[False], (np.diff(t) <= 0) | (np.asarray(mode[1:]) != np.asarray(mode[:-1]))])
    return np.cumsum(new).astype(np.int64)


def _record(t: NDArray[np.float64], mode: Sequence[str], q4: NDArray[np.float64],
            F: NDArray[np.float64] | None, where: str, phase: NDArray[np.int64] | None = None) -> MotionRecord:
    if len(t) < 1:
        raise InputError(f"{where}: no samples")
    for name, arr in (("t", t), ("theta, phi, x, z", q4), ("f1..f4", F)):
        if arr is not None and not np.all(np.isfinite(arr)):
            raise InputError(f"{where}: {name} must be finite numbers")
    phase = _phases(t, mode) if phase is None else phase
    for k in range(int(phase[-1]) + 1):
        tk = t[phase == k]
        if len(tk) > 1 and np.any(np.diff(tk) <= 0):
            raise InputError(f"{where}: t must increase within a phase")
    starts = [float(t[phase == k][0]) for k in range(int(phase[-1]) + 1)]
    ends = [float(t[phase == k][-1]) for k in range(int(phase[-1]) + 1)]
    if any(s < e for s, e in zip(starts[1:], ends[:-1], strict=True)):
        raise InputError(f"{where}: a phase starts before the previous one ends (t goes back)")
    return MotionRecord(t=t, mode=tuple(mode), q4=q4, F=F, phase=phase)


def _rows(name: str) -> list[list[str]]:
    """The non-empty rows of the CSV file ``name``; errors name the file."""
    try:
        with open(name, newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(fh) if r]
    except FileNotFoundError:
        raise InputError(f"{name}: no such file") from None
    except (UnicodeDecodeError, csv.Error):
        raise InputError(f"{name}: not a text CSV") from None
    except OSError as exc:
        raise InputError(f"{name}: cannot read it: {exc.strerror or exc}") from None
    if not rows:
        raise InputError(f"{name}: empty file; expected a header with t,theta,phi,x,z (a force CSV)")
    if len(rows) < 2:
        raise InputError(f"{name}: no samples after the header")
    return rows


def read_motion_record(path: str | os.PathLike) -> MotionRecord:
    """Read a motion CSV (a force CSV of ``solve``, ``optimize``, ...): see the module's docstring.

    Raises :class:`~rpm_casadi.errors.InputError` naming the file (and the line or column).
    """
    name = os.fspath(path)
    rows = _rows(name)
    header = [c.strip().lower() for c in rows[0]]
    missing = [c for c in ("t", *_BASE) if c not in header]
    if missing:
        raise InputError(f"{name}: missing column {', '.join(missing)}; a motion CSV (as `rpm-casadi solve` "
                         "writes) has t, mode, theta, phi, x, z and f1..f4")
    col = {c: header.index(c) for c in header}
    data: dict[str, list[float]] = {c: [] for c in ("t", *_BASE, *_FORCES) if c in col}
    modes: list[str] = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InputError(f"{name} line {line}: {len(row)} fields, the header has {len(header)}")
        for c, values in data.items():
            try:
                values.append(float(row[col[c]]))
            except ValueError:
                raise InputError(f"{name} line {line} column {col[c] + 1} ({c}): {row[col[c]]!r} is not a "
                                 "number") from None
        modes.append(row[col["mode"]].strip().upper() if "mode" in col else "4DOF")
    bad = sorted(set(modes) - {"1R2T", "2R1T", "4DOF"})
    if bad:
        raise InputError(f"{name}: unknown mode {bad[0]!r} in the mode column; expected 1R2T or 2R1T")
    q4 = np.column_stack([data[c] for c in _BASE])
    F = np.column_stack([data[c] for c in _FORCES]) if all(c in data for c in _FORCES) else None
    return _record(np.array(data["t"]), modes, q4, F, name)


def motion_record(motion: Any) -> MotionRecord:
    """``motion`` as a :class:`MotionRecord`: a record, a CSV path, or ForceSolutions (``t``, ``q4``, ``F``, ``mode``).

    One solution, or a sequence of them (the phases of a scenario, in order).
    """
    if isinstance(motion, MotionRecord):
        return motion
    if isinstance(motion, (str, os.PathLike)):
        return read_motion_record(motion)
    sols = [motion] if hasattr(motion, "q4") else list(motion)
    if not sols or not all(hasattr(s, "q4") and hasattr(s, "t") for s in sols):
        raise InputError("motion must be a CSV path, a MotionRecord or ForceSolution(s) (with t, q4, F, mode)")
    t = np.concatenate([np.asarray(s.t, dtype=float) for s in sols])
    q4 = np.vstack([np.asarray(s.q4, dtype=float) for s in sols])
    has_f = all(getattr(s, "F", None) is not None for s in sols)
    F = np.vstack([np.asarray(s.F, dtype=float) for s in sols]) if has_f else None
    modes = [getattr(getattr(s, "mode", None), "name", str(getattr(s, "mode", "4DOF"))) for s in sols
             for _ in range(len(s.t))]
    phase = np.concatenate([np.full(len(s.t), k, dtype=np.int64) for k, s in enumerate(sols)])
    return _record(t, modes, q4, F, "motion", phase)
