"""Time per sample of every distribution method, vectorised and one sample at a time.

Run: ``python benchmarks/bench_methods.py [--rate HZ] [--single N] [--bound F]``

The paper scenario is sampled at ``--rate`` (default 1 kHz, 10002 samples); the
kinematic state (J, tau, J4, tau4, grad g) is computed once outside the timing,
so the figures are for the force split alone. Bounds are ``-F .. F`` on all four
actuators (default 2.5, active on part of the scenario). Each ``qp:`` backend is
reported with its ratio to ``exact``, which solves the same problem.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from functools import partial

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from common import add_quick, best_of, machine, report  # noqa: E402

from rpm_casadi import (  # noqa: E402
    ForceSplit,  # noqa: E402
    Mechanism,
    paper_scenario,
)
from rpm_casadi.mechanism import KinematicState, available_methods, distribute_state  # noqa: E402


def _slice(st: KinematicState, k: int) -> KinematicState:
    return KinematicState(q4=st.q4[k:k + 1], d=st.d[k:k + 1], J=st.J[k:k + 1], tau=st.tau[k:k + 1],
                          J4=st.J4[k:k + 1], tau4=st.tau4[k:k + 1], grad_g=st.grad_g[k:k + 1])


def _distribute_all(states: list[KinematicState], method: str, compiled: bool, kw: dict) -> list:
    return [distribute_state(s, split=ForceSplit(method, **kw), compiled=compiled) for s in states]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--single", type=int, default=300, help="samples timed one at a time")
    ap.add_argument("--bound", type=float, default=2.5)
    add_quick(ap)
    args = ap.parse_args()
    if args.quick:  # a coarser scenario, fewer single calls (benchmarks/run_all.py)
        args.rate, args.single = min(args.rate, 200.0), min(args.single, 40)
    trajs = [m.sample(args.rate) for m in paper_scenario()]
    states = [Mechanism(t.mode).state(t.q, t.qd, t.qdd) for t in trajs]
    n = sum(len(s) for s in states)
    kw = dict(fmin=-args.bound, fmax=args.bound)
    rows = {}
    for method in available_methods():
        for s in states:
            distribute_state(_slice(s, 0), split=ForceSplit(method, **kw))  # build and cache the graphs
        qp = method.startswith("qp:")
        for s in states:
            distribute_state(_slice(s, 0), split=ForceSplit(method, **kw), compiled=True)
        repeat = 1 if qp else 3
        t_vec = best_of(partial(_distribute_all, states, method, False, kw), repeat)
        t_c = best_of(partial(_distribute_all, states, method, True, kw), repeat)
        infeasible = sum(int((~distribute_state(s, split=ForceSplit(method, **kw)).feasible).sum()) for s in states)
        picks = [(s, k) for s in states for k in np.linspace(0, len(s) - 1, args.single // 2).astype(int)]
        t0 = time.perf_counter()
        for s, k in picks:
            distribute_state(_slice(s, k), split=ForceSplit(method, **kw), compiled=False)
        t_one = (time.perf_counter() - t0) / len(picks)
        rows[method] = (t_vec / n, t_one, infeasible, t_c / n)

    print(f"machine: {machine()}")
    print(f"paper scenario at {args.rate:g} Hz ({n} samples), bounds +-{args.bound:g} on f1-f4; "
          f"state precomputed; single = one distribute() call per sample")
    print(f"{'method':<14} {'SX us/sample':>13} {'compiled us/sample':>19} {'single us/call':>15} "
          f"{'ratio to exact':>15} {'infeasible':>11}")
    ex_vec, ex_one, _, _ = rows["exact"]
    for method, (tv, t1, bad, tc) in rows.items():
        ratio = f"{tv / ex_vec:.1f}x / {t1 / ex_one:.1f}x" if method.startswith("qp:") else ""
        print(f"{method:<14} {tv * 1e6:>13.2f} {tc * 1e6:>19.2f} {t1 * 1e6:>15.1f} {ratio:>15} {bad:>11d}")
        report(f"distribute_state {method}, per sample, compiled", tc, baseline="exact, SX, per sample",
               baseline_s=ex_vec, note=f"SX {tv * 1e6:.2f} us; {bad} infeasible")
    print("ratio to exact: SX vectorised / single. single: one distribute() call, SX virtual machine. "
          "qp: the solver runs per sample; 'compiled' affects only its closed-form parts.")


if __name__ == "__main__":
    main()
