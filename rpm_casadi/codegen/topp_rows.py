"""The time-optimal rows Function of a mode, compiled once into the cache, and a lean runner over a batch.

:func:`rpm_casadi.topp.rows.rows_function` builds the graph (one sample: the path dynamics, the
Jacobian, the screen and the 12 facet rows); :func:`rows_runner` compiles it with the C loop of
:mod:`.loop` appended, through the project's one compile-and-cache path
(:func:`~rpm_casadi.codegen.core.compiled_library`: lock, digest, recovery, fallback), keyed by the
graph-building sources, and returns a :class:`RowsRunner`: one :mod:`ctypes` call a batch, with the
pointer and step arrays made once and the outputs written into one block of memory.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from .core import compiled_library
from .loop import LOOP_SOURCE, BatchLoop
from .source import c_source_of

__all__ = ["RowsRunner", "rows_runner"]


class RowsRunner(BatchLoop):
    """Runs a one-sample Function over n samples in one C call (``rpm_batch_loop``).

    ``shared`` lists the inputs every sample shares (given once); the others are (n, size) arrays,
    C-contiguous, sample after sample. :meth:`run` returns the outputs as (n, size) C-contiguous
    views of one block, or None when the generated code reports a failure.
    """

    def __init__(self, path: str, name: str, fn: ca.Function, shared: tuple[int, ...]) -> None:
        super().__init__(path, name, fn)
        self._in_step = (ctypes.c_long * self.n_in)(*[0 if i in shared else s for i, s in enumerate(self.in_size)])
        self._out_step = (ctypes.c_long * self.n_out)(*self.out_size)
        offsets = np.concatenate([[0], np.cumsum(self.out_size)]).astype(np.int64)
        self._slices = [(int(a), int(b), int(b - a)) for a, b in zip(offsets[:-1], offsets[1:], strict=True)]
        self._out_bytes = 8 * offsets[:-1]  # where each output's block starts, per sample [bytes]
        self._width = int(offsets[-1])
        self._in_ptrs = ctypes.c_void_p * self.n_in
        P = ctypes.c_void_p
        self._loop.argtypes = [P, ctypes.c_long, ctypes.c_int, ctypes.c_int, P, P, P, P, P, P]

    def run(self, n: int, ins: list[NDArray[np.float64]]) -> list[NDArray[np.float64]] | None:
        block = np.empty(n * self._width)
        address = block.ctypes.data
        out_ptr = self._out_bytes * n + address  # int64 addresses of the outputs' blocks
        iw, w = np.empty(self.sz_iw, dtype=np.int64), np.empty(self.sz_w)  # per call: ctypes releases the GIL
        status = self._loop(self._f, n, self.n_in, self.n_out, self._in_ptrs(*[a.ctypes.data for a in ins]),
                            self._in_step, out_ptr.ctypes.data, self._out_step, iw.ctypes.data, w.ctypes.data)
        if status:
            return None
        return [block[n * a:n * b].reshape(n, k) for a, b, k in self._slices]


def rows_runner(name: str, key_text: str, build: Callable[[], ca.Function], *,
                shared: tuple[int, ...]) -> RowsRunner | None:
    """The Function ``name`` compiled once into the cache (library ``rpm_topp_*``) and its runner; None without a
    compiler or a usable cache (after one logged warning, as every compiled core).

    ``key_text`` names the library's index besides the package's graph-building sources and the toolchain
    (:func:`~rpm_casadi.codegen.core.compiled_library`): whatever else the graph depends on. ``build`` makes
    the graph, called only when the index names no library: a process that finds the library in the cache
    loads it without building the graph.
    """
    lib = compiled_library("topp", key_text, lambda: c_source_of([build()])[0] + LOOP_SOURCE, [name])
    if lib is None:
        return None
    try:
        return RowsRunner(lib.path, name, lib[name], shared)
    except (OSError, AttributeError, ValueError):
        return None
