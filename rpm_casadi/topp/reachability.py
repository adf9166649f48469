"""TOPP-RA reachability analysis with every 2-variable LP solved exactly in closed form.

Stage k (interval [s_k, s_{k+1}], Delta_k = s_{k+1} - s_k) has the unknowns
``(u_k, x_k) = (sddot, sdot^2)``, ``x_{k+1} = x_k + 2 Delta_k u_k``, and linear rows
``alpha u + beta x <= gamma``. The force rows come in opposite pairs (facets j and
j + 6), so each pair has one row with ``alpha >= 0`` (an upper bound on u) and one
with ``alpha <= 0`` (a lower bound).

**Controllable sets** ``K_k = [0, hi_k]`` (the x from which the end can be reached at
rest), backwards from ``K_K = {0}``: x is in K_k when some u satisfies the rows and
``0 <= x + 2 Delta u <= hi_{k+1}``. Eliminating u (Fourier-Motzkin: every upper row
against every lower row, the two transition rows included) gives linear conditions
on x alone, exactly. All of them but one family do not depend on hi_{k+1}; they are
computed for every stage at once, vectorised:

- upper row i against lower row j: ``(alpha_i beta_j - alpha_j beta_i) x <= alpha_i gamma_j - alpha_j gamma_i``,
- upper row i against ``x_{k+1} >= 0``: ``(2 Delta beta_i - alpha_i) x <= 2 Delta gamma_i``,
- the actuator speeds ``x <= xv_k`` and a cap ``x <= x_cap`` (keeps x finite where no
  bound limits it);

their minimum S_k is found without forming every pair: Newton's method on the width of
u's interval, exact in a few vectorised steps (see :func:`static_bounds`). The one
family left, lower row j against ``x_{k+1} <= hi_{k+1}``, is
``(2 Delta beta_j - alpha_j) x <= 2 Delta gamma_j - alpha_j hi_{k+1}``: with
``alpha_j <= 0`` an increasing affine function of hi_{k+1}. So the backward pass is
``hi_k = min(S_k, min_j (W_kj hi_{k+1} + V_kj))``, a minimum of a few affine functions
per stage after dominated lines are pruned: one scalar loop over the stages (a few
multiply-adds each), the only sequential part.

With the static load feasible at every gridpoint (all ``gamma >= 0``), ``(u, x) = (0, 0)``
satisfies every row, so 0 is in every K_k and conditions bounding x from below are
never binding: only upper bounds on x are kept.

**Forward pass** from ``x_0 = 0``: the largest u keeping ``x_{k+1}`` in K_{k+1},
``x_{k+1} = min(hi_{k+1}, min_i (x_k + 2 Delta (gamma_i - beta_i x_k) / alpha_i))`` over
the upper rows (rows with alpha below ``1e-9`` of the stage's largest are bounds on
x alone, already in K_k).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["ForwardLines", "StageRows", "backward_pass", "forward_lines", "forward_pass", "forward_sweep",
           "max_velocity_curve", "split_general", "split_rows", "stage_rows", "static_bounds"]

#: A pair condition with a coefficient of x below this (relative) counts as not bounding x.
EPS_COEF = 1e-12
#: Upper rows with alpha below this fraction of the stage's largest do not bound u in the forward pass.
EPS_ALPHA = 1e-9
#: The bound on |u| (relative to the stage's alphas) of the inert rows that pad rows without a partner.
X_INERT = 1e30

#: Rows ``(a, b, c)`` of shape (K + 1, m) each.
GeneralRows = tuple[NDArray, NDArray, NDArray]
#: One half of split rows: ``(a, b, g, index)``, arrays of shape (K, m).
Half = tuple[NDArray, NDArray, NDArray, NDArray]


@dataclass(frozen=True)
class StageRows:
    """Rows ``alpha u + beta x <= gamma`` of K stages, split into upper (alpha >= 0) and lower bounds on u.

    aU, bU, gU, iU : arrays, shape (K, mU); iU is the row's index among the stage's rows.
    aL, bL, gL, iL : arrays, shape (K, mL).
    """

    aU: NDArray
    bU: NDArray
    gU: NDArray
    iU: NDArray
    aL: NDArray
    bL: NDArray
    gL: NDArray
    iL: NDArray


def split_rows(alpha: NDArray, beta: NDArray, gamma: NDArray, *, offset: int = 0) -> tuple[Half, Half]:
    """Split rows with opposite pairs (j, j + 6) into the upper and the lower row of each pair.

    Returns ``(aU, bU, gU, iU), (aL, bL, gL, iL)``, each array of shape (K, 6); i is the
    row's index (plus ``offset``).
    """
    half = alpha.shape[1] // 2
    a1 = alpha[:, :half]
    up = a1 >= 0
    sgn = np.where(up, 1.0, -1.0)
    aU = np.abs(a1)
    bU = sgn * beta[:, :half]
    g1, g2 = gamma[:, :half], gamma[:, half:]
    idx = np.arange(half)[None, :] + offset
    iU = np.where(up, idx, idx + half)
    return (aU, bU, np.where(up, g1, g2), iU), (-aU, -bU, np.where(up, g2, g1), np.where(up, idx + half, idx))


def split_general(a: NDArray, b: NDArray, c: NDArray, *, scale: NDArray, offset: int = 0) -> tuple[Half, Half]:
    """Split rows without opposite partners into upper (a >= 0) and lower (a < 0) bounds on u.

    Every row takes one slot of each half; in the half it does not belong to, the slot holds an
    inert row ``+-scale u <= X_INERT scale`` (u within +-1e30: never binding, and no 0 * inf in the
    pair conditions). ``scale`` (K,) is the size of the stage's alphas. Returns two tuples of arrays
    of shape (K, m).
    """
    up = a >= 0
    sc = np.broadcast_to(scale[:, None], a.shape)
    big = X_INERT * sc
    idx = np.broadcast_to(np.arange(a.shape[1])[None, :] + offset, a.shape)
    U = (np.where(up, a, sc), np.where(up, b, 0.0), np.where(up, c, big), idx)
    L = (np.where(up, -sc, a), np.where(up, 0.0, b), np.where(up, big, c), idx)
    return U, L


def _alpha_scale(alpha: NDArray, general: GeneralRows | None) -> NDArray:
    """Per gridpoint, the largest |alpha| of all rows (1 where all are zero), shape (K + 1,)."""
    m = np.abs(alpha).max(axis=1) if alpha.shape[1] else np.zeros(len(alpha))
    if general is not None and general[0].shape[1]:
        m = np.maximum(m, np.abs(general[0]).max(axis=1))
    return np.where(m > 0, m, 1.0)


def _halves(force: GeneralRows, general: GeneralRows | None, scale: NDArray) -> tuple[Half, Half]:
    alpha, beta, gamma = force
    U, L = split_rows(alpha, beta, gamma)
    if general is None or general[0].shape[1] == 0:
        return U, L
    U2, L2 = split_general(*general, scale=scale, offset=alpha.shape[1])
    return (tuple(np.concatenate([p, q], axis=1) for p, q in zip(U, U2, strict=True)),  # type: ignore[return-value]
            tuple(np.concatenate([p, q], axis=1) for p, q in zip(L, L2, strict=True)))


def stage_rows(force: GeneralRows, ds: NDArray, *, scheme: str = "interpolation",
               general: GeneralRows | None = None) -> StageRows:
    """Rows of each stage from rows at the K + 1 gridpoints.

    ``force = (alpha, beta, gamma)``, each (K + 1, 12), are the force rows (opposite pairs j, j + 6);
    ``general`` optional rows ``(a, b, c)`` (K + 1, m) of the other constraints, with any signs.
    ``collocation``: stage k has gridpoint k's rows (on ``(u_k, x_k)``).
    ``interpolation``: also gridpoint k+1's rows on ``(u_k, x_{k+1} = x_k + 2 Delta u_k)``,
    i.e. ``(alpha + 2 Delta beta) u + beta x <= gamma``, so the bounds hold at both ends
    of every interval with the interval's own acceleration. Row index j of the second
    set is offset by the number of rows of the first.
    """
    if scheme not in ("collocation", "interpolation"):
        raise ValueError(f"unknown scheme {scheme!r}")
    alpha, beta, gamma = force
    scale = _alpha_scale(alpha, general)
    head = None if general is None else (general[0][:-1], general[1][:-1], general[2][:-1])
    U, L = _halves((alpha[:-1], beta[:-1], gamma[:-1]), head, scale[:-1])
    if scheme == "collocation":
        return StageRows(*U, *L)
    d2 = 2 * ds[:, None]
    tail = None if general is None else (general[0][1:] + d2 * general[1][1:], general[1][1:], general[2][1:])
    U2, L2 = _halves((alpha[1:] + d2 * beta[1:], beta[1:], gamma[1:]), tail, np.maximum(scale[1:], scale[:-1]))
    n = U[0].shape[1]
    U2 = (*U2[:3], U2[3] + n)
    L2 = (*L2[:3], L2[3] + n)
    return StageRows(*[np.concatenate([p, q], axis=1) for p, q in zip(U + L, U2 + L2, strict=True)])


def _bound(coef: NDArray, rhs: NDArray, thresh: NDArray | float) -> NDArray:
    """rhs / coef where coef bounds x from above (coef > thresh), else inf; rhs >= 0."""
    out = np.full(coef.shape, np.inf)
    np.divide(rhs, coef, out=out, where=coef > thresh)
    return out


def _scale(rows: StageRows) -> NDArray:
    """Per stage, the size of the products alpha beta (thresholds of the pair conditions), shape (K,)."""
    amax = np.maximum(np.abs(rows.aU).max(axis=1), np.abs(rows.aL).max(axis=1))
    bmax = np.maximum(np.abs(rows.bU).max(axis=1), np.abs(rows.bL).max(axis=1))
    return amax * bmax


def _pair_bounds(rows: StageRows, ds: NDArray, stop: bool = True) -> NDArray:
    """Smallest upper bound on x over every (upper, lower) row pair and every (upper, x_{k+1} >= 0) pair, (K,)."""
    aU, bU, gU = rows.aU[:, :, None], rows.bU[:, :, None], rows.gU[:, :, None]
    aL, bL, gL = rows.aL[:, None, :], rows.bL[:, None, :], rows.gL[:, None, :]
    coef = aU * bL
    coef -= aL * bU
    rhs = aU * gL
    rhs -= aL * gU
    thresh = (2 * EPS_COEF * _scale(rows))[:, None, None]
    pair = _bound(coef, rhs, thresh).min(axis=(1, 2))
    if not stop:
        return pair
    d2 = 2 * ds[:, None]
    stop = _bound(d2 * rows.bU - rows.aU, d2 * rows.gU, EPS_COEF * (d2 * np.abs(rows.bU) + rows.aU)).min(axis=1)
    return np.minimum(pair, stop)


def _u_bound(a: NDArray, b: NDArray, g: NDArray, x: NDArray, upper: bool) -> NDArray:
    """The bound ``(g - b x) / a`` each row puts on u at x (K,); +-inf for rows with a = 0."""
    num = g - b * x[:, None]
    out = np.where(num >= 0, np.inf if upper else -np.inf, -np.inf if upper else np.inf)
    np.divide(num, a, out=out, where=(a > 0) if upper else (a < 0))
    return out


def static_bounds(rows: StageRows, ds: NDArray, x_speed: NDArray, *, x_cap: float, iterations: int = 6) -> NDArray:
    """S_k: the upper bound on x_k from every condition that does not involve hi_{k+1}, shape (K,).

    The gamma must be >= 0 (static load feasible), so every right-hand side is >= 0.
    ``phi(x) = min_i ub_i(x) - max_j lb_j(x)`` (the width of u's interval, lower rows
    including ``x_{k+1} >= 0``) is concave and piecewise linear, ``phi(0) >= 0``, and S_k
    is its largest root (or the speed bound / cap). Newton's method from the right
    finds it exactly in a few steps: at X, the rows binding u there give a pair
    bound X' <= X that is still >= S_k; X' = X means X = S_k. Rows with alpha below
    ``EPS_ALPHA`` of the stage's largest bound x alone and set the start point (so
    that rounding at their bound cannot stall the steps). All stages step at once;
    any not settled after ``iterations`` steps take every pair.
    """
    K = len(ds)
    # Rows with (nearly) no u in them bound x alone: they go into the start point and
    # out of the u-bounds (an inert row gives u <= inf or u >= -inf).
    amax = np.maximum(rows.aU.max(axis=1), -rows.aL.min(axis=1))[:, None]
    pure_u, pure_l = rows.aU <= EPS_ALPHA * amax, -rows.aL <= EPS_ALPHA * amax
    x_pure = np.minimum(_bound(np.where(pure_u, rows.bU, 0.0), rows.gU, 0.0).min(axis=1),
                        _bound(np.where(pure_l, rows.bL, 0.0), rows.gL, 0.0).min(axis=1))
    U = np.stack([np.where(pure_u, 1.0, rows.aU), np.where(pure_u, 0.0, rows.bU),
                  np.where(pure_u, np.inf, rows.gU)], axis=2)  # (K, mU, 3)
    stop = np.stack([-2 * ds, -np.ones(K), np.zeros(K)], axis=1)[:, None, :]
    L = np.concatenate([np.stack([np.where(pure_l, -1.0, rows.aL), np.where(pure_l, 0.0, rows.bL),
                                  np.where(pure_l, np.inf, rows.gL)], axis=2), stop], axis=1)
    X = np.minimum(np.minimum(x_speed, x_cap), x_pure).astype(float)
    todo = np.arange(K)
    for _ in range(iterations):
        Ut, Lt, Xt = U[todo], L[todo], X[todo]
        n = np.arange(len(todo))
        i = np.argmin(_u_bound(Ut[..., 0], Ut[..., 1], Ut[..., 2], Xt, True), axis=1)
        j = np.argmax(_u_bound(Lt[..., 0], Lt[..., 1], Lt[..., 2], Xt, False), axis=1)
        ai, bi, gi = Ut[n, i].T
        aj, bj, gj = Lt[n, j].T
        coef = ai * bj - aj * bi
        with np.errstate(invalid="ignore"):  # an inert row against a real one: inf - inf
            rhs = ai * gj - aj * gi
        Xn = np.minimum(_bound(coef, np.where(np.isnan(rhs), np.inf, rhs),
                               EPS_COEF * (np.abs(ai * bj) + np.abs(aj * bi))), Xt)
        moved = Xn < Xt
        X[todo] = Xn
        todo = todo[moved]
        if todo.size == 0:
            return X
    sub = StageRows(*(v[todo] for v in (rows.aU, rows.bU, rows.gU, rows.iU, rows.aL, rows.bL, rows.gL, rows.iL)))
    X[todo] = np.minimum(_pair_bounds(sub, ds[todo]), np.minimum(x_speed[todo], x_cap))
    return X


def _envelope(c0: NDArray, c1: NDArray, xend: NDArray, ceiling: NDArray) -> tuple[list, list, list]:
    """The lines ``c0 + c1 x`` (K, m) whose minimum matters on [0, xend] (K,) below ``ceiling`` (K,).

    Dropped: lines above the ceiling at both ends, and lines that the lowest line at
    x = 0 or the lowest at x = xend undercuts at both ends (the minimum of lines is
    concave, so a line no lower at both ends is no lower anywhere in between).
    Returns the kept lines row by row, flattened (c0 list, c1 list), and the offsets
    (K + 1 list): row k's lines are ``[off[k], off[k + 1])``.
    """
    n = np.arange(len(c0))
    with np.errstate(invalid="ignore"):
        e = c0 + c1 * xend[:, None]
    keep = ~((c0 >= ceiling[:, None]) & (e >= ceiling[:, None])) & np.isfinite(c0)
    col = np.arange(c0.shape[1])[None, :]
    for i in (np.argmin(c0, axis=1), np.argmin(e, axis=1)):
        keep &= ~((c0[n, i][:, None] <= c0) & (e[n, i][:, None] <= e) & (col != i[:, None]))
    off = np.concatenate([[0], np.cumsum(keep.sum(axis=1))])
    return c0[keep].tolist(), c1[keep].tolist(), off.tolist()


def backward_pass(rows: StageRows, ds: NDArray, S: NDArray, *, x_end: float = 0.0) -> NDArray:
    """Upper ends hi_k of the controllable sets K_k = [0, hi_k], shape (K + 1,); hi_K = x_end."""
    d2 = 2 * ds[:, None]
    coef = d2 * rows.bL - rows.aL
    thresh = EPS_COEF * (d2 * np.abs(rows.bL) - rows.aL)
    W = np.zeros(coef.shape)
    np.divide(-rows.aL, coef, out=W, where=coef > thresh)
    V = _bound(coef, d2 * rows.gL, thresh)
    K = len(S)
    V_f, W_f, off = _envelope(V, W, np.append(S[1:], x_end), S)
    S_l = S.tolist()
    hi = [0.0] * (K + 1)
    y = hi[K] = float(x_end)
    for k in range(K - 1, -1, -1):
        h = S_l[k]
        for j in range(off[k], off[k + 1]):
            c = V_f[j] + W_f[j] * y
            if c < h:
                h = c
        hi[k] = y = h
    return np.array(hi)


@dataclass(frozen=True)
class ForwardLines:
    """The forward pass's lines of K stages: ``x_{k+1} = min(hi_{k+1}, min_l (c0_l + c1_l x_k))`` over the
    lines ``l`` in ``[off[k], off[k + 1])`` (the envelope that matters on ``[0, hi_k]``), then at least 0.

    c0, c1 : array, shape (L,)       the kept lines, stage by stage
    off : array of int64, shape (K + 1,)
    hi : array, shape (K + 1,)       the controllable sets' upper ends the lines were pruned against
    """

    c0: NDArray
    c1: NDArray
    off: NDArray
    hi: NDArray


def forward_lines(rows: StageRows, ds: NDArray, hi: NDArray) -> ForwardLines:
    """The lines of :func:`forward_pass` on the stages ``rows`` (K stages) against ``hi`` (K + 1,)."""
    a, b, g = rows.aU, rows.bU, rows.gU
    ok = a > EPS_ALPHA * np.maximum(a.max(axis=1), -rows.aL.min(axis=1))[:, None]
    d2 = 2 * ds[:, None]
    c0 = np.full(a.shape, np.inf)
    np.divide(d2 * g, a, out=c0, where=ok)
    c1 = np.zeros(a.shape)
    np.divide(d2 * b, a, out=c1, where=ok)
    c1 = np.where(ok, 1.0 - c1, 0.0)
    c0_f, c1_f, off = _envelope(c0, c1, hi[:-1], hi[1:])
    return ForwardLines(np.array(c0_f, dtype=float), np.array(c1_f, dtype=float), np.array(off, dtype=np.int64),
                        np.ascontiguousarray(hi, dtype=float))


def forward_sweep(lines: ForwardLines, *, x_start: float = 0.0, start: int = 0) -> NDArray:
    """The forward pass on precomputed lines from stage ``start`` on: x at gridpoints start..K, (K - start + 1,)."""
    c0_f, c1_f, off, hi_l = lines.c0.tolist(), lines.c1.tolist(), lines.off.tolist(), lines.hi.tolist()
    K = len(off) - 1
    x = [0.0] * (K - start + 1)
    xk = x[0] = float(x_start)
    for k in range(start, K):
        y = hi_l[k + 1]
        for j in range(off[k], off[k + 1]):
            c = c0_f[j] + c1_f[j] * xk
            if c < y:
                y = c
        x[k + 1 - start] = xk = y if y > 0.0 else 0.0
    return np.array(x)


def forward_pass(rows: StageRows, ds: NDArray, hi: NDArray, *, x_start: float = 0.0) -> NDArray:
    """The greedy forward pass: x_k (K + 1,), each step the largest u keeping x_{k+1} in K_{k+1}."""
    return forward_sweep(forward_lines(rows, ds, hi), x_start=x_start)


def max_velocity_curve(force: GeneralRows, x_speed: NDArray, *, general: GeneralRows | None = None) -> NDArray:
    """Largest x at each gridpoint for which some u satisfies that gridpoint's rows (K + 1,); inf if unbounded.

    ``force = (alpha, beta, gamma)`` (K + 1, 12) in opposite pairs, ``general`` other rows (K + 1, m).
    """
    U, L = _halves(force, general, _alpha_scale(force[0], general))
    r = StageRows(*U, *L)
    aU, bU, gU = r.aU[:, :, None], r.bU[:, :, None], r.gU[:, :, None]
    aL, bL, gL = r.aL[:, None, :], r.bL[:, None, :], r.gL[:, None, :]
    x = _bound(aU * bL - aL * bU, aU * gL - aL * gU, (2 * EPS_COEF * _scale(r))[:, None, None]).min(axis=(1, 2))
    return np.minimum(x, x_speed)
