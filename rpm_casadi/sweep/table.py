"""The sweep table: a CSV written in chunks of whole rows, resumable, and its in-memory forms.

A record line ``# rpm-casadi sweep: {...}`` (JSON: what defines a row besides the varied values:
the task, metrics, split and bounds, rate, grids, the parameters not varied and the code version;
read it with :func:`read_record`, skip it with ``pandas.read_csv(path, comment="#")``), one header
line (the varied keys, the metric columns, ``status``), then one row a design; floats with
``repr`` (they read back exactly, NaN as ``nan``), SI units. Rows
are appended in chunks: each chunk is one write of whole lines, then flush and fsync,
so an interrupted sweep leaves every finished row and at most one partial last line,
which :class:`SweepWriter` drops when it resumes the file.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import InputError
from ..io.atomic import atomic_write_text

__all__ = ["RECORD_PREFIX", "SweepWriter", "header_text", "read_record", "read_sweep_csv", "record_text", "rows_text",
           "structured_table"]

#: The start of the record line.
RECORD_PREFIX = "# rpm-casadi sweep: "


def rows_text(rows: Sequence[Sequence]) -> str:
    """CSV lines of rows: floats with ``repr``, the last cell (the status) quoted when needed."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    for r in rows:
        w.writerow([repr(float(v)) for v in r[:-1]] + [str(r[-1])])
    return buf.getvalue()


def header_text(header: Sequence[str]) -> str:
    """The header line (names quoted when they hold a comma, e.g. ``I_platform[1,1]``)."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(list(header))
    return buf.getvalue()


def record_text(record: Mapping[str, Any]) -> str:
    """The record line of ``record`` (JSON, keys sorted)."""
    return RECORD_PREFIX + json.dumps(dict(record), sort_keys=True, default=repr) + "\n"


def _split_record(lines: list[str]) -> tuple[dict[str, Any] | None, list[str]]:
    """(the record of the first line, or None) and the lines after the comment lines."""
    record = None
    k = 0
    while k < len(lines) and lines[k].startswith("#"):
        if k == 0 and lines[0].startswith(RECORD_PREFIX):
            try:
                record = json.loads(lines[0][len(RECORD_PREFIX):])
            except json.JSONDecodeError:
                record = None
        k += 1
    return record, lines[k:]


def read_record(path: str | os.PathLike) -> dict[str, Any] | None:
    """The record of a sweep CSV (None if it has none: a file of an older version, or not a sweep table)."""
    with open(path, encoding="utf-8", newline="") as fh:
        first = fh.readline()
    return _split_record([first.rstrip("\n")])[0]


def _parse(lines: list[str]) -> list[list]:
    out = []
    for cells in csv.reader(lines):
        out.append([float(c) for c in cells[:-1]] + [cells[-1]])
    return out


def read_sweep_csv(path: str | os.PathLike) -> tuple[list[str], list[list]]:
    """Header and whole rows of a sweep CSV (a partial last line, from a kill, is left out)."""
    with open(path, encoding="utf-8", newline="") as fh:
        text = fh.read()
    if not text:
        raise InputError(f"{os.fspath(path)!r} is empty, not a sweep table")
    lines = text.split("\n")
    complete = _split_record(lines[:-1])[1]  # the text after the last newline is empty or a partial row
    if not complete:
        raise InputError(f"{os.fspath(path)!r} has no complete header line")
    header = next(csv.reader([complete[0]]))
    rows = _parse([ln for ln in complete[1:] if ln])
    bad = [i for i, r in enumerate(rows) if len(r) != len(header)]
    if bad:
        raise InputError(f"{os.fspath(path)!r}: row {bad[0] + 1} has {len(rows[bad[0]])} cells, the header "
                         f"{len(header)}")
    return header, rows


class SweepWriter:
    """Appends rows to a sweep CSV in chunks; on ``resume`` continues an existing one.

    Parameters
    ----------
    path : path
    header : list of str
    resume : bool
        Continue the file at ``path`` if it exists: its record must equal ``record`` and its
        header ``header`` (else :class:`InputError` naming what differs); its whole rows are kept
        (:attr:`done`), a partial last line is cut off. Without ``resume`` the file is
        (re)created with the record and the header.
    record : mapping, optional
        What defines a row besides its varied values (see the module docstring).
    """

    def __init__(self, path: str | os.PathLike, header: list[str], resume: bool = False, *,
                 record: Mapping[str, Any] | None = None):
        self.path = os.fspath(path)
        self.header = list(header)
        self.done: list[list] = []
        record = {} if record is None else json.loads(json.dumps(dict(record), sort_keys=True, default=repr))
        if resume and os.path.exists(self.path):
            self._check_record(read_record(self.path), record)
            old, self.done = read_sweep_csv(self.path)
            if old != self.header:
                raise InputError(f"--resume: the header of {self.path!r} ({header_text(old).strip()}) is "
                                 f"not this sweep's ({header_text(self.header).strip()}); resume with the same "
                                 "--vary and --metrics, or write to another file")
            with open(self.path, "rb+") as fh:  # cut a partial last line
                data = fh.read()
                fh.truncate(data.rfind(b"\n") + 1)
        else:
            atomic_write_text(self.path, record_text(record) + header_text(self.header))
        self._fh = open(self.path, "a", encoding="utf-8", newline="")

    def _check_record(self, old: dict[str, Any] | None, new: dict[str, Any]) -> None:
        if old is None:
            raise InputError(f"--resume: {self.path!r} has no record of what its rows were computed for (a file "
                             "of an older version, or not a sweep table); its rows cannot be trusted to match: "
                             "write to another file")
        differ = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
        if differ:
            what = "; ".join(f"{k}: {_short(old.get(k))} in the file, {_short(new.get(k))} now" for k in differ)
            raise InputError(f"--resume: the rows of {self.path!r} were computed for another "
                             f"{', '.join(differ)} ({what}); resume with the same options, or write to another file")

    def write(self, rows: Sequence[Sequence]) -> None:
        """Append whole rows, then flush and fsync."""
        if not rows:
            return
        self._fh.write(rows_text(rows))
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


def _short(value: Any, width: int = 60) -> str:
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= width else text[:width - 3] + "..."


def structured_table(header: list[str], rows: Sequence[Sequence]) -> np.ndarray:
    """A numpy structured array: one float field per column, ``status`` as str."""
    n_status = max([len(str(r[-1])) for r in rows] + [2])
    dtype = [(h, "f8") for h in header[:-1]] + [(header[-1], f"U{n_status}")]
    out = np.empty(len(rows), dtype=dtype)
    for i, r in enumerate(rows):
        out[i] = tuple(float(v) for v in r[:-1]) + (str(r[-1]),)
    return out
