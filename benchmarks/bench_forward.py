"""Forward kinematics, forward dynamics and the simulation helper: accuracy, convergence and time.

Run: ``RPM_CASADI_COMPILE=0 python benchmarks/bench_forward.py [--samples N]``

- forward kinematics: max |fk(ik(q)) - q| over N random reachable poses per mode, the
  fewest iterations that converge for every sample (from the default closed-form
  start and from the switch configuration), and the time per sample of the batch,
  next to Mechanism.ik on the same batch (the baseline);
- forward dynamics: max |qdd - qdd_ref| after inverse dynamics and the pinv split,
  time per sample next to inverse_dynamics on the same batch;
- simulation: RK4 on the paper quintic (0.5 s) for several step counts, the error
  against the quintic and the observed order; energy drift under F = 0.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from common import add_quick, best_of, machine, report  # noqa: E402

from rpm_casadi import ConvergenceError, Mechanism, WorkspaceError, paper_motion, simulate  # noqa: E402
from rpm_casadi.model import forward_dynamics, forward_kinematics  # noqa: E402

RANGES = {"1R2T": [(-0.35, 0.35), (-0.05, 0.05), (0.18, 0.30)],
          "2R1T": [(-0.35, 0.35), (-0.35, 0.35), (0.18, 0.30)]}


def poses(m: Mechanism, rng, n: int) -> np.ndarray:
    lo, hi = np.array(RANGES[m.mode.name]).T
    q = lo + (hi - lo) * rng.random((3 * n, 3))
    keep = []
    for row in q:
        try:
            m.check_reach(row)
            keep.append(row)
        except WorkspaceError:
            pass
    return np.array(keep[:n])


def fewest_iterations(m, d, guess) -> int:
    for k in range(1, 60):
        try:
            forward_kinematics(m, d, guess, max_iter=k)
            return k
        except ConvergenceError:
            continue
    return -1


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=2000)
    add_quick(ap)
    args = ap.parse_args()
    n = min(args.samples, 200) if args.quick else args.samples  # --quick: fewer poses (benchmarks/run_all.py)
    print(machine())
    rng = np.random.default_rng(1)
    for mode in ("1R2T", "2R1T"):
        m = Mechanism(mode)
        q = poses(m, rng, n)
        d = m.ik(q)
        err = np.max(np.abs(m.fk(d) - q))
        k_default = fewest_iterations(m, d, None)
        k_switch = fewest_iterations(m, d, [0.0, 0.0, 0.23])
        t_fk = best_of(lambda m=m, d=d: m.fk(d), 3) / len(q)
        t_ik = best_of(lambda m=m, q=q: m.ik(q), 3) / len(q)
        print(f"{mode} fk: {len(q)} poses, max |fk(ik(q)) - q| = {err:.2e}, iterations {k_default} "
              f"(default start) / {k_switch} (switch start), {t_fk * 1e6:.1f} us/sample "
              f"(ik {t_ik * 1e6:.2f} us/sample, ratio {t_fk / t_ik:.0f})")
        report(f"Mechanism.fk {mode}, batch of {len(q)}, per sample", t_fk, baseline="Mechanism.ik, the same batch",
               baseline_s=t_ik, note=f"max |fk(ik(q)) - q| {err:.1e}")
        qd, qdd = rng.normal(0, 0.5, q.shape), rng.normal(0, 3.0, q.shape)
        F = m.forces(q, qd, qdd)
        err = np.max(np.abs(forward_dynamics(m, q, qd, F) - qdd))
        t_fd = best_of(lambda m=m, q=q, qd=qd, F=F: forward_dynamics(m, q, qd, F), 3) / len(q)
        t_id = best_of(lambda m=m, q=q, qd=qd, qdd=qdd: m.inverse_dynamics(q, qd, qdd), 3) / len(q)
        print(f"{mode} forward dynamics: max |qdd - qdd_ref| = {err:.2e}, {t_fd * 1e6:.2f} us/sample "
              f"(inverse dynamics {t_id * 1e6:.2f} us/sample)")
        report(f"forward_dynamics {mode}, batch of {len(q)}, per sample", t_fd,
               baseline="Mechanism.inverse_dynamics, the same batch", baseline_s=t_id)
        motion = paper_motion(mode, duration=0.5)

        def feedforward(t, q_, qd_, m=m, motion=motion):
            a, b, c = motion.evaluate(t)
            return m.forces(a[0], b[0], c[0])

        errors = []
        for steps in (20, 40, 80, 160):
            t = np.linspace(0, motion.duration, steps + 1)
            sim = simulate(m, motion.start, feedforward, times=t)
            errors.append(np.max(np.abs(sim.q - motion.evaluate(t)[0])))
        orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
        print(f"{mode} RK4 on the paper quintic (0.5 s), 20/40/80/160 steps: max error "
              + ", ".join(f"{e:.2e}" for e in errors) + " ; order " + ", ".join(f"{o:.2f}" for o in orders))
    m = Mechanism("1R2T")
    t = np.linspace(0, 0.15, 151)
    for method in ("rk4", "cvodes"):
        sim = simulate(m, [0.05, 0.01, 0.25], lambda t, q, qd: np.zeros(4), times=t, qd0=[0.2, 0.05, 0.1],
                       integrator=method)
        T, U = m.energy(sim.q, sim.qd)
        print(f"F = 0, 0.15 s, {method}: max |E - E0| = {np.max(np.abs(T + U - T[0] - U[0])):.2e} J "
              f"(T changes by {np.ptp(T):.3f} J)")


if __name__ == "__main__":
    main()
