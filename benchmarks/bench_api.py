"""The Mechanism API per call and per batch sample, against ForceController and the C loop, in one run.

Run: ``python benchmarks/bench_api.py [--calls N] [--quick]``

- C: ns per call of the exported functions (the generated file compiled with the
  package's flags, linked statically, called in a loop);
- one sample (1R2T, q = (0.1, -0.02, 0.25)): ``Mechanism.ik``, ``jacobian``,
  ``inverse_dynamics`` and ``forces`` (pinv) on the generic path (the checks and CasADi
  calls of a batch of one, on the SX graphs), on the fast path with the SX virtual machine,
  and on the fast path with the compiled core; the ratio to ``ForceController(...)(q, qd,
  qdd)`` on the compiled core, timed in the same process (issue 19's target: within 5x);
- forward kinematics ``Mechanism.fk(d)`` of that pose, one sample and a batch of 1000, on the fast
  path (``rpm_fk_1r2t`` compiled, screened) against the general path (the numpy Gauss-Newton over
  batched CasADi calls) timed in the same process, and against ``ForceController`` (one sample) and
  the C loop's ``rpm_fk_1r2t``;
- batches of 1000 samples: ``Mechanism.inverse_dynamics``, ``ik``, ``forces`` and
  ``solve_trajectories`` on the paper scenario at 1 kHz, us per sample, against
  ``ForceController.batch`` per sample (target: within 2x), with the C loop's
  ``rpm_forces`` for scale (which computes less: no base-coordinate forces, no reaction, no checks).

``--quick`` times fewer calls (for ``benchmarks/run_all.py``).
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
from common import add_quick, best_of, machine, report  # noqa: E402

from rpm_casadi import (  # noqa: E402
    DEFAULT_PARAMETERS,
    ForceController,
    Mechanism,
    paper_scenario,
    solve_trajectories,
)
from rpm_casadi.codegen.build import CFLAGS, compiler_identity, find_compiler  # noqa: E402
from rpm_casadi.codegen.source import generate_sources  # noqa: E402
from rpm_casadi.model.forward_kinematics import forward_kinematics  # noqa: E402

C_LOOP = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "rpm_casadi_gen.h"
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
/* NAME on the inputs A0, A1, ... (arg), nudging *X to X0 + 1e-9 (k % 64) each call so nothing is hoisted. */
#define BENCH_ON(NAME, X, X0, ...) do { \
  casadi_int iw[64]; static casadi_real w[8192]; double acc = 0, t0; long k; \
  const casadi_real* arg[8] = {__VA_ARGS__}; casadi_real* res[8] = {f, aux}; \
  for (k = 0; k < 1000; k++) NAME(arg, res, iw, w, 0); \
  t0 = now(); \
  for (k = 0; k < N; k++) { *(X) = (X0) + 1e-9 * (k % 64); NAME(arg, res, iw, w, 0); acc += f[0]; } \
  printf("%s %.1f %g\n", #NAME, (now() - t0) / N * 1e9, acc); } while (0)
#define BENCH(NAME) BENCH_ON(NAME, &q[0], q0, q, qd, qdd, W)
#define BENCH_FK(NAME) BENCH_ON(NAME, &g[0], 0.09, D, g)
int main(int argc, char** argv) {
  long N = argc > 1 ? atol(argv[1]) : 1000000;
  double q[3] = {0.1, -0.02, 0.25}, qd[3] = {0.1, 0.01, 0}, qdd[3] = {1, 0, 0}, W[4] = {1, 1, 1, 1};
  double f[16], aux[16], q0 = 0.1, D[4], g[3] = {0.09, -0.02, 0.25};
  { const casadi_real* arg[1] = {q}; casadi_real* res[1] = {D}; casadi_int iw[64]; static casadi_real w[8192];
    rpm_ik_1r2t(arg, res, iw, w, 0); }
  BENCH(rpm_ik_1r2t); BENCH(rpm_jacobian_1r2t); BENCH(rpm_inverse_dynamics_1r2t); BENCH(rpm_forces_1r2t);
  BENCH_FK(rpm_fk_1r2t);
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


def per_call(fn, number: int, repeat: int = 5) -> float:
    """Best time of one call [s] (best of ``repeat`` repeats of ``number`` calls)."""
    fn()
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def interleaved(fn, base, number: int, repeat: int = 9) -> tuple[float, float]:
    """Best time of one call [s] of ``fn`` and of ``base``, their repeats alternating (a shared machine's
    load then weighs on both alike)."""
    fn(), base()
    a, b = [], []
    for _ in range(repeat):
        a.append(timeit.timeit(fn, number=number))
        b.append(timeit.timeit(base, number=number))
    return min(a) / number, min(b) / number


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=1_000_000, help="calls of each function in the C loop")
    add_quick(ap)
    args = ap.parse_args()
    scale = 0.1 if args.quick else 1.0
    calls_c = min(args.calls, 100_000) if args.quick else args.calls
    cc = find_compiler()
    print(f"machine: {machine()}")
    print(f"compiler: {compiler_identity(cc)}; flags {' '.join(CFLAGS)}")
    print(f"load average at start: {os.getloadavg()[0]:.2f} (wall times grow with other work on the machine)")
    c = c_loop(calls_c)

    q, qd, qdd = np.array([0.1, -0.02, 0.25]), np.array([0.1, 0.01, 0.0]), np.array([1.0, 0.0, 0.0])
    generic = Mechanism("1R2T", compiled=False)
    generic._fast = None  # the generic path of one sample: the baseline
    fast_sx = Mechanism("1R2T", compiled=False)
    fast_c = Mechanism("1R2T", compiled=True)
    fast_c.load_compiled()
    fast_c.forces(np.array([q, q]), np.array([qd, qd]), np.array([qdd, qdd]))  # loads the split core too
    assert fast_c.uses_compiled()
    ctrl = ForceController(fast_c)
    assert ctrl.backend == "compiled C"
    t_ctrl = per_call(lambda: ctrl(q, qd, qdd), int(200_000 * scale), 7)
    calls = [("ik", "rpm_ik_1r2t", lambda m: m.ik(q)),
             ("jacobian", "rpm_jacobian_1r2t", lambda m: m.jacobian(q)),
             ("inverse_dynamics", "rpm_inverse_dynamics_1r2t", lambda m: m.inverse_dynamics(q, qd, qdd)),
             ("forces (pinv)", "rpm_forces_1r2t", lambda m: m.forces(q, qd, qdd))]
    print(f"\none sample, us per call (speed-up: generic / this); ForceController call {t_ctrl * 1e6:.2f} us "
          "(timed again alternately with each fast C call for its ratio); C loop in ns:")
    print(f"  {'call':<18} {'generic (SX)':>13} {'fast SX':>9} {'speed-up':>8} {'fast C':>9} {'speed-up':>8} "
          f"{'/ control':>10} {'C loop':>9} {'fast C / C':>11}")
    for name, cname, f in calls:
        tg = per_call(lambda f=f: f(generic), int(2000 * scale))
        ts = per_call(lambda f=f: f(fast_sx), int(20000 * scale))
        tc, t_ctrl = interleaved(lambda f=f: f(fast_c), lambda: ctrl(q, qd, qdd), int(50_000 * scale))
        print(f"  {name:<18} {tg * 1e6:13.2f} {ts * 1e6:9.2f} {tg / ts:7.1f}x {tc * 1e6:9.2f} {tg / tc:7.1f}x "
              f"{tc / t_ctrl:9.2f}x {c[cname]:7.1f}ns {tc * 1e9 / c[cname]:10.0f}x")
        report(f"Mechanism.{name.split()[0]}, one sample, compiled", tc, baseline="ForceController call",
               baseline_s=t_ctrl, note="target: ratio < 5")
        report(f"Mechanism.{name.split()[0]}, one sample, generic path (SX)", tg,
               baseline="the same call on the fast path, compiled", baseline_s=tc)

    rng = np.random.default_rng(0)
    N = 1000
    Q = q + 0.01 * rng.standard_normal((N, 3))

    # Forward kinematics: the fast path (rpm_fk_1r2t, screened) against the general path, same process.
    d, D = fast_c.ik(q), fast_c.ik(Q)
    assert np.max(np.abs(fast_c.fk(d) - q)) < 1e-12 and np.max(np.abs(fast_c.fk(D) - Q)) < 1e-12
    tg = per_call(lambda: forward_kinematics(fast_c, d), int(2000 * scale), 3)
    tc, t_ctrl = interleaved(lambda: fast_c.fk(d), lambda: ctrl(q, qd, qdd), int(20_000 * scale))
    tb = best_of(lambda: fast_c.fk(D), 3 if args.quick else 7) / N
    tbg = best_of(lambda: forward_kinematics(fast_c, D), 3) / N
    print(f"\nforward kinematics Mechanism.fk(d), us (speed-up: general / fast): one sample general "
          f"{tg * 1e6:.1f}, fast C {tc * 1e6:.2f} ({tg / tc:.0f}x; {tc / t_ctrl:.2f}x the ForceController call; "
          f"C loop rpm_fk_1r2t {c['rpm_fk_1r2t']:.0f} ns); batch of {N} per sample: general {tbg * 1e6:.2f}, "
          f"fast C {tb * 1e6:.2f} ({tbg / tb:.1f}x)")
    report("Mechanism.fk, one sample, compiled", tc, baseline="ForceController call", baseline_s=t_ctrl,
           note="target: ratio < 5")
    report("Mechanism.fk, one sample, general path (numpy Gauss-Newton)", tg,
           baseline="the same call on the fast path, compiled", baseline_s=tc)
    report(f"Mechanism.fk, batch of {N}, per sample, compiled", tb,
           baseline="the general path (numpy Gauss-Newton)", baseline_s=tbg)
    V, A = np.tile(qd, (N, 1)), np.tile(qdd, (N, 1))
    rep = 3 if args.quick else 7
    t_cb = best_of(lambda: ctrl.batch(Q, V, A), rep) / N
    trajs = [m.sample(1000) for m in paper_scenario()]
    n = sum(len(t) for t in trajs)
    batches = [("inverse_dynamics", lambda: fast_c.inverse_dynamics(Q, V, A), N),
               ("ik", lambda: fast_c.ik(Q), N),
               ("forces (pinv)", lambda: fast_c.forces(Q, V, A), N),
               ("solve_trajectories", lambda: solve_trajectories(trajs, compiled=True), n)]
    print(f"\nbatches on the compiled core, us per sample; ForceController.batch of {N}: {t_cb * 1e6:.3f} us a sample "
          f"(for solve_trajectories: of each mode on the same samples); C loop rpm_forces_1r2t "
          f"{c['rpm_forces_1r2t'] / 1e3:.3f}")
    print(f"  {'call':<38} {'us/sample':>10} {'/ control batch':>16}")
    # solve_trajectories runs both modes (2R1T's model is the larger): its baseline is ForceController.batch
    # of each mode on the same samples
    ctrls = {tr.mode.name: ForceController(Mechanism(tr.mode, compiled=True)) for tr in trajs}
    t_cb_scenario = best_of(lambda: [ctrls[tr.mode.name].batch(tr.q, tr.qd, tr.qdd) for tr in trajs], rep) / n
    for name, f, size in batches:
        f()
        t = best_of(f, rep) / size
        base = t_cb_scenario if name == "solve_trajectories" else t_cb
        label = f"{name}, {size} samples" + (" (paper scenario)" if name == "solve_trajectories" else "")
        print(f"  {label:<38} {t * 1e6:10.3f} {t / base:15.2f}x")
        report(f"{name}, batch of {size}, per sample, compiled", t, baseline_s=base, note="target: ratio < 2",
               baseline="ForceController.batch per sample" + (", same samples" if base is t_cb_scenario else ""))
    solve_trajectories(trajs, compiled=False)
    t_sx = best_of(lambda: solve_trajectories(trajs, compiled=False), rep) / n
    print(f"  solve_trajectories on the SX virtual machine {t_sx * 1e6:8.3f} us a sample")
    report("solve_trajectories, per sample, SX virtual machine", t_sx, baseline="the same, compiled",
           baseline_s=best_of(lambda: solve_trajectories(trajs, compiled=True), rep) / n)


if __name__ == "__main__":
    main()
