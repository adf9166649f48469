"""Solve the paper scenario at 1 kHz: vectorised path against a per-sample loop.

Run: ``python benchmarks/bench_solve.py [--rate HZ] [--repeat N] [--quick]``

All paths run in this process on the same samples: the project's vectorised path
(``solve_trajectories``: one batched call for kinematics and tau, one for the split,
through CasADi's buffer interface) on the compiled C core and on the SX virtual
machine, and a plain Python loop of per-sample CasADi Function calls that return F.
Prints samples per second and the ratios, and checks that all give the same forces.
``--quick``: 200 Hz, 3 repeats.
"""

from __future__ import annotations

import argparse
import os
import sys

import casadi as ca
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from common import add_quick, best_of, machine, report  # noqa: E402

from rpm_casadi import DEFAULT_PARAMETERS, paper_scenario, solve_trajectories  # noqa: E402
from rpm_casadi.distribution import pinv_sx  # noqa: E402
from rpm_casadi.model import symbolic_model  # noqa: E402


def per_sample_function(mode: str) -> ca.Function:
    s = symbolic_model(DEFAULT_PARAMETERS, mode)
    w = ca.SX.sym("w", 4)
    return ca.Function(f"forces_{mode}", [s.q, s.qd, s.qdd, w], ca.cse([pinv_sx(s.J, s.tau, w)]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--repeat", type=int, default=5)
    add_quick(ap)
    args = ap.parse_args()
    if args.quick:
        args.rate, args.repeat = min(args.rate, 200.0), min(args.repeat, 3)

    trajs = [m.sample(args.rate) for m in paper_scenario()]
    n = sum(len(t) for t in trajs)
    solve_trajectories(trajs, compiled=True)  # build, compile and cache outside the timing
    solve_trajectories(trajs, compiled=False)
    t_vec = best_of(lambda: solve_trajectories(trajs, compiled=True), args.repeat)
    t_sx = best_of(lambda: solve_trajectories(trajs, compiled=False), args.repeat)

    fns = {t.mode.name: per_sample_function(t.mode.name) for t in trajs}
    w = np.ones(4)

    def loop():
        out = []
        for tr in trajs:
            f = fns[tr.mode.name]
            for k in range(len(tr)):
                out.append(np.asarray(f(tr.q[k], tr.qd[k], tr.qdd[k], w)).ravel())
        return np.array(out)

    t_loop = best_of(loop, max(1, args.repeat // 2))
    F_vec = np.vstack([s.F for s in solve_trajectories(trajs, compiled=True)])
    F_sx = np.vstack([s.F for s in solve_trajectories(trajs, compiled=False)])
    err = max(np.max(np.abs(loop() - F_vec)), np.max(np.abs(F_sx - F_vec)))

    print(f"machine: {machine()}")
    print(f"paper scenario at {args.rate:g} Hz: {n} samples; best of {args.repeat} runs")
    print(f"{'path':<46} {'time [ms]':>10} {'samples/s':>12} {'us/sample':>10}")
    for name, t in [("vectorised, compiled C core", t_vec), ("vectorised, SX virtual machine", t_sx),
                    ("per-sample loop of CasADi Function calls", t_loop)]:
        print(f"{name:<46} {t * 1e3:>10.2f} {n / t:>12.0f} {t / n * 1e6:>10.2f}")
    print(f"speed-up over the loop: compiled {t_loop / t_vec:.1f}x, SX {t_loop / t_sx:.1f}x; "
          f"max |dF| between paths {err:.2e}")
    base = "per-sample loop of CasADi Function calls, per sample"
    report(f"solve_trajectories, paper scenario at {args.rate:g} Hz, per sample, compiled", t_vec / n,
           baseline=base, baseline_s=t_loop / n, note=f"max |dF| {err:.1e}")
    report(f"solve_trajectories, paper scenario at {args.rate:g} Hz, per sample, SX", t_sx / n,
           baseline=base, baseline_s=t_loop / n)


if __name__ == "__main__":
    main()
