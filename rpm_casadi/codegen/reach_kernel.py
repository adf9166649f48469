"""The C source of the time-optimal reachability passes (:mod:`rpm_casadi.topp.reachability`).

``rpm_reach_solve`` runs, per stage and in the same floating-point operations as the numpy code,
the static bounds S_k (Newton's method on the width of u's interval, all pairs where it has not
settled), the backward pass (the controllable sets' upper ends hi_k) and the greedy forward pass
(x_k). It skips the numpy code's pruning of lines that cannot be the minimum, which changes no
result beyond the last bit. Built once through the project's compile-and-cache path
(:func:`rpm_casadi.backend.library.compiled_source`); :mod:`rpm_casadi.topp.kernel` calls it.

``rpm_reach_force`` builds the stages' rows from the force rows alone (``stage_rows`` without
other constraints) and runs the same passes. Arrays are C-contiguous doubles: the upper rows
``aU, bU, gU`` (K, mU), the lower rows ``aL, bL, gL`` (K, mL), ``ds`` and ``x_speed`` (K,);
results ``S`` (K,), ``hi`` and ``x`` (K + 1,). Returns 0.

``rpm_reach_forward`` is the forward pass alone on precomputed lines
(:func:`rpm_casadi.topp.reachability.forward_lines`): from stage ``start`` on, ``x[k + 1 - start] =
max(min(hi[k + 1], min_l c0[l] + c1[l] x_k), 0)`` over the lines ``off[k] <= l < off[k + 1]``, in the
same floating-point operations as :func:`~rpm_casadi.topp.reachability.forward_sweep` (equal to the
last bit); ``off`` (K + 1,) int64, ``x`` (K - start + 1,). Returns 0.

``rpm_force_excess`` is the verification's force excess (:func:`rpm_casadi.topp.solve._force_excess`):
from the gridpoint rows ``alpha, beta, gamma, h`` (K + 1, m) at ``x`` (K + 1,) with each interval's ``u``
(K,), and the midpoint rows ``ma, mb, mg, mh`` (K, m) at ``xm``, ``um`` (K,), the relative facet slacks
at both ends and the middle of every interval, the smallest value on it of the quadratic through the
three, and ``max(-min, 0)`` over all: in the numpy code's floating-point operations (NaN if any is).
"""

from __future__ import annotations

__all__ = ["REACH_SOURCE"]

REACH_SOURCE = r"""
/* rpm-casadi: TOPP-RA reachability passes (mirror of rpm_casadi/topp/reachability.py). */
#pragma GCC optimize ("fp-contract=off")
#include <math.h>

#define EPS_COEF 1e-12
#define EPS_ALPHA 1e-9

static double bnd(double coef, double rhs, double thresh) { return coef > thresh ? rhs / coef : INFINITY; }
static double mn(double a, double b) { return b < a ? b : a; }

/* Every (upper, lower) pair and every (upper, x_{k+1} >= 0) pair of one stage. */
static double pair_bounds(long mU, long mL, const double* aU, const double* bU, const double* gU,
                          const double* aL, const double* bL, const double* gL, double d2) {
  double amax = 0.0, bmax = 0.0, best = INFINITY, thresh;
  long i, j;
  for (i = 0; i < mU; i++) { if (fabs(aU[i]) > amax) amax = fabs(aU[i]); if (fabs(bU[i]) > bmax) bmax = fabs(bU[i]); }
  for (j = 0; j < mL; j++) { if (fabs(aL[j]) > amax) amax = fabs(aL[j]); if (fabs(bL[j]) > bmax) bmax = fabs(bL[j]); }
  thresh = (2 * EPS_COEF) * (amax * bmax);
  for (i = 0; i < mU; i++)
    for (j = 0; j < mL; j++) {
      double coef = aU[i] * bL[j] - aL[j] * bU[i];
      double rhs = aU[i] * gL[j] - aL[j] * gU[i];
      best = mn(best, bnd(coef, rhs, thresh));
    }
  for (i = 0; i < mU; i++)
    best = mn(best, bnd(d2 * bU[i] - aU[i], d2 * gU[i], EPS_COEF * (d2 * fabs(bU[i]) + aU[i])));
  return best;
}

/* S_k of one stage: see static_bounds. */
static double static_bound(long mU, long mL, const double* aU, const double* bU, const double* gU,
                           const double* aL, const double* bL, const double* gL, double ds, double xs,
                           double x_cap, int iterations) {
  double amax = -INFINITY, xp = INFINITY, X;
  long i, j;
  int it;
  for (i = 0; i < mU; i++) if (aU[i] > amax) amax = aU[i];
  for (j = 0; j < mL; j++) if (-aL[j] > amax) amax = -aL[j];
  for (i = 0; i < mU; i++) xp = mn(xp, bnd(aU[i] <= EPS_ALPHA * amax ? bU[i] : 0.0, gU[i], 0.0));
  for (j = 0; j < mL; j++) xp = mn(xp, bnd(-aL[j] <= EPS_ALPHA * amax ? bL[j] : 0.0, gL[j], 0.0));
  X = mn(mn(xs, x_cap), xp);
  for (it = 0; it < iterations; it++) {
    double ai = 1.0, bi = 0.0, gi = INFINITY, aj = -2 * ds, bj = -1.0, gj = 0.0;
    double ub = INFINITY, lb = -INFINITY, coef, rhs, Xn;
    int first = 1;
    for (i = 0; i < mU; i++) {
      int pure = aU[i] <= EPS_ALPHA * amax;
      double a = pure ? 1.0 : aU[i], b = pure ? 0.0 : bU[i], g = pure ? INFINITY : gU[i];
      double num = g - b * X, v = a > 0 ? num / a : (num >= 0 ? INFINITY : -INFINITY);
      if (first || v < ub) { ub = v; ai = a; bi = b; gi = g; first = 0; }
    }
    first = 1;
    for (j = 0; j <= mL; j++) {
      int stop = j == mL, pure = !stop && -aL[j] <= EPS_ALPHA * amax;
      double a = stop ? -2 * ds : (pure ? -1.0 : aL[j]), b = stop ? -1.0 : (pure ? 0.0 : bL[j]);
      double g = stop ? 0.0 : (pure ? INFINITY : gL[j]);
      double num = g - b * X, v = a < 0 ? num / a : (num >= 0 ? -INFINITY : INFINITY);
      if (first || v > lb) { lb = v; aj = a; bj = b; gj = g; first = 0; }
    }
    coef = ai * bj - aj * bi;
    rhs = ai * gj - aj * gi;
    if (isnan(rhs)) rhs = INFINITY;
    Xn = mn(bnd(coef, rhs, EPS_COEF * (fabs(ai * bj) + fabs(aj * bi))), X);
    if (!(Xn < X)) return X;
    X = Xn;
  }
  return mn(pair_bounds(mU, mL, aU, bU, gU, aL, bL, gL, 2 * ds), mn(xs, x_cap));
}

int rpm_reach_solve(long K, long mU, long mL, const double* aU, const double* bU, const double* gU,
                    const double* aL, const double* bL, const double* gL, const double* ds,
                    const double* x_speed, double x_cap, int iterations, double x_start, double x_end,
                    double* S, double* hi, double* x) {
  long k, i, j;
  for (k = 0; k < K; k++)
    S[k] = static_bound(mU, mL, aU + k * mU, bU + k * mU, gU + k * mU, aL + k * mL, bL + k * mL, gL + k * mL,
                        ds[k], x_speed[k], x_cap, iterations);
  hi[K] = x_end;
  for (k = K - 1; k >= 0; k--) {
    const double *a = aL + k * mL, *b = bL + k * mL, *g = gL + k * mL;
    double d2 = 2 * ds[k], y = hi[k + 1], h = S[k];
    for (j = 0; j < mL; j++) {
      double coef = d2 * b[j] - a[j];
      if (coef > EPS_COEF * (d2 * fabs(b[j]) - a[j])) {
        double c = (d2 * g[j]) / coef + (-a[j] / coef) * y;
        if (c < h) h = c;
      }
    }
    hi[k] = h;
  }
  x[0] = x_start;
  for (k = 0; k < K; k++) {
    const double *a = aU + k * mU, *b = bU + k * mU, *g = gU + k * mU;
    double d2 = 2 * ds[k], amax = -INFINITY, y = hi[k + 1], xk = x[k];
    for (i = 0; i < mU; i++) if (a[i] > amax) amax = a[i];
    for (j = 0; j < mL; j++) if (-aL[k * mL + j] > amax) amax = -aL[k * mL + j];
    for (i = 0; i < mU; i++)
      if (a[i] > EPS_ALPHA * amax) {
        double c = (d2 * g[i]) / a[i] + (1.0 - (d2 * b[i]) / a[i]) * xk;
        if (c < y) y = c;
      }
    x[k + 1] = y > 0.0 ? y : 0.0;
  }
  return 0;
}
/* One set of stage rows from gridpoint rows g of m columns in opposite pairs (j, j + m/2): the upper and the lower
   row of each pair, as split_rows; shift moves the rows to (u_k, x_{k+1}) (the interpolation scheme's second set). */
static void split_pairs(long m, const double* al, const double* be, const double* ga, int shift, double d2,
                        double* aU, double* bU, double* gU, double* aL, double* bL, double* gL) {
  long half = m / 2, j;
  for (j = 0; j < half; j++) {
    double a1 = shift ? al[j] + d2 * be[j] : al[j];
    int up = a1 >= 0;
    aU[j] = fabs(a1);
    bU[j] = up ? be[j] : -be[j];
    gU[j] = up ? ga[j] : ga[j + half];
    aL[j] = -aU[j];
    bL[j] = -bU[j];
    gL[j] = up ? ga[j + half] : ga[j];
  }
}

/* The passes from the force rows alone: alpha, beta, gamma (K + 1, m) in opposite pairs (stage_rows without general
   rows, then rpm_reach_solve). interp: the interpolation scheme (stage rows of m columns), else collocation (m / 2).
   The stage rows are written to aU .. gL, each (K, m) or (K, m / 2). */
int rpm_reach_force(long K, long m, const double* alpha, const double* beta, const double* gamma, int interp,
                    const double* ds, const double* x_speed, double x_cap, int iterations, double x_start,
                    double x_end, double* aU, double* bU, double* gU, double* aL, double* bL, double* gL,
                    double* S, double* hi, double* x) {
  long k, half = m / 2, n = interp ? m : half;
  for (k = 0; k < K; k++) {
    long o = k * n;
    split_pairs(m, alpha + k * m, beta + k * m, gamma + k * m, 0, 0.0, aU + o, bU + o, gU + o, aL + o, bL + o, gL + o);
    if (interp)
      split_pairs(m, alpha + (k + 1) * m, beta + (k + 1) * m, gamma + (k + 1) * m, 1, 2 * ds[k], aU + o + half,
                  bU + o + half, gU + o + half, aL + o + half, bL + o + half, gL + o + half);
  }
  return rpm_reach_solve(K, n, n, aU, bU, gU, aL, bL, gL, ds, x_speed, x_cap, iterations, x_start, x_end, S, hi, x);
}

/* The facet-size floor of one set of rows' half-widths h (m): 1e-12 of the largest (solve._facet_size). */
static double size_floor(long m, const double* h) {
  double hmax = -INFINITY;
  long i;
  for (i = 0; i < m; i++) if (h[i] > hmax) hmax = h[i];
  return 1e-12 * (hmax > 1e-300 ? hmax : 1e-300);
}

/* The slack of row j relative to its facet size (solve._relative_slack). */
static double rel_slack(long j, const double* a, const double* b, const double* g, const double* h, double floor,
                        double x, double u) {
  return ((g[j] - a[j] * u) - b[j] * x) / (h[j] > floor ? h[j] : floor);
}

/* The verification's force excess: see the module doc (solve._force_excess, _quadratic_min). */
double rpm_force_excess(long K, long m, const double* alpha, const double* beta, const double* gamma,
                        const double* h, const double* ma, const double* mb, const double* mg, const double* mh,
                        const double* x, const double* u, const double* xm, const double* um) {
  double worst = INFINITY;
  long k, j;
  int nan = 0;
  for (k = 0; k < K; k++) {
    const double *a0 = alpha + k * m, *b0 = beta + k * m, *g0 = gamma + k * m, *h0 = h + k * m;
    const double *am = ma + k * m, *bm = mb + k * m, *gm = mg + k * m, *hm = mh + k * m;
    double f0 = size_floor(m, h0), f1 = size_floor(m, h0 + m), fm = size_floor(m, hm);
    for (j = 0; j < m; j++) {
      double r0 = rel_slack(j, a0, b0, g0, h0, f0, x[k], u[k]);
      double r1 = rel_slack(j, a0 + m, b0 + m, g0 + m, h0 + m, f1, x[k + 1], u[k]);
      double rm = rel_slack(j, am, bm, gm, hm, fm, xm[k], um[k]);
      double B = (4.0 * rm - 3.0 * r0) - r1, C = 2.0 * (r0 + r1) - 4.0 * rm;
      double lo = mn(mn(r0, r1), rm), v = lo;
      if (r0 != r0 || r1 != r1 || rm != rm) nan = 1;
      if (C > 0) {
        double t = -B / (2.0 * C), vertex = r0 - B * B / (4.0 * C);
        if (t > 0 && t < 1) v = mn(vertex, lo);
      }
      if (v < worst) worst = v;
    }
  }
  if (nan) return NAN;
  return -worst > 0.0 ? -worst : 0.0;
}

/* The forward pass on precomputed lines (forward_lines) from stage start on: x (K - start + 1). */
int rpm_reach_forward(long K, long start, const long long* off, const double* c0, const double* c1,
                      const double* hi, double x_start, double* x) {
  long k;
  long long l;
  double xk = x_start;
  x[0] = xk;
  for (k = start; k < K; k++) {
    double y = hi[k + 1];
    for (l = off[k]; l < off[k + 1]; l++) {
      double c = c0[l] + c1[l] * xk;
      if (c < y) y = c;
    }
    xk = y > 0.0 ? y : 0.0;
    x[k + 1 - start] = xk;
  }
  return 0;
}
"""
