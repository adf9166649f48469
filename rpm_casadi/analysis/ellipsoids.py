"""The two acceleration ellipsoids of one part (rotation or translation), batched numpy.

Notation (n coordinates, 4 actuators, k rows of the part): ``J`` (4, n) = dd/dq,
``M`` (n, n), ``P`` (k, n) the part of the platform map ``J_P`` (``J_P,R`` = rows 0-2,
``J_P,T`` = rows 3-5 of the twist map K), ``W = (J^T J)^-1``, ``J+ = W J^T`` (n, 4).
Velocity and gravity terms are left out, so ``tau = M qdd = J^T F`` and ``a = P qdd``.

**Literal index** (Eqs. 39-43 as read in docs/model.md): ``M~ = J+^T M J+`` (4, 4),
``J~ = P J+`` (k, 4); the ellipsoid ``||M~ J~^+ a|| <= 1`` has the semi-axes
``1 / sigma_i`` of the nonzero singular values ``sigma_i`` of ``M~ J~^+`` (4, k), and
``omega = sigma_max / sigma_min`` over the nonzero ones.

**Forward map**: the accelerations reachable with ``||F|| <= 1`` are the image of the
unit ball under ``A = P M^-1 J^T`` (k, 4); its semi-axes are the nonzero singular
values of ``A``; ``fwd_omega`` is their ratio and Yoshikawa's measure
``volume = prod(semi-axes)`` (``sqrt(det(A A^T))`` where ``A`` has full row rank;
the r-dimensional volume of the ellipsoid is ``pi^(r/2) / Gamma(r/2 + 1) * volume``).

**Where they differ.** Both bound ``||F||`` for the minimum-norm force ``F = J+^T M qdd``
(``J^T F = tau``); they differ in which ``qdd`` they charge for an acceleration
``a = P qdd`` of the part. The forward map takes the cheapest one (least ``||F||``,
the motion of the other part left free): its ellipsoid is the shadow of the full
6-D ellipsoid on the part. The literal form takes the ``qdd`` of least actuator
acceleration ``||J qdd||`` (that is what ``J~^+`` picks) and charges its force. So the
literal ellipsoid lies inside the forward one, and the two are the same exactly when
both choices agree for every ``a``: when the row space ``S`` of ``P`` satisfies
``W S = (M W M)^-1 S``, i.e. ``(M W)^2 S = S``. That holds where ``P`` has full column
rank n (``S`` is everything: for the whole ``J_P`` of either mode), or where ``M`` is
proportional to ``J^T J``, or where ``M`` and ``J^T J`` both leave ``S`` invariant; it
does not hold for the rank-deficient parts of the operation modes (``J_P,T`` has rank
2 of 3 in both modes, ``J_P,R`` rank 1 in 1R2T and 2 in 2R1T).

**Computation.** With ``G = J~ J~^T = P W P^T``, ``H = J~ M~^2 J~^T = P W M W M W P^T`` and
``Q = A A^T = P M^-1 J^T J M^-1 P^T`` (k, k): ``G = U diag(lam) U^T``; the rank r counts
``lam_i > RANK_RTOL^2 lam_max`` (singular values of ``J~`` above ``RANK_RTOL`` times the
largest); ``J~^+ = J~^T U_r lam_r^-1 U_r^T``, so the nonzero ``sigma_i^2`` are the
eigenvalues of ``lam_r^-1 U_r^T H U_r lam_r^-1`` (r, r), and the squared forward
semi-axes those of ``U_r^T Q U_r`` (the range of ``A`` is the range of ``P``, spanned
by ``U_r``). Rows of ``P`` that are structurally zero are left out first (1R2T: the
rotation has one row, the translation two), so ``G`` is often 1x1 or 2x2: those are
decomposed in closed form, larger ones by one batched LAPACK ``eigh``; no loop over poses.
Mixed units: ``F`` holds N and N m, so the indices depend on that choice of units, as in the paper.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError

__all__ = ["RANK_RTOL", "EllipsoidPart", "part_from_grams", "part_from_matrices", "part_grams", "sym_eigh",
           "sym_eigvals"]

#: A singular value counts as nonzero if it exceeds RANK_RTOL times the largest of its matrix.
#: (The parts of the operation modes have singular values that are either exactly 0 or of
#: the order of the largest, so any tolerance between 1e-12 and 1e-3 gives the same ranks.)
RANK_RTOL = 1e-6


@dataclass(frozen=True, kw_only=True)
class EllipsoidPart:
    """Both ellipsoids of one part (rotation or translation) at N poses.

    Masked poses (see :class:`~rpm_casadi.analysis.indices.DmeIndices`) hold NaN in the
    float fields and 0 in ``rank``. Columns beyond the rank hold 0.

    Attributes
    ----------
    rank : array, shape (N,) int
        Rank of ``J~ = P J+`` (= rank of ``P`` and of ``M~ J~^+``).
    sigma : array, shape (N, k)
        Singular values of ``M~ J~^+``, largest first [F per unit acceleration:
        N or N m per rad/s^2 (rotation) or per m/s^2 (translation)].
    axes : array, shape (N, k)
        Semi-axes ``1 / sigma`` of the literal ellipsoid (Eq. 41), largest first
        [rad/s^2 or m/s^2 per unit ``||F||``].
    omega : array, shape (N,)
        The index of Eq. 42/43: ``sigma_max / sigma_min`` over the nonzero values (1 for rank 1).
    fwd_axes : array, shape (N, k)
        Semi-axes of the forward-map ellipsoid: singular values of ``P M^-1 J^T``, largest first.
    fwd_omega : array, shape (N,)
        Their ratio, largest to smallest nonzero.
    volume : array, shape (N,)
        Yoshikawa's measure: the product of the nonzero forward semi-axes.
    """

    rank: np.ndarray
    sigma: np.ndarray
    axes: np.ndarray
    omega: np.ndarray
    fwd_axes: np.ndarray
    fwd_omega: np.ndarray
    volume: np.ndarray

    def masked(self, keep: np.ndarray) -> EllipsoidPart:
        """A copy with the poses where ``keep`` (N,) is False set to NaN (rank 0)."""
        def m(a: np.ndarray) -> np.ndarray:
            out = np.array(a, dtype=float)
            out[~keep] = np.nan
            return out

        return EllipsoidPart(rank=np.where(keep, self.rank, 0), sigma=m(self.sigma), axes=m(self.axes),
                             omega=m(self.omega), fwd_axes=m(self.fwd_axes), fwd_omega=m(self.fwd_omega),
                             volume=m(self.volume))


def _two_by_two(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    a, b, d = A[:, 0, 0], 0.5 * (A[:, 0, 1] + A[:, 1, 0]), A[:, 1, 1]
    big = 0.5 * (a + d) + np.hypot(0.5 * (a - d), b)
    with np.errstate(divide="ignore", invalid="ignore"):
        small = np.where(big > 0, (a * d - b * b) / big, 0.0)
    return a, b, d, np.column_stack([big, small])


def sym_eigvals(A: np.ndarray) -> np.ndarray:
    """Eigenvalues of symmetric matrices A (N, r, r), largest first, shape (N, r).

    Closed form for r = 1 and r = 2 (the smaller 2x2 eigenvalue from the determinant,
    so it keeps its relative accuracy); LAPACK ``eigvalsh`` otherwise.
    """
    r = A.shape[-1]
    if r == 1:
        return A[:, :, 0].copy()
    if r == 2:
        return _two_by_two(A)[3]
    return np.linalg.eigvalsh(0.5 * (A + np.swapaxes(A, 1, 2)))[:, ::-1]


def sym_eigh(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (N, r), largest first, and eigenvectors (N, r, r) as columns, of symmetric A (N, r, r).

    Closed form (a Jacobi rotation) for r <= 2; LAPACK ``eigh`` otherwise.
    """
    N, r = A.shape[0], A.shape[-1]
    if r == 1:
        return A[:, :, 0].copy(), np.ones((N, 1, 1))
    if r == 2:
        a, b, d, lam = _two_by_two(A)
        phi = 0.5 * np.arctan2(2 * b, a - d)            # direction of the larger eigenvalue
        c, s = np.cos(phi), np.sin(phi)
        U = np.stack([np.column_stack([c, s]), np.column_stack([-s, c])], axis=2)
        return lam, U
    lam, U = np.linalg.eigh(0.5 * (A + np.swapaxes(A, 1, 2)))
    return lam[:, ::-1], U[:, :, ::-1]


def _sandwich(U: np.ndarray, X: np.ndarray) -> np.ndarray:
    """U^T X U for batches U (N, k, r), X (N, k, k)."""
    return np.swapaxes(U, 1, 2) @ X @ U


def part_from_grams(G: np.ndarray, H: np.ndarray, Q: np.ndarray, rtol: float = RANK_RTOL,
                    width: int | None = None) -> EllipsoidPart:
    """Both ellipsoids of a part from its Gram matrices, each (N, k, k).

    ``G = P W P^T``, ``H = P W M W M W P^T``, ``Q = P M^-1 J^T J M^-1 P^T`` (see the module
    docstring). Rows of ``P`` that are zero may be left out of all three: they change
    nothing; ``width`` (>= k) then pads ``sigma``, ``axes`` and ``fwd_axes`` with zero
    columns to the full number of rows. Poses with non-finite entries come back NaN (rank 0).
    """
    if not (G.shape == H.shape == Q.shape and G.ndim == 3 and G.shape[1] == G.shape[2]):
        raise InputError(f"G, H, Q must be (N, k, k) of one shape, got {G.shape}, {H.shape}, {Q.shape}")
    if not (0 < rtol < 1):
        raise InputError(f"rank tolerance must be in (0, 1), got {rtol}")
    N, k = G.shape[0], G.shape[1]
    width = k if width is None else width
    if width < k:
        raise InputError(f"width {width} is less than the {k} rows of the Gram matrices")
    ok = np.isfinite(G).all(axis=(1, 2)) & np.isfinite(H).all(axis=(1, 2)) & np.isfinite(Q).all(axis=(1, 2))
    lam, U = sym_eigh(np.where(ok[:, None, None], G, np.eye(k)))
    top = lam[:, 0]
    rank = np.where(ok & (top > 0), (lam > (rtol * rtol) * top[:, None]).sum(axis=1), 0)

    sigma = np.zeros((N, width))
    fwd = np.zeros((N, width))
    for r in np.unique(rank[rank > 0]):
        idx = np.flatnonzero(rank == r)
        Ur = U[idx, :, :r]
        inv = 1.0 / lam[idx, :r]
        D = inv[:, :, None] * _sandwich(Ur, H[idx]) * inv[:, None, :]
        sigma[idx, :r] = np.sqrt(np.clip(sym_eigvals(D), 0.0, None))
        fwd[idx, :r] = np.sqrt(np.clip(sym_eigvals(_sandwich(Ur, Q[idx])), 0.0, None))

    valid = rank > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        last = np.maximum(rank - 1, 0)[:, None]
        s_min = np.take_along_axis(sigma, last, axis=1)[:, 0]
        f_min = np.take_along_axis(fwd, last, axis=1)[:, 0]
        omega = sigma[:, 0] / s_min
        fwd_omega = fwd[:, 0] / f_min
        inv_sigma = np.where(sigma > 0, 1.0 / sigma, 0.0)
        # Literal semi-axes, largest first: 1/sigma in reverse order over the nonzero ones.
        cols = np.arange(width)[None, :]
        src = np.where(cols < rank[:, None], rank[:, None] - 1 - cols, 0)
        axes = np.where(cols < rank[:, None], np.take_along_axis(inv_sigma, src, axis=1), 0.0)
        volume = np.prod(np.where(cols < rank[:, None], fwd, 1.0), axis=1)
    part = EllipsoidPart(rank=rank, sigma=sigma, axes=axes, omega=omega, fwd_axes=fwd,
                         fwd_omega=fwd_omega, volume=volume)
    return part.masked(valid)


def part_grams(J: np.ndarray, M: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Gram matrices ``G, H, Q`` (N, k, k) from J (N, 4, n), M (N, n, n), P (N, k, n)."""
    JTJ = np.swapaxes(J, 1, 2) @ J
    W = np.linalg.inv(JTJ)
    Minv = np.linalg.inv(M)
    PT = np.swapaxes(P, 1, 2)
    return P @ W @ PT, P @ (W @ M @ W @ M @ W) @ PT, P @ (Minv @ JTJ @ Minv) @ PT


def part_from_matrices(J: ArrayLike, M: ArrayLike, P: ArrayLike, rtol: float = RANK_RTOL) -> EllipsoidPart:
    """Both ellipsoids of the part ``P`` from plain matrices (any mechanism).

    Parameters
    ----------
    J : array, shape (N, m, n)
        Actuator Jacobian dd/dq, full column rank n (m >= n actuators).
    M : array, shape (N, n, n)
        Mass matrix, symmetric positive definite.
    P : array, shape (N, k, n)
        The part of the platform map (e.g. ``J_P,R`` or ``J_P,T``, or the whole ``J_P``).
    """
    J, M, P = (np.asarray(x, dtype=float) for x in (J, M, P))
    if J.ndim != 3 or M.shape != (J.shape[0], J.shape[2], J.shape[2]) or P.ndim != 3 or P.shape[::2] != J.shape[::2]:
        raise InputError(f"expected J (N, m, n), M (N, n, n), P (N, k, n); got {J.shape}, {M.shape}, {P.shape}")
    if not (np.isfinite(J).all() and np.isfinite(M).all() and np.isfinite(P).all()):
        raise InputError("J, M and P must be finite")
    return part_from_grams(*part_grams(J, M, P), rtol=rtol)
