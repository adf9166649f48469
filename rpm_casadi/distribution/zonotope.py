"""The feasible generalised-force set of the four bounded actuators: a zonotope in 3-D.

With ``tau = J^T F`` and ``fmin <= F <= fmax`` the reachable generalised forces form

    Z = { J^T F : fmin <= F <= fmax } = c + sum_i [-1/2, 1/2] g_i,

a zonotope with centre ``c = J^T (fmin + fmax) / 2`` and the four generators
``g_i = (fmax_i - fmin_i) J[i, :]`` (row i of J is actuator i's share of tau). In 3-D
every facet of Z is spanned by two independent generators, so its normal is their
cross product: the 6 generator pairs give 6 pairs of opposite facets, 12 in all.
With unit normal a_k the facet's offset is the support function

    b_k = a_k . c + sum_i |a_k . g_i| / 2,

and ``tau`` is in Z exactly when ``A tau <= b``. Some split of the forces lies within
the bounds if and only if tau is in Z: this is the exact condition for a redundantly
actuated mechanism, not a fixed split's.

Degenerate generators are handled: a pair of parallel generators (zero cross
product) gives no facet, its slots repeat another facet; where the generators span
less than 3-D (J^T of rank 2 or lower, or a zero range) the set is flat, and its
facets are the equality slabs along the missing directions plus the edges within
its span.

All functions are vectorised over N samples; numpy only.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.limits import check_bounds
from ..errors import InputError

__all__ = ["N_FACETS", "PAIRS", "contains", "facet_margin", "facet_normals", "finite_bounds", "margin",
           "zonotope_facets"]

#: Number of facet slots per sample (6 generator pairs x 2 opposite facets).
N_FACETS = 12

#: Generator pairs (i, j) whose cross product is the normal of facets k and k + 6.
PAIRS = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))

_I = np.array([p[0] for p in PAIRS])
_K = np.array([p[1] for p in PAIRS])

#: Relative size below which a cross product (or a triple product) counts as zero.
EPS_PARALLEL = 1e-12

#: Bounds of larger magnitude [N, N m] are numerically infinite (as :attr:`ForceSplit.INFINITE
#: <rpm_casadi.distribution.force_split.ForceSplit.INFINITE>`): their generators' products overflow.
HUGE_BOUND = 1e12


def finite_bounds(fmin: ArrayLike, fmax: ArrayLike) -> tuple[NDArray, NDArray]:
    """Bounds as two finite arrays of shape (4,) [N, N, N, N m] (one number or four each).

    Raises
    ------
    InputError
        A bound is missing or infinite (the zonotope, and the time-optimal
        parametrisation built on it, need finite fmin and fmax), beyond :data:`HUGE_BOUND`
        in magnitude (numerically infinite), NaN, or fmin > fmax.
    """
    if fmin is None or fmax is None:
        raise InputError("the feasible-force zonotope needs both fmin and fmax (one number or 4 numbers each); "
                         "the time-optimal parametrisation needs finite bounds")
    lo, hi = check_bounds(fmin, fmax)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise InputError(f"fmin and fmax must be finite, got fmin = {lo.tolist()}, fmax = {hi.tolist()}; "
                         "the feasible-force zonotope and the time-optimal parametrisation need finite bounds")
    if np.any(np.abs(lo) > HUGE_BOUND) or np.any(np.abs(hi) > HUGE_BOUND):
        raise InputError(f"fmin and fmax beyond {HUGE_BOUND:g} in magnitude are numerically infinite (got fmin = "
                         f"{lo.tolist()}, fmax = {hi.tolist()}); the feasible-force zonotope needs finite bounds "
                         "of a physical size")
    return lo, hi


def _as_jacobian(J: ArrayLike) -> tuple[NDArray, bool]:
    Ja = np.asarray(J, dtype=float)
    single = Ja.ndim == 2
    Jb = Ja[None] if single else Ja
    if Jb.ndim != 3 or Jb.shape[1:] != (4, 3):
        raise InputError(f"J must have shape (4, 3) or (N, 4, 3) (four actuators, three DOF), got {Ja.shape}")
    if not np.all(np.isfinite(Jb)):
        raise InputError("J has non-finite entries")
    return Jb, single


def _flat_normals(G: NDArray) -> NDArray:
    """Six facet normals (6, 3) (the other six are their opposites) of generators G (4, 3) spanning less than 3-D."""
    _, sv, Vt = np.linalg.svd(G)
    rank = int(np.sum(sv > 1e-10 * sv[0])) if sv[0] > 0 else 0
    normals = [Vt[k] for k in range(rank, 3)]  # equality slabs along the missing directions
    if rank == 2:
        for g in G:
            m = np.cross(Vt[2], g)
            nm = np.linalg.norm(m)
            if nm > 1e-10 * sv[0]:
                normals.append(m / nm)
    elif rank == 1:
        normals.append(Vt[0])
    out = np.array(normals[:6])
    return np.concatenate([out, np.repeat(out[:1], 6 - len(out), axis=0)])


def _cross_pairs(G: NDArray) -> NDArray:
    """Cross products g_i x g_j of the generator pairs PAIRS, shape (N, 6, 3)."""
    a, b = G[:, _I], G[:, _K]
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def facet_normals(Jb: NDArray, lo: NDArray, hi: NDArray, *, shrink: float = 0.0) -> tuple[NDArray, NDArray, NDArray]:
    """Unit normals of the first six facets of Z (the other six are their opposites), generators and centre.

    Parameters
    ----------
    Jb : array, shape (N, 4, 3)
    lo, hi : array, shape (4,), finite

    Returns
    -------
    normals : array, shape (N, 6, 3)
        Normal of generator pair ``PAIRS[k]`` (a degenerate pair repeats another normal).
    G : array, shape (N, 4, 3)
        Generators ``(1 - shrink) (hi_i - lo_i) J[i, :]``.
    c : array, shape (N, 3)
        Centre ``J^T (lo + hi) / 2``.
    """
    mid, rng = 0.5 * (lo + hi), (1.0 - shrink) * (hi - lo)
    G = rng[None, :, None] * Jb
    c = np.einsum("nij,i->nj", Jb, mid)
    X = _cross_pairs(G)
    gn = np.sqrt((G * G).sum(axis=2))  # (N, 4)
    xn = np.sqrt((X * X).sum(axis=2))
    valid = xn > EPS_PARALLEL * gn[:, _I] * gn[:, _K]
    # Full rank when some triple product is not negligible against its generators' norms.
    tri = (X[:, [0, 0, 1, 3]] * G[:, [2, 3, 3, 3]]).sum(axis=2)
    tref = gn[:, [0, 0, 0, 1]] * gn[:, [1, 1, 2, 2]] * gn[:, [2, 3, 3, 3]]
    full = np.any(np.abs(tri) > 1e-10 * tref, axis=1)
    if not valid.all():
        first = np.argmax(valid, axis=1)  # a valid pair of each full-rank sample
        idx = np.where(valid, np.arange(6)[None, :], first[:, None])
        X = np.take_along_axis(X, idx[:, :, None], axis=1)
        xn = np.take_along_axis(xn, idx, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        nrm = X / xn[:, :, None]
    for n in np.flatnonzero(~full):
        nrm[n] = _flat_normals(G[n])
    return nrm, G, c


def zonotope_facets(J: ArrayLike, fmin: ArrayLike, fmax: ArrayLike, *,
                    shrink: float = 0.0) -> tuple[NDArray, NDArray]:
    """Facets ``A tau <= b`` of ``Z = {J^T F : fmin <= F <= fmax}``.

    Parameters
    ----------
    J : array, shape (4, 3) or (N, 4, 3)
        Actuator Jacobian dd/dq.
    fmin, fmax : float or array of 4
        Finite bounds [N, N, N, N m].
    shrink : float in [0, 1)
        Shrink every range about its centre by this fraction first (the zonotope
        of ``mid -+ (1 - shrink) (fmax - fmin) / 2``).

    Returns
    -------
    A : array, shape (12, 3) or (N, 12, 3)
        Unit outward normals. Facets k and k + 6 are opposite (``A[k + 6] = -A[k]``)
        and belong to the generator pair ``PAIRS[k]``; a degenerate pair's slots
        repeat another facet.
    b : array, shape (12,) or (N, 12)
        Offsets, in the unit of tau along the normal.
    """
    Jb, single = _as_jacobian(J)
    lo, hi = finite_bounds(fmin, fmax)
    if not (0.0 <= shrink < 1.0):
        raise InputError(f"shrink must be in [0, 1), got {shrink!r}")
    nrm, G, c = facet_normals(Jb, lo, hi, shrink=shrink)
    d = np.einsum("nkj,nj->nk", nrm, c)
    h = 0.5 * np.abs(nrm @ G.transpose(0, 2, 1)).sum(axis=2)
    A = np.concatenate([nrm, -nrm], axis=1)
    b = np.concatenate([d + h, h - d], axis=1)
    return (A[0], b[0]) if single else (A, b)


def facet_margin(A: ArrayLike, b: ArrayLike, tau: ArrayLike) -> NDArray:
    """The facet margin ``m = min_k (b_k - a_k . tau)`` of tau against facets ``A tau <= b``.

    With unit normals: inside Z, m >= 0 is the Euclidean distance from tau to the
    boundary of Z (in generalised-force space, N m and N mixed as tau's components
    are). Outside, m < 0 and ``-m = max_k (a_k . tau - b_k)`` is the distance to the
    farthest violated facet plane: a lower bound of the distance to Z, equal to it
    when the nearest point of Z lies inside a facet (not on an edge or a vertex).

    Shapes: A (12, 3) or (N, 12, 3), b (12,) or (N, 12), tau (3,) or (N, 3) -> (N,) or scalar.
    """
    A, b, tau = np.asarray(A, dtype=float), np.asarray(b, dtype=float), np.asarray(tau, dtype=float)
    return np.min(b - np.einsum("...kj,...j->...k", A, tau), axis=-1)


def _tau(tau: ArrayLike, n: int, single: bool) -> NDArray:
    t = np.asarray(tau, dtype=float)
    tb = t[None] if t.ndim == 1 else t
    if tb.ndim != 2 or tb.shape[1] != 3 or (len(tb) != n and len(tb) != 1):
        raise InputError(f"tau must have shape (3,) or ({n}, 3), got {t.shape}")
    if not np.all(np.isfinite(tb)):
        raise InputError("tau has non-finite entries")
    return np.broadcast_to(tb, (n, 3))


def margin(J: ArrayLike, tau: ArrayLike, *, fmin: ArrayLike, fmax: ArrayLike) -> NDArray:
    """Facet margin (see :func:`facet_margin`) of tau against Z(J, fmin, fmax).

    Parameters
    ----------
    J : array, shape (4, 3) or (N, 4, 3)
    tau : array, shape (3,) or (N, 3) [N m for angles, N for lengths]
    fmin, fmax : float or array of 4, finite

    Returns
    -------
    float or array, shape (N,)
        Positive inside (the distance to the boundary), negative outside.
    """
    Jb, single = _as_jacobian(J)
    A, b = zonotope_facets(Jb, fmin, fmax)
    m = facet_margin(A, b, _tau(tau, len(Jb), single))
    return m[0] if single else m


def contains(J: ArrayLike, tau: ArrayLike, *, fmin: ArrayLike, fmax: ArrayLike, tol: float = 1e-9) -> NDArray:
    """Whether some F with ``fmin <= F <= fmax`` gives ``J^T F = tau``.

    ``tol`` is relative to the zonotope's size ``sum_i |g_i|``: tau counts as inside
    when its facet margin is at least ``-tol sum_i |g_i|``.

    Returns a bool, or an array of bool of shape (N,).
    """
    Jb, single = _as_jacobian(J)
    lo, hi = finite_bounds(fmin, fmax)
    A, b = zonotope_facets(Jb, lo, hi)
    size = np.linalg.norm((hi - lo)[None, :, None] * Jb, axis=2).sum(axis=1)
    ok = facet_margin(A, b, _tau(tau, len(Jb), single)) >= -tol * np.maximum(size, 1e-300)
    return ok[0] if single else ok
