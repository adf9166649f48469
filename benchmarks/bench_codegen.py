"""The compiled core against the SX virtual machine, from C and from Python, in one run.

Run: ``python benchmarks/bench_codegen.py [--calls N]``

- C: ns per call of the exported functions in a C loop (the generated file compiled
  with the package's flags, -std=c99 -Wall -Wextra -O2, linked statically);
- Python, one sample: the SX Function called with numpy arrays, the compiled
  Function called the same way, the compiled Function through the buffer interface,
  and ForceController (__call__ with copies in, step() on its own buffers);
- batches: samples per second for the paper scenario at 1 kHz, compiled against SX.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import timeit
from functools import partial

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from common import add_quick, best_of, machine, report  # noqa: E402

from rpm_casadi import DEFAULT_PARAMETERS, ForceController, ForceSplit, Mechanism, paper_scenario, solve_trajectories  # noqa: E402  # noqa: E402
from rpm_casadi.codegen.build import CFLAGS, compiler_identity, find_compiler  # noqa: E402
from rpm_casadi.codegen.core import model_core  # noqa: E402
from rpm_casadi.codegen.functions import export_functions  # noqa: E402
from rpm_casadi.codegen.source import generate_sources  # noqa: E402

C_LOOP = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "rpm_casadi_gen.h"
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
#define BENCH(NAME, NIN) do { \
  casadi_int iw[64]; static casadi_real w[8192]; double acc = 0, t0; long k; \
  const casadi_real* arg[8] = {q, qd, qdd, W, lo, hi}; casadi_real* res[8] = {f, aux}; \
  for (k = 0; k < 1000; k++) NAME(arg, res, iw, w, 0); \
  t0 = now(); \
  for (k = 0; k < N; k++) { q[0] = q0 + 1e-9 * (k % 64); NAME(arg, res, iw, w, 0); acc += f[0]; } \
  printf("%s %.1f %g\n", #NAME, (now() - t0) / N * 1e9, acc); } while (0)
int main(int argc, char** argv) {
  long N = argc > 1 ? atol(argv[1]) : 1000000;
  double q[3] = {0.1, -0.02, 0.25}, qd[3] = {0.1, 0.01, 0}, qdd[3] = {1, 0, 0}, W[4] = {1, 1, 1, 1};
  double lo[4] = {-2.45, -2.45, -2.45, -2.45}, hi[4] = {2.45, 2.45, 2.45, 2.45}, f[4], aux[4], q0 = 0.1;
  BENCH(rpm_forces_1r2t, 4); BENCH(rpm_forces_bounded_1r2t, 6); BENCH(rpm_forces_zero_reaction_1r2t, 3);
  q[1] = 0.1; BENCH(rpm_forces_2r1t, 4); BENCH(rpm_forces_bounded_2r1t, 6); BENCH(rpm_inverse_dynamics_2r1t, 3);
  { /* forward kinematics from encoders: d of a pose, started 1 mm / 1 mrad away (the previous sample) */
    casadi_int iw[64]; static casadi_real w[8192]; double d[4], p[3] = {0.1, -0.02, 0.25}, g[3], out[3], r, t0;
    double acc = 0; long k; const casadi_real* ai[1] = {p}; casadi_real* ri[1] = {d};
    const casadi_real* af[2] = {d, g}; casadi_real* rf[2] = {out, &r};
    rpm_ik_1r2t(ai, ri, iw, w, 0);
    g[0] = p[0] + 1e-3; g[1] = p[1] + 1e-3; g[2] = p[2] - 1e-3;
    t0 = now();
    for (k = 0; k < N; k++) { rpm_ik_1r2t(ai, ri, iw, w, 0); acc += d[0]; }
    printf("rpm_ik_1r2t %.1f %g\n", (now() - t0) / N * 1e9, acc);
    t0 = now();
    for (k = 0; k < N; k++) { g[0] = p[0] + 1e-3 + 1e-9 * (k % 64); rpm_fk_1r2t(af, rf, iw, w, 0); acc += out[0]; }
    printf("rpm_fk_1r2t %.1f %g\n", (now() - t0) / N * 1e9, acc + r);
  }
  return 0;
}
"""


def c_loop(calls: int) -> dict[str, float]:
    cc = find_compiler()
    c_text, h_text = generate_sources(DEFAULT_PARAMETERS)
    with tempfile.TemporaryDirectory() as tmp:
        for name, text in (("rpm_casadi_gen.c", c_text), ("rpm_casadi_gen.h", h_text),
                           ("loop.c", C_LOOP.replace("#include <time.h>", "#include <time.h>\n#include <stdlib.h>"))):
            with open(os.path.join(tmp, name), "w") as fh:
                fh.write(text)
        exe = os.path.join(tmp, "loop")
        subprocess.run([cc, *CFLAGS, "loop.c", "rpm_casadi_gen.c", "-o", exe, "-lm"], cwd=tmp, check=True)
        out = subprocess.run([exe, str(calls)], capture_output=True, text=True, check=True).stdout
    return {line.split()[0]: float(line.split()[1]) for line in out.splitlines()}


def per_call(fn, number=20000) -> float:
    return min(timeit.repeat(fn, number=number, repeat=3)) / number


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=1_000_000)
    add_quick(ap)
    args = ap.parse_args()
    if args.quick:  # fewer calls (benchmarks/run_all.py)
        args.calls = min(args.calls, 100_000)
    cc = find_compiler()
    print(f"machine: {machine()}")
    print(f"compiler: {compiler_identity(cc)}; flags {' '.join(CFLAGS)}")
    print("\nC loop (static link), ns per call:")
    loop = c_loop(args.calls)
    for name, ns in loop.items():
        print(f"  {name:<32} {ns:8.1f}")
    mech = Mechanism("1R2T", compiled=True)
    d0 = mech.ik(np.array([0.1, -0.02, 0.25]))
    guess = np.array([0.101, -0.019, 0.249])
    t_fk = per_call(lambda: mech.fk(d0, guess), 200)
    print(f"  Mechanism.fk one sample (its compiled fast path, screened): {t_fk * 1e6:.1f} us; rpm_fk_1r2t in C is "
          f"{t_fk / (loop['rpm_fk_1r2t'] * 1e-9):.0f}x faster, {loop['rpm_fk_1r2t'] / loop['rpm_ik_1r2t']:.1f}x "
          "rpm_ik_1r2t")
    report("rpm_fk_1r2t in a C loop (6 Gauss-Newton steps), per call", loop["rpm_fk_1r2t"] * 1e-9,
           baseline="Mechanism.fk, one sample", baseline_s=t_fk,
           note=f"rpm_ik_1r2t {loop['rpm_ik_1r2t']:.0f} ns")

    q, qd, qdd, w = np.array([0.1, -0.02, 0.25]), np.array([0.1, 0.01, 0]), np.array([1.0, 0, 0]), np.ones(4)
    sx = next(f for f in export_functions(DEFAULT_PARAMETERS) if f.name() == "rpm_forces_1r2t")
    ext = model_core(DEFAULT_PARAMETERS)["rpm_forces_1r2t"]
    buf, run = ext.buffer()
    F, tau = np.zeros(4), np.zeros(3)
    for i, a in enumerate((q, qd, qdd, w)):
        buf.set_arg(i, memoryview(a))
    buf.set_res(0, memoryview(F))
    buf.set_res(1, memoryview(tau))
    ctrl = ForceController(Mechanism("1R2T", compiled=True))
    ctrl_x = ForceController(Mechanism("1R2T", compiled=True), ForceSplit("exact", fmin=-2.45, fmax=2.45))
    rows = [("SX Function call (numpy in, DM out)", per_call(lambda: sx(q, qd, qdd, w), 2000)),
            ("compiled Function call (numpy in, DM out)", per_call(lambda: ext(q, qd, qdd, w), 5000)),
            ("compiled, buffer interface (evaluate only)", per_call(run, 200000)),
            ("ForceController(...)(q, qd, qdd)", per_call(lambda: ctrl(q, qd, qdd), 100000)),
            ("ForceController.step() (own buffers)", per_call(ctrl.step, 200000)),
            ("ForceController exact (q, qd, qdd)", per_call(lambda: ctrl_x(q, qd, qdd), 100000)),
            ("ForceController exact .step()", per_call(ctrl_x.step, 200000))]
    base = rows[0][1]
    print("\nPython, one sample of rpm_forces_1r2t (last two: rpm_forces_bounded_1r2t), us per call "
          "(ratio to the SX call):")
    for name, t in rows:
        print(f"  {name:<44} {t * 1e6:9.3f}   {base / t:8.1f}x")
        report(f"rpm_forces_1r2t one sample: {name}", t, baseline="SX Function call", baseline_s=base)

    trajs = [m.sample(1000) for m in paper_scenario()]
    n = sum(len(t) for t in trajs)
    print(f"\nbatches: paper scenario at 1 kHz ({n} samples), solve_trajectories, samples/s:")
    res = {}
    for method, kw in (("pinv", {}), ("exact", dict(fmin=-2.45, fmax=2.45))):
        for compiled in (False, True):
            split = ForceSplit(method, **kw)
            solve_trajectories(trajs, compiled=compiled, split=split)
            solve = partial(solve_trajectories, trajs, compiled=compiled, split=split)
            res[method, compiled] = best_of(solve, 3)
        ctrl_b = ForceController(Mechanism("1R2T", compiled=True), ForceSplit(method, **kw))
        tb = best_of(partial(ctrl_b.batch, trajs[0].q, trajs[0].qd, trajs[0].qdd), 3)
        n1 = len(trajs[0])
        print(f"  {method:<6} SX {n / res[method, False]:10.0f}   compiled {n / res[method, True]:10.0f}   "
              f"({res[method, False] / res[method, True]:.1f}x)   ForceController.batch (1R2T) {n1 / tb:10.0f}")
        report(f"solve_trajectories {method}, per sample, compiled", res[method, True] / n,
               baseline="the same on the SX virtual machine", baseline_s=res[method, False] / n)


if __name__ == "__main__":
    main()
