"""The reachability passes in C: :func:`solve_stages`, with the numpy passes as the fallback.

The C (:data:`rpm_casadi.codegen.reach_kernel.REACH_SOURCE`) is compiled once into the cache
through the project's compile-and-cache path (lock, digest, recovery) and called through
:mod:`ctypes`; without a C compiler, with ``RPM_CASADI_COMPILE=0`` or ``compiled=False`` the
numpy passes of :mod:`.reachability` run instead, with the same result (to the last bit or
1e-15 relative: the C skips the numpy code's pruning of lines that cannot be the minimum).
"""

from __future__ import annotations

import ctypes
import functools

import numpy as np
from numpy.typing import NDArray

from ..backend.library import compiled_source
from ..backend.select import wants_compiled
from ..codegen.reach_kernel import REACH_SOURCE
from .reachability import StageRows, backward_pass, forward_pass, static_bounds

__all__ = ["reach_kernel", "solve_stages"]

#: Newton steps of the static bounds before the stages not settled take every pair.
ITERATIONS = 6

_P = ctypes.c_void_p
_D = ctypes.c_double
_L = ctypes.c_long


@functools.lru_cache(maxsize=1)
def _load() -> ctypes._CFuncPtr | None:  # type: ignore[name-defined]
    path = compiled_source("reach", REACH_SOURCE, compiled=True)
    if path is None:
        return None
    fn = ctypes.CDLL(path).rpm_reach_solve
    fn.restype = ctypes.c_int
    fn.argtypes = [_L, _L, _L, _P, _P, _P, _P, _P, _P, _P, _P, _D, ctypes.c_int, _D, _D, _P, _P, _P]
    return fn


def reach_kernel(compiled: bool | None = None) -> ctypes._CFuncPtr | None:  # type: ignore[name-defined]
    """The compiled ``rpm_reach_solve`` (built on first use), or None when not wanted or not possible."""
    return _load() if wants_compiled(compiled) else None


def _c(a: NDArray) -> NDArray:
    return np.ascontiguousarray(a, dtype=np.float64)


def solve_stages(rows: StageRows, ds: NDArray, x_speed: NDArray, *, x_cap: float, x_start: float = 0.0,
                 x_end: float = 0.0, compiled: bool | None = None) -> tuple[NDArray, NDArray, NDArray]:
    """Static bounds, backward and forward pass: ``(x, hi, S)``, shapes (K + 1,), (K + 1,), (K,).

    ``rows`` the stages' rows (:func:`~.reachability.stage_rows`, gamma >= 0), ``ds`` (K,) the
    intervals, ``x_speed`` (K,) the bounds on x alone, ``x_cap`` the cap on x [1/s^2]. On the
    compiled kernel when ``compiled`` (None: ``RPM_CASADI_COMPILE``) and a compiler allow, else numpy.
    """
    fn = reach_kernel(compiled)
    if fn is None:
        S = static_bounds(rows, ds, x_speed, x_cap=x_cap, iterations=ITERATIONS)
        hi = backward_pass(rows, ds, S, x_end=x_end)
        return forward_pass(rows, ds, hi, x_start=x_start), hi, S
    K, mU = rows.aU.shape
    mL = rows.aL.shape[1]
    arrays = [_c(v) for v in (rows.aU, rows.bU, rows.gU, rows.aL, rows.bL, rows.gL, ds, x_speed)]
    S, hi, x = np.empty(K), np.empty(K + 1), np.empty(K + 1)
    fn(K, mU, mL, *[a.ctypes.data for a in arrays], float(x_cap), ITERATIONS, float(x_start), float(x_end),
       S.ctypes.data, hi.ctypes.data, x.ctypes.data)
    return x, hi, S
