"""Dynamic manipulability maps: the vectorised path against a per-pose loop of numpy SVDs.

Run: ``python benchmarks/bench_dme.py [--grid N] [--repeat R]``

For each operation mode, both paths run in this process on the same N x N grid
(default 201 x 201 at z = 230 mm, the default ranges):

- vectorised: :func:`rpm_casadi.analysis.dme_map`, one threaded, mapped CasADi call
  through the buffer interface for the reach and the Gram matrices of every pose,
  then one batched ``eigh`` per part in numpy;
- loop: a Python loop over the poses, one CasADi call per pose for J, K and M, then
  Eqs. (39)-(43) written out with ``numpy.linalg.pinv`` and ``svd`` per pose (and the
  forward map by one more SVD per part).

Prints the times, the ratio and the largest difference between the two paths.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from functools import partial

import casadi as ca
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from common import add_quick, best_of, machine, report  # noqa: E402

from rpm_casadi import DEFAULT_PARAMETERS  # noqa: E402
from rpm_casadi.analysis import RANK_RTOL, dme_function, dme_map  # noqa: E402
from rpm_casadi.model import symbolic_model  # noqa: E402
from rpm_casadi.model.batch import evaluate  # noqa: E402


def per_pose_function(mode: str) -> ca.Function:
    s = symbolic_model(DEFAULT_PARAMETERS, mode)
    return ca.Function(f"jkm_{mode}", [s.q], ca.cse([s.radicands, s.J, s.K, s.M]))


def loop(fn: ca.Function, q: np.ndarray) -> np.ndarray:
    """omega_R, omega_T, fwd_omega_R, fwd_omega_T per pose, shape (N, 4), one pose at a time."""
    out = np.full((len(q), 4), np.nan)
    for k, qk in enumerate(q):
        rad, J, K, M = (np.asarray(o) for o in fn(qk))
        if np.any(rad < 0):
            continue
        Jp = np.linalg.solve(J.T @ J, J.T)
        Mt = Jp.T @ M @ Jp
        for j, rows in enumerate((slice(0, 3), slice(3, 6))):
            P = K[rows]
            s = np.linalg.svd(Mt @ np.linalg.pinv(P @ Jp, rcond=RANK_RTOL), compute_uv=False)
            r = int(np.sum(s > RANK_RTOL * s[0]))
            f = np.linalg.svd(P @ np.linalg.solve(M, J.T), compute_uv=False)
            out[k, j], out[k, 2 + j] = s[0] / s[r - 1], f[0] / f[r - 1]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=201)
    ap.add_argument("--repeat", type=int, default=5)
    add_quick(ap)
    args = ap.parse_args()
    if args.quick:  # small maps, few repeats (benchmarks/run_all.py)
        args.grid, args.repeat = min(args.grid, 41), min(args.repeat, 2)

    print(f"machine: {machine()}; load average (1 min) at the start: {os.getloadavg()[0]:.2f}")
    print(f"{args.grid} x {args.grid} = {args.grid ** 2} poses per map at z = 230 mm; vectorised: best of "
          f"{args.repeat} runs, loop: one run")
    print(f"{'mode':<5} {'vectorised [ms]':>16} {'(CasADi part)':>14} {'loop [ms]':>11} {'us/pose vec':>12} "
          f"{'us/pose loop':>13} {'speed-up':>9} {'max |d omega|':>14}")
    for mode in ("1R2T", "2R1T"):
        dme_map(mode, grid=args.grid)  # build and cache the graphs outside the timing
        t_vec = best_of(partial(dme_map, mode, grid=args.grid), args.repeat)
        m = dme_map(mode, grid=args.grid)
        fn = dme_function(DEFAULT_PARAMETERS, mode, ("R", "T"))
        t_cas = best_of(partial(evaluate, fn, len(m.indices.q), m.indices.q), args.repeat)
        f_loop = per_pose_function(mode)
        t0 = time.perf_counter()
        ref = loop(f_loop, m.indices.q)
        t_loop = time.perf_counter() - t0
        ix = m.indices
        vec = np.column_stack([ix.omega_R, ix.omega_T, ix.rotational.fwd_omega, ix.translational.fwd_omega])
        err = np.nanmax(np.abs(vec - ref) / np.abs(ref))
        n = len(ix.q)
        print(f"{mode:<5} {t_vec * 1e3:>16.1f} {t_cas * 1e3:>14.1f} {t_loop * 1e3:>11.0f} {t_vec / n * 1e6:>12.2f} "
              f"{t_loop / n * 1e6:>13.1f} {t_loop / t_vec:>8.1f}x {err:>14.1e}")
        report(f"dme_map {mode}, grid {args.grid}, per pose", t_vec / n, baseline="per-pose loop, per pose",
               baseline_s=t_loop / n, note=f"max rel. diff {err:.1e}")
    print("(max |d omega| is relative, over omega_R, omega_T and the forward-map ratios)")


if __name__ == "__main__":
    main()
