"""Input validation and CasADi batch evaluation helpers (numpy in, numpy out)."""

from __future__ import annotations

import functools
import os

import casadi as ca
import numpy as np

from ..errors import InputError, SolverError

__all__ = ["as_batch", "call", "evaluate", "unstack"]


def as_batch(value, width: int, name: str) -> tuple[np.ndarray, bool]:
    """Coerce ``value`` to a float array of shape (N, width).

    Returns the array and whether the input was a single sample (shape (width,)).
    Raises :class:`InputError` for a wrong shape or a non-finite entry.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be numeric, got {value!r}") from exc
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise InputError(f"{name} must have shape ({width},) or (N, {width}), got {np.shape(value)}")
    if arr.shape[0] == 0:
        raise InputError(f"{name} is empty")
    bad = ~np.isfinite(arr)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        where = f"{name}[{j}]" if single else f"{name}[{i}, {j}]"
        raise InputError(f"{where} is {float(arr[i, j])}; inputs must be finite")
    return arr, single


#: Batches at least this long are evaluated on all cores (CasADi's threaded map).
THREADED_BATCH = 1000


@functools.lru_cache(maxsize=64)
def _threaded(fn: ca.Function, n: int) -> ca.Function:
    return fn.map(n, "thread", os.cpu_count() or 1)


@functools.lru_cache(maxsize=64)
def _mapped(fn: ca.Function, n: int) -> ca.Function:
    if n >= THREADED_BATCH and (os.cpu_count() or 1) > 1:
        return _threaded(fn, n)
    return fn.map(n)


def call(fn: ca.Function, *args: np.ndarray) -> list[np.ndarray]:
    """Evaluate ``fn`` on batches given as (N, k) arrays; returns the raw (rows, cols*N) outputs.

    Long batches run through a cached threaded map of ``fn`` (one thread a core).
    """
    n = args[0].shape[0]
    f = _threaded(fn, n) if n >= THREADED_BATCH and (os.cpu_count() or 1) > 1 else fn
    try:
        out = f(*[a.T for a in args])
    except RuntimeError as exc:  # CasADi errors surface as RuntimeError
        raise SolverError(f"CasADi evaluation of {fn.name()} failed: {exc}") from exc
    if not isinstance(out, (tuple, list)):
        out = [out]
    return [np.asarray(o, dtype=float) for o in out]


def unstack(raw: np.ndarray, rows: int, cols: int, n: int) -> np.ndarray:
    """Turn CasADi's horizontally stacked (rows, cols*n) output into shape (n, rows, cols)."""
    return raw.reshape(rows, n, cols).transpose(1, 0, 2)


def evaluate(fn: ca.Function, *args: np.ndarray) -> list[np.ndarray]:
    """Evaluate ``fn`` on batches (N, k) through CasADi's buffer interface.

    Like :func:`call`, but without the conversion to and from CasADi matrices: the
    arguments and results are numpy buffers the (threaded, for long batches) mapped
    Function reads and writes in place. Every output of ``fn`` must be dense; output
    ``i`` of shape (rows, cols) comes back as an array of shape (N, rows, cols).
    """
    n = args[0].shape[0]
    f = _mapped(fn, n)
    buf, run = f.buffer()
    ins = [np.ascontiguousarray(a, dtype=float) for a in args]  # (N, k) C order = (k, N) column-major
    for i, a in enumerate(ins):
        buf.set_arg(i, memoryview(a))
    outs = []
    for i in range(fn.n_out()):
        sp = fn.sparsity_out(i)
        if not sp.is_dense():
            raise SolverError(f"output {i} of {fn.name()} must be dense for evaluate()")
        out = np.empty((n, sp.size2(), sp.size1()))  # each sample's block is column-major
        buf.set_res(i, memoryview(out))
        outs.append(out)
    run()
    if buf.ret() != 0:
        raise SolverError(f"CasADi evaluation of {fn.name()} failed (status {buf.ret()})")
    return [o.transpose(0, 2, 1) for o in outs]
