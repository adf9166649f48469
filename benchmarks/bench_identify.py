"""Identification at scale: the regressor and the fit for 10^5 samples, in one run.

Run: ``python benchmarks/bench_identify.py [--samples N] [--mode M] [--quick]``

- ``regressor``: ``Y(q, qd, qdd)``, shape (N, 3, 17), by the mapped CasADi Function (SX virtual machine);
- ``identify``: the whole fit of :func:`rpm_casadi.identify` on noisy synthetic data (regressor,
  Jacobians, whitening, base parameters by QR, weighted least squares with standard deviations,
  the residuals with the force predictions of the fitted model);
- the synthetic data themselves (``solve_trajectory`` of a parameter set unlike the defaults, SX
  virtual machine like the predictions of ``identify``), for scale;
- ``drive fit``: motor torques of the example drives (rotor inertia and friction changed) from the same
  motion, then ``identify(..., drives=, fit="drives")`` (Jm, b, c with the masses held) and
  ``fit="all"`` (masses, inertias and the drive terms together).

Besides the human output, one ``BENCH`` row (:func:`common.report`) per item, per sample: the
regressor against one batch of ``Mechanism.inverse_dynamics`` on the same samples (SX virtual
machine, like the regressor), the fit and the drive fits against the ``solve_trajectory`` that
made their data. ``--quick``: 10^4 samples.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from common import add_quick, best_of, machine, report  # noqa: E402

import rpm_casadi as rc  # noqa: E402
from rpm_casadi.identification import identify, measurement, regressor  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--mode", default="1R2T")
    add_quick(ap)
    args = ap.parse_args()
    if args.quick:
        args.samples = min(args.samples, 10_000)
    N, mode = args.samples, args.mode
    P = rc.DEFAULT_PARAMETERS
    true = P.replace(m_platform=P.m_platform * 1.5, m_links=tuple(np.multiply(P.m_links, (0.6, 1.4, 1.45))))
    t = np.linspace(0.0, N / 1000.0, N)
    amp, w = np.array([0.1, 0.03, 0.02]), np.array([3.1, 4.3, 5.7])
    centre = np.array([0.05, -0.01, 0.24]) if mode == "1R2T" else np.array([0.05, 0.05, 0.24])
    ph = np.outer(t, w)
    q, qd, qdd = centre + amp * np.sin(ph), amp * w * np.cos(ph), -amp * w**2 * np.sin(ph)
    print(machine())
    t0 = time.perf_counter()
    traj = rc.Trajectory(mode, t, q, qd=qd, qdd=qdd)
    F = rc.solve_trajectory(mode, traj, params=true, compiled=False).F
    t_data = time.perf_counter() - t0
    t_solve = best_of(lambda: rc.solve_trajectory(mode, traj, params=true, compiled=False), 1)  # graphs built
    sigma = np.array([0.02, 0.02, 0.02, 0.002])
    data = measurement(mode, t, q, F=F + sigma * np.random.default_rng(0).standard_normal(F.shape), qd=qd, qdd=qdd)
    regressor(mode, q[:10], qd[:10], qdd[:10], params=P)  # build the graph once
    t0 = time.perf_counter()
    Y = regressor(mode, q, qd, qdd, params=P)
    t_reg = time.perf_counter() - t0
    mech = rc.Mechanism(mode, P, compiled=False)
    mech.inverse_dynamics(q[:10], qd[:10], qdd[:10])  # build the graph once
    t_id = best_of(lambda: mech.inverse_dynamics(q, qd, qdd), 1)
    t0 = time.perf_counter()
    res = identify(mode, data)
    t_fit = time.perf_counter() - t0
    print(f"{mode}, {N} samples: regressor {Y.shape} {t_reg:.2f} s ({1e6 * t_reg / N:.1f} us/sample); "
          f"identify {t_fit:.2f} s ({1e6 * t_fit / N:.1f} us/sample); synthetic data (solve_trajectory) "
          f"{t_data:.2f} s")
    print(f"one batch of Mechanism.inverse_dynamics (SX) on the same samples: {t_id:.2f} s; solve_trajectory "
          f"again (graphs built) {t_solve:.2f} s")
    report(f"regressor {mode}, batch of {N}, per sample, SX", t_reg / N,
           baseline="Mechanism.inverse_dynamics, same batch, per sample, SX", baseline_s=t_id / N,
           note=f"Y shape {Y.shape}")
    report(f"identify {mode} (inertial fit), {N} samples, per sample", t_fit / N,
           baseline="solve_trajectory (SX) of the synthetic data, graphs built, per sample", baseline_s=t_solve / N,
           note=f"{res.base.count} base parameters")
    print(f"base parameters {res.base.count}, residual RMS {np.array2string(res.fit.residual_rms, precision=4)} "
          f"against noise {np.array2string(res.fit.noise, precision=4)}")
    _drive_fit(mode, true, t, q, qd, qdd)


def _drive_fit(mode: str, true: rc.Parameters, t: np.ndarray, q: np.ndarray, qd: np.ndarray,
               qdd: np.ndarray) -> None:
    """The drive fit from motor torques: fit='drives' and fit='all', timed."""
    import dataclasses

    from rpm_casadi.drives import Drives, example_drives

    prior = example_drives()
    truth = Drives([dataclasses.replace(d, rotor_inertia=1.3 * d.rotor_inertia, viscous=2 * d.viscous,
                                        coulomb=0.5 * d.coulomb) for d in prior.drives])
    t0 = time.perf_counter()
    sol = rc.solve_trajectory(mode, rc.Trajectory(mode, t, q, qd=qd, qdd=qdd), params=true, compiled=False,
                              split=rc.ForceSplit("pinv", drives=truth))
    t_data = time.perf_counter() - t0
    assert sol.tm is not None
    tm = sol.tm + 2e-5 * np.random.default_rng(1).standard_normal(sol.tm.shape)
    data = measurement(mode, t, q, F=np.zeros_like(tm), tm=tm, qd=qd, qdd=qdd)
    for fit in ("drives", "all"):
        t0 = time.perf_counter()
        res = identify(mode, data, params=true, drives=prior, fit=fit)
        dt = time.perf_counter() - t0
        assert res.rotor_inertia is not None
        err = np.abs(res.rotor_inertia / truth.Jm - 1).max()
        print(f"drive fit ({fit}), {len(t)} samples: {dt:.2f} s ({1e6 * dt / len(t):.1f} us/sample); "
              f"largest relative Jm error {err:.2g}; torque data (solve_trajectory with drives) {t_data:.2f} s")
        report(f"identify {mode} fit={fit!r} (motor torques), {len(t)} samples, per sample", dt / len(t),
               baseline="solve_trajectory (SX, with drives, first call) of the torque data, per sample",
               baseline_s=t_data / len(t), note=f"largest relative Jm error {err:.2g}")


if __name__ == "__main__":
    main()
