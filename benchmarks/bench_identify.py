"""Identification at scale: the regressor and the fit for 10^5 samples, in one run.

Run: ``python benchmarks/bench_identify.py [--samples N] [--mode M]``

- ``regressor``: ``Y(q, qd, qdd)``, shape (N, 3, 17), by the mapped CasADi Function (SX virtual machine);
- ``identify``: the whole fit of :func:`rpm_casadi.identify` on noisy synthetic data (regressor,
  Jacobians, whitening, base parameters by QR, weighted least squares with standard deviations,
  the residuals with the force predictions of the fitted model);
- the synthetic data themselves (``solve_trajectory`` of a parameter set unlike the defaults, SX
  virtual machine like the predictions of ``identify``), for scale.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from common import machine  # noqa: E402

import rpm_casadi as rc  # noqa: E402
from rpm_casadi.identification import identify, measurement, regressor  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--mode", default="1R2T")
    args = ap.parse_args()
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
    F = rc.solve_trajectory(mode, rc.Trajectory(mode, t, q, qd=qd, qdd=qdd), params=true, compiled=False).F
    t_data = time.perf_counter() - t0
    sigma = np.array([0.02, 0.02, 0.02, 0.002])
    data = measurement(mode, t, q, F=F + sigma * np.random.default_rng(0).standard_normal(F.shape), qd=qd, qdd=qdd)
    regressor(mode, q[:10], qd[:10], qdd[:10], params=P)  # build the graph once
    t0 = time.perf_counter()
    Y = regressor(mode, q, qd, qdd, params=P)
    t_reg = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = identify(mode, data)
    t_fit = time.perf_counter() - t0
    print(f"{mode}, {N} samples: regressor {Y.shape} {t_reg:.2f} s ({1e6 * t_reg / N:.1f} us/sample); "
          f"identify {t_fit:.2f} s ({1e6 * t_fit / N:.1f} us/sample); synthetic data (solve_trajectory) "
          f"{t_data:.2f} s")
    print(f"base parameters {res.base.count}, residual RMS {np.array2string(res.fit.residual_rms, precision=4)} "
          f"against noise {np.array2string(res.fit.noise, precision=4)}")


if __name__ == "__main__":
    main()
