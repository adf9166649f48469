"""Plain CSV tables: one header line, then one row a sample; floats written with ``repr``."""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Container, Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .inputs import MOTION_FILE_LIMIT, read_input_text

__all__ = ["table_text", "read_table"]


def table_text(header: Sequence[str], columns: Iterable[ArrayLike]) -> str:
    """CSV text from a header and equally long columns.

    A column is a float array (written with ``repr``, so it reads back exactly; NaN
    as ``nan``), an int array (written as integers) or a sequence of strings, which
    must hold no comma, quote or line break (they are written as they are).
    """
    cells = []
    for col in columns:
        a = np.asarray(col)
        if a.dtype.kind == "f":
            cells.append(list(map(repr, a.tolist())))
        elif a.dtype.kind in "iub":
            cells.append(list(map(str, a.astype(int).tolist())))
        else:
            cells.append(list(map(str, a.tolist())))
    lines = [",".join(header)]
    lines += map(",".join, zip(*cells, strict=True))
    return "\n".join(lines) + "\n"


def read_table(path: str | os.PathLike, text_columns: Container[str] = ("mode",)) -> dict[str, np.ndarray]:
    """Read a CSV back: a dict of columns (``text_columns`` as strings, the others as floats).

    The file is read as :func:`~rpm_casadi.io.inputs.read_input_text` reads it (a regular
    file or ``-``, at most :data:`~rpm_casadi.io.inputs.MOTION_FILE_LIMIT` bytes, a BOM dropped).
    """
    text = read_input_text(path, limit=MOTION_FILE_LIMIT, what=os.fspath(path))
    rows = list(csv.reader(io.StringIO(text, newline="")))
    if not rows:
        raise InputError(f"{path}: empty file, expected a header line")
    header, body = rows[0], rows[1:]
    for i, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise InputError(f"{path}, line {i}: {len(row)} fields, the header has {len(header)}")
    cols = list(zip(*body, strict=True)) if body else [()] * len(header)
    return {h: (np.array(c, dtype=str) if h in text_columns else np.array(c, dtype=float))
            for h, c in zip(header, cols, strict=True)}
