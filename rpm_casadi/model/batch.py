"""Input validation and fast batch evaluation of CasADi Functions (numpy in, numpy out).

Batches go through a cached serial ``map`` of the Function, called through
CasADi's buffer interface (``Function.buffer()``) on contiguous numpy arrays, so
no per-element conversion to and from ``DM`` takes place (that conversion costs
more than evaluating the graphs; docs/benchmarks.md has the times).
"""

from __future__ import annotations

import functools
import numbers
import threading
from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError, SolverError

__all__ = ["FixedInputFunction", "as_batch", "as_real_array", "evaluate", "register_batch_loop"]

#: Function -> a native loop over the samples (see :func:`register_batch_loop`).
_LOOPS: dict = {}


def register_batch_loop(fn: ca.Function, loop: Callable[..., int]) -> None:
    """Let :func:`evaluate` run ``fn`` through ``loop(n, ins, shared, outs) -> status`` instead of a map.

    ``ins`` and ``outs`` are contiguous arrays laid out sample after sample, column-major within
    a sample (a shared input once); the loop fills ``outs`` and returns 0 on success. The
    compiled core registers a C loop over its functions (``rpm_casadi.codegen.loop``).
    """
    _LOOPS[fn] = loop


def as_real_array(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """``value`` as a float array, refusing whatever is not a real number.

    numpy would turn ``"0.1"`` and ``True`` into numbers, drop the imaginary part of a
    complex number and ``None`` into NaN, and ignore the mask of a masked array; each of these
    is an :class:`InputError` here.
    Integers and real numpy scalars are accepted. Finiteness is not checked.
    """
    if value is None or isinstance(value, (str, bytes)):
        raise InputError(f"{name} must be real numbers, got {value!r}")
    if isinstance(value, np.ma.MaskedArray):
        raise InputError(f"{name} is a masked array, whose mask would be ignored; pass plain values "
                         "(fill or drop the masked entries)")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise InputError(f"{name} must be an array of real numbers, got {value!r}") from exc
    kind = raw.dtype.kind
    if kind == "O":
        flat = raw.reshape(-1)
        for x in flat:
            if isinstance(x, (bool, np.bool_)) or not isinstance(x, (numbers.Real, np.integer, np.floating)):
                raise InputError(f"{name} must be real numbers, got {x!r} ({type(x).__name__}) in {value!r}")
        return np.array(flat.tolist(), dtype=float).reshape(raw.shape)
    if kind not in "iuf":
        what = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes"}.get(kind, raw.dtype.name)
        raise InputError(f"{name} must be real numbers, got {what}: {value!r}")
    return raw.astype(float, copy=False)


def as_batch(value: ArrayLike, width: int, name: str) -> tuple[NDArray[np.float64], bool]:
    """Coerce ``value`` to a float array of shape (N, width).

    Returns the array and whether the input was a single sample (shape (width,)).
    Raises :class:`InputError` for a wrong shape, a non-finite entry, or anything but
    real numbers (strings, bools, complex numbers and None are refused, not converted).
    """
    arr = as_real_array(value, name)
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


class _Mapped:
    """A serial map of ``fn`` over n samples with its buffer, guarded by a lock."""

    def __init__(self, fn: ca.Function, n: int, shared: tuple[int, ...]) -> None:
        for i in range(fn.n_out()):
            if not fn.sparsity_out(i).is_dense():
                raise ValueError(f"{fn.name()}: output {i} must be dense for buffer evaluation")
        self.fn = fn
        self.n = n
        self.shared = shared
        mapped = fn if n == 1 else fn.map(f"{fn.name()}_map{n}", "serial", n, list(shared), [])
        self.buffer, self.trigger = mapped.buffer()
        self.lock = threading.Lock()
        self.in_shapes = [fn.size_in(i) for i in range(fn.n_in())]
        self.in_names = fn.name_in()
        self.out_shapes = [fn.size_out(i) for i in range(fn.n_out())]


@functools.lru_cache(maxsize=128)
def _mapped(fn: ca.Function, n: int, shared: tuple[int, ...]) -> _Mapped:
    return _Mapped(fn, n, shared)


def _layout_in(arr: ArrayLike, shape: tuple[int, int], batched: bool, n: int, name: str) -> np.ndarray:
    """Contiguous array whose memory order is CasADi's column-major (per sample)."""
    r, c = shape
    a = np.asarray(arr, dtype=float)
    if batched:
        if a.size != n * r * c:
            raise InputError(f"{name}: expected {n} samples of shape ({r}, {c}), got {np.shape(arr)}")
        a = a.reshape(n, r, c)
        return np.ascontiguousarray(a.transpose(0, 2, 1))
    if a.size != r * c:
        raise InputError(f"{name}: expected shape ({r}, {c}), got {np.shape(arr)}")
    return np.ascontiguousarray(a.reshape(r, c).T)


class FixedInputFunction:
    """A Function with its last inputs fixed to given values, for :func:`evaluate`.

    E.g. a parametric model Function ``(q, qd, qdd, p)`` bound to one parameter vector
    behaves like the Function ``(q, qd, qdd)`` of those parameters: :func:`evaluate`
    passes the fixed values as shared inputs, so the mapped Function (and its buffer)
    is the same for every parameter set. Other attributes are the Function's.
    """

    def __init__(self, fn: ca.Function, *fixed: ArrayLike) -> None:
        self.fn = fn
        self.fixed = tuple(np.asarray(v, dtype=float) for v in fixed)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.fn, name)

    def n_in(self) -> int:
        return self.fn.n_in() - len(self.fixed)

    def __repr__(self) -> str:
        return f"FixedInputFunction({self.fn.name()}, {len(self.fixed)} fixed inputs)"


def evaluate(fn: ca.Function | FixedInputFunction, n: int, *args: ArrayLike,
             shared: tuple[int, ...] = ()) -> list[NDArray[np.float64]]:
    """Evaluate ``fn`` at n samples (a :class:`FixedInputFunction` adds its fixed inputs as shared ones).

    Parameters
    ----------
    fn : casadi.Function
        With dense outputs.
    n : int
        Number of samples.
    *args : arrays
        One per input: shape (n, rows, cols) or (n, rows) for a batched input, or
        the input's own shape for one listed in ``shared`` (used by every sample).

    Returns
    -------
    list of arrays
        Output i with shape (n, rows, cols), (n, rows) for a column vector, or (n,)
        for a scalar.
    """
    if isinstance(fn, FixedInputFunction):
        k = fn.n_in()
        return evaluate(fn.fn, n, *args, *fn.fixed, shared=(*shared, *range(k, k + len(fn.fixed))))
    loop = _LOOPS.get(fn) if n > 1 else None
    if loop is not None:
        in_shapes = [fn.size_in(i) for i in range(fn.n_in())]
        ins = [_layout_in(a, in_shapes[i], i not in shared, n, fn.name_in(i)) for i, a in enumerate(args)]
        out_shapes = [fn.size_out(i) for i in range(fn.n_out())]
        outs = [np.empty((n, c, r)) for r, c in out_shapes]
        status = loop(n, ins, tuple(shared), outs)
        if status != 0:
            raise SolverError(f"evaluation of {fn.name()} returned status {status}")
        return _shaped(outs, out_shapes)
    m = _mapped(fn, n, tuple(shared))
    ins = [_layout_in(a, m.in_shapes[i], i not in shared, n, m.in_names[i]) for i, a in enumerate(args)]
    outs = [np.empty((n, c, r)) for r, c in m.out_shapes]
    with m.lock:
        for i, a in enumerate(ins):
            m.buffer.set_arg(i, a.data)  # type: ignore[call-arg]  # the stub lists a size the binding takes from the buffer
        for i, a in enumerate(outs):
            m.buffer.set_res(i, a.data)  # type: ignore[call-arg]
        try:
            m.trigger()
        except RuntimeError as exc:  # CasADi errors surface as RuntimeError
            raise SolverError(f"CasADi evaluation of {fn.name()} failed: {exc}") from exc
        if m.buffer.ret() != 0:
            raise SolverError(f"CasADi evaluation of {fn.name()} returned status {m.buffer.ret()}")
    return _shaped(outs, m.out_shapes)


def _shaped(outs: list[np.ndarray], shapes: list[tuple[int, int]]) -> list[np.ndarray]:
    """Outputs (n, cols, rows) in CasADi's memory order as (n,), (n, rows) or (n, rows, cols)."""
    return [a[:, 0, 0] if r == c == 1 else (a[:, 0, :] if c == 1 else a.transpose(0, 2, 1))
            for a, (r, c) in zip(outs, shapes, strict=True)]

