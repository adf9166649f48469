"""Checks of the force-distribution inputs shared by every layer: the weights W and the force bounds.

(The mechanism's range limits -- strokes, joint angles, height -- are in :mod:`.workspace`.)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError

__all__ = ["check_bounds", "check_weights"]


def check_weights(weights: ArrayLike | None, n_act: int = 4) -> np.ndarray:
    """Validate the diagonal of W: ``n_act`` positive finite numbers (default all ones).

    Returns
    -------
    w : array, shape (n_act,)
    """
    if weights is None:
        return np.ones(n_act)
    w = np.asarray(weights, dtype=float).reshape(-1)
    if w.shape != (n_act,):
        raise InputError(f"weights must be {n_act} numbers (the diagonal of W), got {np.shape(weights)}")
    if not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise InputError(f"weights must be positive and finite, got {w.tolist()}")
    return w


def check_bounds(fmin: ArrayLike | None = None, fmax: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Bounds as two arrays of shape (4,) [N, N, N, N m].

    Each may be None (unbounded), one number (all four actuators) or four numbers.
    ``-inf`` / ``+inf`` are allowed; NaN, a wrong count or ``fmin > fmax`` are errors.
    """
    out = []
    for name, v, default in (("fmin", fmin, -np.inf), ("fmax", fmax, np.inf)):
        if v is None:
            out.append(np.full(4, default))
            continue
        a = np.asarray(v, dtype=float).reshape(-1)
        if a.size == 1:
            a = np.full(4, a[0])
        if a.shape != (4,):
            raise InputError(f"{name} must be one number or 4 numbers (f1-f3 in N, f4 in N m), got {a.size}")
        if np.any(np.isnan(a)):
            raise InputError(f"{name} contains NaN: {a.tolist()}")
        out.append(a)
    lo, hi = out
    bad = lo > hi
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"bounds of f{i + 1}: fmin = {lo[i]:g} is greater than fmax = {hi[i]:g}")
    if np.any(np.isposinf(lo)) or np.any(np.isneginf(hi)):
        raise InputError("fmin cannot be +inf and fmax cannot be -inf")
    return lo, hi
