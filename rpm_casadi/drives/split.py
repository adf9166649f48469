"""The ``exact`` split within per-sample force bounds (numpy): what the drive envelope needs.

The library's splits take one box ``fmin..fmax`` for all samples; the drive envelope gives one box
per sample (:func:`~rpm_casadi.drives.force_box`). With four actuators and three DOF the forces
that give tau form a line, ``F = F0 + s n``: F0 the W-weighted minimum-norm (``pinv``) split and n
the null vector of ``J^T``. ``F^T W F = F0^T W F0 + s^2 n^T W n`` (F0 is W-orthogonal to n), so the
``exact`` split (least ``F^T W F`` within the bounds) is ``s = 0`` clamped to the interval of s the
bounds leave, exactly as the library's closed form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = ["BoxSplit", "box_split"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class BoxSplit:
    """F (N, 4) [N, N, N, N m]; feasible (N,) bool; s (N,) the null-space parameter (F = F0 + s n);
    margin (N,) the smallest distance of any f_i to its bounds (negative where violated)."""

    F: Array
    feasible: NDArray[np.bool_]
    s: Array
    margin: Array


def box_split(J: ArrayLike, tau: ArrayLike, lo: ArrayLike, hi: ArrayLike, *,
              weights: ArrayLike | None = None) -> BoxSplit:
    """The ``exact`` split of N samples, each within its own bounds.

    Parameters
    ----------
    J : array, shape (N, 4, 3)             actuator Jacobians
    tau : array, shape (N, 3)              generalised forces [N m for angles, N for lengths]
    lo, hi : array, shape (N, 4)           per-sample force bounds [N, N, N, N m]
    weights : array, shape (4,), optional  diagonal of W (default ones)

    Where the bounds leave no s (or lo > hi), F is the split at the s where the two closest
    bounds cross (the least violation of the two) and ``feasible`` is False.
    """
    Jb = np.asarray(J, dtype=float)
    tb = np.asarray(tau, dtype=float)
    L, H = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    n_s = len(Jb)
    if Jb.shape != (n_s, 4, 3) or tb.shape != (n_s, 3) or L.shape != (n_s, 4) or H.shape != (n_s, 4):
        raise InputError(f"box_split needs J (N, 4, 3), tau (N, 3), lo and hi (N, 4); got {Jb.shape}, {tb.shape}, "
                         f"{L.shape}, {H.shape}")
    w = np.ones(4) if weights is None else np.asarray(weights, dtype=float).reshape(4)
    winv = 1.0 / w
    # F0 = W^-1 J (J^T W^-1 J)^-1 tau
    G = np.einsum("nia,i,nib->nab", Jb, winv, Jb)
    y = np.linalg.solve(G, tb[:, :, None])[:, :, 0]
    F0 = winv * np.einsum("nia,na->ni", Jb, y)
    # n: the cofactor null vector of J^T (n_i = (-1)^i det of J without row i), unit length
    n = np.stack([(-1) ** i * np.linalg.det(np.delete(Jb, i, axis=1)) for i in range(4)], axis=1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        a, b = (L - F0) / n, (H - F0) / n
    small = np.abs(n) < 1e-14
    a_lo = np.where(small, np.where(F0 >= L, -np.inf, np.inf), np.minimum(a, b))
    a_hi = np.where(small, np.where(F0 <= H, np.inf, -np.inf), np.maximum(a, b))
    s_lo, s_hi = a_lo.max(axis=1), a_hi.min(axis=1)
    ok = s_lo <= s_hi
    s = np.where(ok, np.clip(0.0, s_lo, s_hi), 0.5 * (np.clip(s_lo, -1e300, 1e300) + np.clip(s_hi, -1e300, 1e300)))
    s = np.where(np.isfinite(s), s, 0.0)
    F = F0 + s[:, None] * n
    margin = np.minimum(F - L, H - F).min(axis=1)
    return BoxSplit(F=F, feasible=ok & (margin >= -1e-9 * np.maximum(np.abs(H - L).max(axis=1), 1.0)), s=s,
                    margin=margin)
