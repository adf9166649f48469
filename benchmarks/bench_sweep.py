"""Parameter sweeps: what the parametric core costs per sample, and designs per second.

Run: ``python benchmarks/bench_sweep.py [--designs N] [--rate HZ] [--keep-cache]``

1. Per sample: the batch kinematics (``kinematics4``, the paper scenario at ``--rate``)
   on the baked compiled model core against the parametric compiled core, and on the
   baked SX graph against the parametric SX graph.
2. Designs per second for the ``peak-force`` metric on the paper scenario:
   - serial with a compiled core per design (what a sweep cost before the parametric
     core: every parameter set compiles its own library; 2 designs only),
   - serial on the parametric core (compiled once), and on the SX graphs,
   - a local Dask cluster of 1 and of 2 worker processes (the scaling; start-up timed apart).

Each sweep row is the best of two runs.

Everything compiles into a fresh temporary cache (unless ``--keep-cache``), so the
compile times are real.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
from common import add_quick, best_of, machine, report  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=80, help="designs of the parametric and Dask runs (default 80)")
    ap.add_argument("--rate", type=float, default=1000.0, help="samples per second of the task (default 1000)")
    ap.add_argument("--keep-cache", action="store_true", help="use the user's cache instead of a fresh one")
    add_quick(ap)
    args = ap.parse_args()
    if args.quick:  # few designs, a short task, the user's cache (benchmarks/run_all.py)
        args.designs, args.rate, args.keep_cache = min(args.designs, 4), min(args.rate, 100.0), True
    tmp = None
    if not args.keep_cache:
        tmp = tempfile.mkdtemp(prefix="rpm-casadi-bench-sweep-")
        os.environ["RPM_CASADI_CACHE"] = tmp
    os.environ.setdefault("RPM_CASADI_COMPILE", "1")
    try:
        run(args)
    finally:
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)


def run(args) -> None:

    import rpm_casadi as rc
    from rpm_casadi.codegen.core import core_kinematics_name, model_core
    from rpm_casadi.model.batch import FixedInputFunction, evaluate
    from rpm_casadi.model.dynamics import model_functions
    from rpm_casadi.model.parametric import parameter_vector, parametric_functions
    from rpm_casadi.sweep.evaluator import sweep_core

    print(f"machine: {machine()}")
    P = rc.DEFAULT_PARAMETERS
    traj = [m.sample(args.rate) for m in rc.paper_scenario()]
    n = sum(len(t.t) for t in traj)
    print(f"task: the paper scenario at {args.rate:g} Hz ({n} samples), metric peak-force (pinv)\n")

    t0 = time.perf_counter()
    core = sweep_core(True)
    t_pcore = time.perf_counter() - t0
    if not core.compiled:
        print("no C compiler: only the SX rows are meaningful")
    t0 = time.perf_counter()
    baked = model_core(P)
    t_baked = time.perf_counter() - t0
    print(f"compile (or load): parametric sweep core {t_pcore:.1f} s, baked model core of one parameter set "
          f"{t_baked:.1f} s\n")

    pv = parameter_vector(P)

    def ab(pairs, repeat: int) -> tuple[float, float]:
        """Baked and parametric us/sample over the scenario, timed alternately (best of ``repeat`` each)."""
        tb = tp = 0.0
        for t, fb, fp in pairs:
            k = len(t.t)
            b = lambda fb=fb, t=t, k=k: evaluate(fb, k, t.q, t.qd, t.qdd)  # noqa: E731
            p = lambda fp=fp, t=t, k=k: evaluate(fp, k, t.q, t.qd, t.qdd)  # noqa: E731
            b(), p()
            best_b = best_p = float("inf")
            for _ in range(repeat):
                best_b = min(best_b, best_of(b, 1))
                best_p = min(best_p, best_of(p, 1))
            tb, tp = tb + best_b, tp + best_p
        return tb / n * 1e6, tp / n * 1e6

    rows = []
    if baked is not None and core.compiled:
        pairs = [(t, baked[core_kinematics_name(t.mode.name, True)],
                  FixedInputFunction(core.kinematics(t.mode.name, True), pv)) for t in traj]
        rows.append(("compiled C", *ab(pairs, 30)))
    rows.append(("SX virtual machine", *ab([(t, model_functions(P, t.mode.name)["kinematics4"],
                                             FixedInputFunction(parametric_functions(t.mode.name)["kinematics4"], pv))
                                            for t in traj], 5)))
    print("| batch kinematics4 (both modes) | baked [us/sample] | parametric [us/sample] | parametric / baked |")
    print("| --- | ---: | ---: | ---: |")
    for name, b, p in rows:
        print(f"| {name} | {b:.2f} | {p:.2f} | {p / b:.2f} |")
        report(f"batch kinematics4 {name}, parametric core, per sample", p * 1e-6, baseline="baked core",
               baseline_s=b * 1e-6)

    print()
    designs_per_second(args)


def _spin(_: int) -> float:
    t0 = time.perf_counter()
    sum(i * i for i in range(4_000_000))
    return time.perf_counter() - t0


def parallel_control() -> float:
    """Throughput of two processes over one on the same pure-Python work (2.0 on two free cores)."""
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(2) as pool:
        pool.map(_spin, [0, 1])
        t0 = time.perf_counter()
        pool.map(_spin, [0])
        one = time.perf_counter() - t0
        t0 = time.perf_counter()
        pool.map(_spin, [0, 1])
        two = time.perf_counter() - t0
    return 2 * one / two


def designs_per_second(args) -> None:
    """The table of designs per second (see the module docstring)."""
    import numpy as np

    import rpm_casadi as rc
    from rpm_casadi.sweep import Execution, SweepOptions, dask_available, run_sweep
    from rpm_casadi.sweep.run import _local_client

    traj = [m.sample(args.rate) for m in rc.paper_scenario()]
    t0 = time.perf_counter()
    for a in (0.0851, 0.0852):  # each parameter set compiles its own baked model core
        rc.solve_trajectories(traj, params=rc.Parameters(a=a), compiled=True)
    results = [("serial, a compiled core per design", 2, time.perf_counter() - t0)]

    k = max(2, args.designs // 2)
    vary = {"a": f"0.08:0.10:{k}", "L": "0.32,0.34"}

    def timed(label, *, compiled, client=None) -> None:
        best = float("inf")
        for _ in range(2):  # best of two: the machine may be shared
            t0 = time.perf_counter()
            r = run_sweep(vary, metrics=["peak-force"], options=SweepOptions(rate=args.rate, compiled=compiled),
                          execution=Execution(client=client))
            best = min(best, time.perf_counter() - t0)
            assert np.all(r.table["status"] == "ok")
        results.append((label, len(r.table), best))

    timed("serial, parametric compiled core", compiled=True)
    timed("serial, parametric SX graphs", compiled=False)
    startup = {}
    if dask_available():
        for w in (1, 2):
            t0 = time.perf_counter()
            client, cluster = _local_client(w)
            try:
                startup[w] = time.perf_counter() - t0
                run_sweep({"a": "0.081,0.082"}, metrics=["peak-force"],
                          options=SweepOptions(rate=args.rate, compiled=True), execution=Execution(client=client))
                timed(f"local Dask cluster, {w} worker{'s' if w > 1 else ''} (started)", client=client,
                      compiled=True)
            finally:
                client.close()
                cluster.close()
    else:
        print("dask is not installed: no cluster rows (pip install 'rpm-casadi[sweep]')")
    base = results[0][1] / results[0][2]
    print("| run | designs | time [s] | designs/s | vs per-design compilation |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for label, n, dt in results:
        print(f"| {label} | {n} | {dt:.1f} | {n / dt:.2f} | {n / dt / base:.0f}x |")
        report(f"sweep: {label}, per design", dt / n, baseline=results[0][0] + ", per design",
               baseline_s=results[0][2] / results[0][1])
    print(f"\ncontrol: two pure-Python processes run {parallel_control():.2f}x as fast as one "
          "(the speed-up this machine offers now)")
    if len(startup) == 2:
        rate = {w: r[1] / r[2] for w, r in zip((1, 2), results[-2:], strict=True)}
        print(f"\nscaling 1 -> 2 workers: {rate[2] / rate[1]:.2f}x on {os.cpu_count()} cores; cluster start-up "
              f"{startup[1]:.1f} s (1 worker), {startup[2]:.1f} s (2 workers), not in the times above")

if __name__ == "__main__":
    main()
