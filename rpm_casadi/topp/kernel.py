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
import logging
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..backend.library import compiled_source
from ..backend.select import wants_compiled
from ..codegen.reach_kernel import REACH_SOURCE
from .reachability import (
    ForwardLines,
    GeneralRows,
    StageRows,
    backward_pass,
    forward_pass,
    forward_sweep,
    stage_rows,
    static_bounds,
)

__all__ = ["ReachKernel", "force_excess", "forward_from", "reach_kernel", "solve_force", "solve_stages"]

_LOG = logging.getLogger(__name__)
#: Newton steps of the static bounds before the stages not settled take every pair.
ITERATIONS = 6

_P = ctypes.c_void_p
_D = ctypes.c_double
_L = ctypes.c_long
_I = ctypes.c_int


@dataclass(frozen=True)
class ReachKernel:
    """The entry points of the compiled kernel (ctypes functions)."""

    solve: Any
    force: Any
    forward: Any
    excess: Any


@functools.lru_cache(maxsize=1)
def _load() -> ReachKernel | None:
    path = compiled_source("reach", REACH_SOURCE, compiled=True)
    if path is None:
        return None
    try:
        lib = ctypes.CDLL(path)
        solve, force, forward = lib.rpm_reach_solve, lib.rpm_reach_force, lib.rpm_reach_forward
        excess = lib.rpm_force_excess
    except (OSError, AttributeError) as exc:  # not loadable, or a library without the entry points
        _LOG.warning("the compiled reachability kernel %s cannot be used (%s); using the numpy passes", path, exc)
        return None
    solve.argtypes = [_L, _L, _L, *[_P] * 8, _D, _I, _D, _D, _P, _P, _P]
    force.argtypes = [_L, _L, _P, _P, _P, _I, _P, _P, _D, _I, _D, _D, *[_P] * 9]
    forward.argtypes = [_L, _L, _P, _P, _P, _P, _D, _P]
    excess.argtypes = [_L, _L, *[_P] * 12]
    solve.restype = force.restype = forward.restype = _I
    excess.restype = _D
    return ReachKernel(solve=solve, force=force, forward=forward, excess=excess)


def reach_kernel(compiled: bool | None = None) -> ReachKernel | None:
    """The compiled kernel (built on first use), or None when not wanted or not possible."""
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
    kern = reach_kernel(compiled)
    if kern is None:
        S = static_bounds(rows, ds, x_speed, x_cap=x_cap, iterations=ITERATIONS)
        hi = backward_pass(rows, ds, S, x_end=x_end)
        return forward_pass(rows, ds, hi, x_start=x_start), hi, S
    K, mU = rows.aU.shape
    mL = rows.aL.shape[1]
    arrays = [_c(v) for v in (rows.aU, rows.bU, rows.gU, rows.aL, rows.bL, rows.gL, ds, x_speed)]
    S, hi, x = np.empty(K), np.empty(K + 1), np.empty(K + 1)
    kern.solve(K, mU, mL, *[a.ctypes.data for a in arrays], float(x_cap), ITERATIONS, float(x_start), float(x_end),
       S.ctypes.data, hi.ctypes.data, x.ctypes.data)
    return x, hi, S


def solve_force(force: GeneralRows, ds: NDArray, x_speed: NDArray, *, scheme: str, x_cap: float,
                x_start: float = 0.0, x_end: float = 0.0,
                compiled: bool | None = None) -> tuple[NDArray, NDArray, NDArray]:
    """:func:`solve_stages` of the stages :func:`~.reachability.stage_rows` makes from the force rows alone.

    ``force = (alpha, beta, gamma)``, each (K + 1, m) in opposite pairs (j, j + m/2), gamma >= 0. The
    compiled kernel builds the stages itself (no numpy arrays of the stages' rows).
    """
    kern = reach_kernel(compiled)
    if kern is None:
        return solve_stages(stage_rows(force, ds, scheme=scheme), ds, x_speed, x_cap=x_cap, x_start=x_start,
                            x_end=x_end, compiled=False)
    alpha, beta, gamma = (_c(v) for v in force)
    K, m = len(ds), alpha.shape[1]
    interp = scheme == "interpolation"
    n = m if interp else m // 2
    # One block for the six work arrays (K, n) and the results S (K,), hi, x (K + 1,): one address to take.
    block = np.empty(6 * K * n + 3 * K + 2)
    at = block.ctypes.data
    work = [at + 8 * i * K * n for i in range(6)]
    at += 8 * 6 * K * n
    S, hi, x = block[6 * K * n:6 * K * n + K], block[6 * K * n + K:6 * K * n + 2 * K + 1], block[6 * K * n + 2 * K + 1:]
    ds, xs = _c(ds), _c(x_speed)
    kern.force(K, m, alpha.ctypes.data, beta.ctypes.data, gamma.ctypes.data, int(interp), ds.ctypes.data,
               xs.ctypes.data, float(x_cap), ITERATIONS, float(x_start), float(x_end), *work, at, at + 8 * K,
               at + 8 * (2 * K + 1))
    return x, hi, S


def forward_from(lines: ForwardLines, *, x_start: float, start: int = 0, compiled: bool | None = None) -> NDArray:
    """The forward pass on precomputed lines from stage ``start`` on (x at gridpoints start..K, (K - start + 1,)):
    :func:`~.reachability.forward_sweep` on the compiled kernel when ``compiled`` allows, equal to the last bit."""
    kern = reach_kernel(compiled)
    if kern is None:
        return forward_sweep(lines, x_start=x_start, start=start)
    K = len(lines.off) - 1
    x = np.empty(K - start + 1)
    kern.forward(K, start, lines.off.ctypes.data, lines.c0.ctypes.data, lines.c1.ctypes.data, lines.hi.ctypes.data,
                 float(x_start), x.ctypes.data)
    return x


def force_excess(ends: tuple[NDArray, ...], mids: tuple[NDArray, ...], *, x: NDArray, u: NDArray, xm: NDArray,
                 um: NDArray, compiled: bool | None = None) -> float | None:
    """The verification's force excess (:func:`~.solve._force_excess`) on the compiled kernel, None without it.

    ``ends = (alpha, beta, gamma, h)`` the gridpoint rows (K + 1, m) at shrink 0, ``mids`` the same at the K
    midpoints (K, m); ``x`` (K + 1,), ``u``, ``xm``, ``um`` (K,). In the numpy code's operations (to the last bit).
    """
    kern = reach_kernel(compiled)
    if kern is None:
        return None
    arrays = [_c(v) for v in (*ends, *mids, x, u, xm, um)]
    return float(kern.excess(len(u), arrays[0].shape[1], *[a.ctypes.data for a in arrays]))
