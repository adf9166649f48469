"""The Mechanism API per call and per batch sample, against the same work in a C loop, in one run.

Run: ``python benchmarks/bench_api.py [--calls N]``

- C: ns per call of the exported functions (the generated file compiled with the
  package's flags, linked statically, called in a loop);
- one sample (1R2T, q = (0.1, -0.02, 0.25)): ``Mechanism.ik``, ``jacobian``,
  ``inverse_dynamics`` and ``forces`` (pinv) on the generic path (the baseline: the
  checks and CasADi calls of a batch of one, on the SX graphs), on the fast path with
  the SX virtual machine, and on the fast path with the compiled core;
- batches: ``solve_trajectories`` on the paper scenario at 1 kHz, us per sample, SX
  against compiled, with the C loop's ``rpm_forces`` for scale (which computes less:
  no base-coordinate forces, no reaction, no checks).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import timeit

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from common import best_of, machine  # noqa: E402

from rpm_casadi import DEFAULT_PARAMETERS, Mechanism, paper_scenario, solve_trajectories  # noqa: E402
from rpm_casadi.codegen.build import CFLAGS, compiler_identity, find_compiler  # noqa: E402
from rpm_casadi.codegen.source import generate_sources  # noqa: E402

C_LOOP = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "rpm_casadi_gen.h"
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
#define BENCH(NAME) do { \
  casadi_int iw[64]; static casadi_real w[8192]; double acc = 0, t0; long k; \
  const casadi_real* arg[8] = {q, qd, qdd, W}; casadi_real* res[8] = {f, aux}; \
  for (k = 0; k < 1000; k++) NAME(arg, res, iw, w, 0); \
  t0 = now(); \
  for (k = 0; k < N; k++) { q[0] = q0 + 1e-9 * (k % 64); NAME(arg, res, iw, w, 0); acc += f[0]; } \
  printf("%s %.1f %g\n", #NAME, (now() - t0) / N * 1e9, acc); } while (0)
int main(int argc, char** argv) {
  long N = argc > 1 ? atol(argv[1]) : 1000000;
  double q[3] = {0.1, -0.02, 0.25}, qd[3] = {0.1, 0.01, 0}, qdd[3] = {1, 0, 0}, W[4] = {1, 1, 1, 1};
  double f[16], aux[16], q0 = 0.1;
  BENCH(rpm_ik_1r2t); BENCH(rpm_jacobian_1r2t); BENCH(rpm_inverse_dynamics_1r2t); BENCH(rpm_forces_1r2t);
  return 0;
}
"""


def c_loop(calls: int) -> dict[str, float]:
    """ns per call of each benchmarked exported function, from a C loop."""
    cc = find_compiler()
    c_text, h_text = generate_sources(DEFAULT_PARAMETERS)
    with tempfile.TemporaryDirectory() as tmp:
        for name, text in (("rpm_casadi_gen.c", c_text), ("rpm_casadi_gen.h", h_text), ("loop.c", C_LOOP)):
            with open(os.path.join(tmp, name), "w") as fh:
                fh.write(text)
        exe = os.path.join(tmp, "loop")
        subprocess.run([cc, *CFLAGS, "loop.c", "rpm_casadi_gen.c", "-o", exe, "-lm"], cwd=tmp, check=True)
        out = subprocess.run([exe, str(calls)], capture_output=True, text=True, check=True).stdout
    return {line.split()[0]: float(line.split()[1]) for line in out.splitlines()}


def per_call(fn, number: int) -> float:
    """Best time of one call [s] (best of 5 repeats of ``number`` calls)."""
    fn()
    return min(timeit.repeat(fn, number=number, repeat=5)) / number


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=1_000_000, help="calls of each function in the C loop")
    args = ap.parse_args()
    cc = find_compiler()
    print(f"machine: {machine()}")
    print(f"compiler: {compiler_identity(cc)}; flags {' '.join(CFLAGS)}")
    print(f"load average at start: {os.getloadavg()[0]:.2f} (wall times grow with other work on the machine)")
    c = c_loop(args.calls)

    q, qd, qdd = np.array([0.1, -0.02, 0.25]), np.array([0.1, 0.01, 0.0]), np.array([1.0, 0.0, 0.0])
    generic = Mechanism("1R2T", compiled=False)
    generic._fast = None  # the generic path of one sample: the baseline
    fast_sx = Mechanism("1R2T", compiled=False)
    fast_c = Mechanism("1R2T", compiled=True)
    fast_c.load_compiled()
    fast_c.forces(np.array([q, q]), np.array([qd, qd]), np.array([qdd, qdd]))  # loads the split core too
    assert fast_c.uses_compiled()
    calls = [("ik", "rpm_ik_1r2t", lambda m: m.ik(q)),
             ("jacobian", "rpm_jacobian_1r2t", lambda m: m.jacobian(q)),
             ("inverse_dynamics", "rpm_inverse_dynamics_1r2t", lambda m: m.inverse_dynamics(q, qd, qdd)),
             ("forces (pinv)", "rpm_forces_1r2t", lambda m: m.forces(q, qd, qdd))]
    print("\none sample, us per call (ratio: baseline / this); C loop in ns:")
    print(f"  {'call':<18} {'generic (SX)':>13} {'fast SX':>9} {'ratio':>7} {'fast C':>9} {'ratio':>7} "
          f"{'C loop':>9} {'fast C / C':>11}")
    for name, cname, f in calls:
        tg = per_call(lambda f=f: f(generic), 2000)
        ts = per_call(lambda f=f: f(fast_sx), 20000)
        tc = per_call(lambda f=f: f(fast_c), 50000)
        print(f"  {name:<18} {tg * 1e6:13.2f} {ts * 1e6:9.2f} {tg / ts:6.1f}x {tc * 1e6:9.2f} {tg / tc:6.1f}x "
              f"{c[cname]:7.1f}ns {tc * 1e9 / c[cname]:10.0f}x")

    trajs = [m.sample(1000) for m in paper_scenario()]
    n = sum(len(t) for t in trajs)
    print(f"\nbatches: solve_trajectories, paper scenario at 1 kHz ({n} samples), us per sample:")
    times = {}
    for compiled in (False, True):
        solve_trajectories(trajs, compiled=compiled)
        times[compiled] = best_of(lambda compiled=compiled: solve_trajectories(trajs, compiled=compiled), 5) / n
    print(f"  SX virtual machine {times[False] * 1e6:8.3f}   compiled {times[True] * 1e6:8.3f}   "
          f"({times[False] / times[True]:.1f}x)   C loop rpm_forces_1r2t {c['rpm_forces_1r2t'] / 1e3:8.3f}")


if __name__ == "__main__":
    main()
