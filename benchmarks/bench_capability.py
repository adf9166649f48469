"""Force-capability maps: the vectorised path against one LP per pose through qpsolvers.

Run: ``python benchmarks/bench_capability.py [--grid N] [--repeat R] [--sample K] [--solver S]``

For each operation mode, both paths run in this process on the same N x N grid
(default 201 x 201 at z = 230 mm, the default ranges, bounds -2.6 N .. 2.6 N and
-2.6 N m .. 2.6 N m):

- vectorised: :func:`rpm_casadi.capability_map`: one mapped CasADi call for J, M, G
  and the reach of every pose, then numpy for the 12 facets, the exact signed margin,
  accel_iso and the six per-coordinate accelerations;
- LP loop: what a per-pose analysis does (CASPR's wrench-feasibility test): per pose one
  CasADi call for J and G and one feasibility LP ``J^T F = G, fmin <= F <= fmax``
  through ``qpsolvers.solve_qp`` (default solver clarabel). It gives feasibility only.
  The loop runs on K poses drawn at random from the grid (default 600) and its time is
  extrapolated to the whole grid (per-pose cost x N^2), as printed.

Prints the times, the ratio and whether the two agree on feasibility at the sampled poses
(ties within 1e-7 N of the boundary excluded).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

import casadi as ca
import numpy as np
import qpsolvers

sys.path.insert(0, os.path.dirname(__file__))
from common import add_quick, best_of, machine, report  # noqa: E402

from rpm_casadi import DEFAULT_PARAMETERS, ForceSplit  # noqa: E402
from rpm_casadi.analysis import map_grid  # noqa: E402
from rpm_casadi.force_capability import (  # noqa: E402
    capability_from_terms,
    capability_map,
    rest_terms,
)
from rpm_casadi.model import symbolic_model  # noqa: E402

FMIN, FMAX = -2.6, 2.6
SPLIT = ForceSplit(fmin=FMIN, fmax=FMAX)


def per_pose_function(mode: str) -> ca.Function:
    s = symbolic_model(DEFAULT_PARAMETERS, mode)
    return ca.Function(f"jg_{mode}", [s.q], ca.cse([s.J, s.G]))


def lp_loop(fn: ca.Function, q: np.ndarray, solver: str) -> np.ndarray:
    """Feasibility of the static load per pose, one qpsolvers LP each."""
    lo, hi = np.full(4, FMIN), np.full(4, FMAX)
    P, c = np.zeros((4, 4)), np.zeros(4)
    out = np.zeros(len(q), dtype=bool)
    for k, qk in enumerate(q):
        J, G = (np.asarray(o) for o in fn(qk))
        x = qpsolvers.solve_qp(P, c, A=J.T, b=G.ravel(), lb=lo, ub=hi, solver=solver)
        out[k] = x is not None
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=201)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--sample", type=int, default=600)
    ap.add_argument("--solver", default="clarabel")
    add_quick(ap)
    args = ap.parse_args()
    if args.quick:  # small maps, few repeats (benchmarks/run_all.py)
        args.grid, args.repeat, args.sample = min(args.grid, 41), min(args.repeat, 2), min(args.sample, 60)
    warnings.filterwarnings("ignore")  # qpsolvers warns about a zero cost matrix

    print(f"machine: {machine()}; load average (1 min) at the start: {os.getloadavg()[0]:.2f}")
    print(f"{args.grid} x {args.grid} = {args.grid ** 2} poses per map at z = 230 mm, bounds {FMIN:g} .. {FMAX:g}; "
          f"vectorised: best of {args.repeat} runs; LP loop ({args.solver} through qpsolvers "
          f"{qpsolvers.__version__}): {args.sample} random poses, extrapolated to the grid")
    print(f"{'mode':<5} {'vectorised [ms]':>16} {'(CasADi part)':>14} {'(numpy part)':>13} {'LP loop [ms]':>13} "
          f"{'us/pose vec':>12} {'us/pose LP':>11} {'speed-up':>9} {'feasible':>9} {'agree':>7}")
    rng = np.random.default_rng(0)
    for mode in ("1R2T", "2R1T"):
        capability_map(mode, split=SPLIT, grid=args.grid)  # build and cache the graphs outside the timing
        t_vec = best_of(lambda: capability_map(mode, split=SPLIT, grid=args.grid), args.repeat)  # noqa: B023
        g = map_grid(mode, args.grid)
        t_cas = best_of(lambda: rest_terms(DEFAULT_PARAMETERS, mode, g.q), args.repeat)  # noqa: B023
        terms = rest_terms(DEFAULT_PARAMETERS, mode, g.q)
        t_np = best_of(lambda: capability_from_terms(g.mode, g.q, terms.J, terms.M, terms.G, FMIN, FMAX),  # noqa: B023
                       args.repeat)
        m = capability_map(mode, split=SPLIT, grid=args.grid)
        idx = rng.choice(len(g.q), size=min(args.sample, len(g.q)), replace=False)
        fn = per_pose_function(mode)
        t0 = time.perf_counter()
        lp = lp_loop(fn, g.q[idx], args.solver)
        t_lp = (time.perf_counter() - t0) / len(idx) * len(g.q)
        margin = m.values("margin")[idx]
        clear = np.abs(margin) > 1e-7
        agree = int(np.sum((lp == (margin >= 0))[clear]))
        n = len(g.q)
        print(f"{mode:<5} {t_vec * 1e3:>16.1f} {t_cas * 1e3:>14.1f} {t_np * 1e3:>13.1f} {t_lp * 1e3:>13.0f} "
              f"{t_vec / n * 1e6:>12.2f} {t_lp / n * 1e6:>11.1f} {t_lp / t_vec:>8.0f}x "
              f"{m.counts()['feasible'] / n:>8.1%} {agree:>3}/{int(clear.sum())}")
        report(f"capability_map {mode}, grid {args.grid}, per pose", t_vec / n,
               baseline=f"LP loop ({args.solver}) per pose", baseline_s=t_lp / n,
               note=f"agree {agree}/{int(clear.sum())}")
    print("(the LP loop answers feasibility only; the vectorised path also gives the exact margin, accel_iso and "
          "the per-coordinate accelerations)")


if __name__ == "__main__":
    main()
