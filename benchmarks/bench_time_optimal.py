"""Time-optimal path parametrisation: rpm-casadi against toppra on the same path, dynamics and constraint.

Run: ``python benchmarks/bench_time_optimal.py [--bound F] [--grids 100 1000] [--repeat 5]``

Both solve the same problem: the paper's 1R2T segment (Eq. 37) and a 2R1T spline
through three waypoints, rest to rest, with every force split within ``-F..F``
(default 5, on all four actuators), the constraints at both ends of every grid
interval (toppra's ``Interpolation`` discretisation). toppra gets the project's own
dynamics and the same exact constraint: ``SecondOrderConstraint`` with
``inv_dyn(q, qd, qdd)`` = the model's tau and ``F(q) tau <= g(q)`` = the 12 facets of
the feasible-force zonotope, on a toppra path object wrapping our path. Its time
includes the dynamics along the path (its per-gridpoint inv_dyn calls), as ours does
(one batched model call). rpm-casadi is timed and compared without its verification
pass (toppra has none; its cost, the ranges' shrink it needed and the verified duration
are printed separately) on the SX virtual machine and on the compiled core. Times are
wall times (best of ``--repeat``; toppra: one run) and, steadier when other work shares
the machine, process CPU times.
toppra is in the ``bench`` extra (``pip install .[bench]``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from common import best_cpu, best_of, machine  # noqa: E402

from rpm_casadi import ForceSplit, Mechanism, SegmentPath, SplinePath, time_optimal  # noqa: E402
from rpm_casadi.distribution.zonotope import zonotope_facets  # noqa: E402
from rpm_casadi.trajectories import PAPER_POSES  # noqa: E402

CASES = {
    "1R2T segment (Eq. 37)": ("1R2T", SegmentPath(*PAPER_POSES["1R2T"], mode="1R2T")),
    "2R1T spline (3 waypoints)": ("2R1T", SplinePath([[0.0, 0.0, 0.23], [0.08, 0.06, 0.24], [0.17, 0.17, 0.25]],
                                                     mode="2R1T")),
}


def toppra_solve(path, mech: Mechanism, lo, hi, gridpoints):
    """toppra with our tau and our facets; returns (duration [s], x = sdot^2 at the gridpoints)."""
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint
    from toppra.interpolator import AbstractGeometricPath

    class Wrapped(AbstractGeometricPath):
        def __call__(self, s, order=0):
            return path.derivative(s, order)

        @property
        def dof(self):
            return 3

        @property
        def path_interval(self):
            return np.array([0.0, 1.0])

    facets = {}

    def zono(q):
        if not np.any(q):  # toppra probes the shapes at q = 0 (not a pose of the mechanism)
            return np.zeros((12, 3)), np.zeros(12)
        key = q.tobytes()
        if key not in facets:
            facets[key] = zonotope_facets(mech.jacobian(q), lo, hi)
        return facets[key]

    toppra.setup_logging("WARNING")
    pc = constraint.SecondOrderConstraint(lambda q, qd, qdd: mech.inverse_dynamics(q, qd, qdd),
                                          lambda q: zono(q)[0], lambda q: zono(q)[1], dof=3,
                                          discretization_scheme=constraint.DiscretizationType.Interpolation)
    inst = algo.TOPPRA([pc], Wrapped(), gridpoints=gridpoints, solver_wrapper="seidel")
    _, sd, _, _ = inst.compute_parameterization(0, 0, return_data=True)
    if sd is None or np.any(np.isnan(sd)):
        return float("nan"), None
    T = float(np.sum(2 * np.diff(gridpoints) / (sd[:-1] + sd[1:])))
    return T, sd**2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bound", type=float, default=5.0)
    ap.add_argument("--grids", type=int, nargs="+", default=[100, 1000])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    lo, hi = -args.bound, args.bound
    print(f"machine: {machine()}")
    print(f"bounds -{args.bound:g}..{args.bound:g} on f1-f4, rest to rest, constraints at both ends of every interval")
    try:
        import toppra  # noqa: F401
        have_toppra = True
    except ImportError:
        have_toppra = False
        print("toppra not installed (pip install .[bench]): rpm-casadi only")
    for name, (mode, path) in CASES.items():
        sx, comp = Mechanism(mode, compiled=False), Mechanism(mode, compiled=True)
        print(f"\n{name}")
        print(f"{'grid':>5} {'solver':<22} {'duration s':>12} {'wall ms':>9} {'ratio':>7} {'rel. diff':>10} "
              f"{'cpu ms':>8}")
        split = ForceSplit("exact", fmin=lo, fmax=hi)
        for n in args.grids:
            s = np.linspace(0.0, 1.0, n)
            for mech in (sx, comp):
                time_optimal(path, mech, split=split, grid=n, verify=False)  # build the batched maps once
            t_sx = best_of(lambda p=path, m=sx, n=n, f=split: time_optimal(p, m, split=f, grid=n, verify=False),
                           args.repeat)
            t_c = best_of(lambda p=path, m=comp, n=n, f=split: time_optimal(p, m, split=f, grid=n, verify=False),
                          args.repeat)
            c_sx = best_cpu(lambda p=path, m=sx, n=n, f=split: time_optimal(p, m, split=f, grid=n, verify=False),
                            args.repeat)
            c_c = best_cpu(lambda p=path, m=comp, n=n, f=split: time_optimal(p, m, split=f, grid=n, verify=False),
                           args.repeat)
            ours = time_optimal(path, comp, split=split, grid=n, verify=False)  # the same problem as toppra's
            checked = time_optimal(path, comp, split=split, grid=n)
            if have_toppra:
                t0, c0 = time.perf_counter(), time.process_time()
                T_tp, _ = toppra_solve(path, sx, lo, hi, s)
                t_tp, c_tp = time.perf_counter() - t0, time.process_time() - c0
            else:
                T_tp, t_tp, c_tp = float("nan"), float("nan"), float("nan")
            rel = (ours.duration - T_tp) / T_tp
            print(f"{n:>5} {'toppra 0.6 (seidel)':<22} {T_tp:>12.6f} {t_tp * 1e3:>9.1f} {1.0:>7.1f} {'':>10} "
                  f"{c_tp * 1e3:>8.1f}")
            print(f"{n:>5} {'rpm-casadi SX':<22} {ours.duration:>12.6f} {t_sx * 1e3:>9.2f} {t_tp / t_sx:>6.1f}x "
                  f"{rel:>+10.2e} {c_sx * 1e3:>8.2f}")
            print(f"{n:>5} {'rpm-casadi compiled':<22} {ours.duration:>12.6f} {t_c * 1e3:>9.2f} {t_tp / t_c:>6.1f}x "
                  f"{rel:>+10.2e} {c_c * 1e3:>8.2f}")
            tm = checked.timings
            print(f"{'':>5}   compiled, one run: dynamics {tm['dynamics'] * 1e3:.2f} ms, facet rows "
                  f"{tm['constraints'] * 1e3:.2f} ms, reachability {tm['reachability'] * 1e3:.2f} ms; "
                  f"verification (9 points per interval) {tm['verification'] * 1e3:.1f} ms, shrink "
                  f"{checked.shrink:.2g}, verified duration {checked.duration:.6f} s")
        conv = {n: time_optimal(path, comp, split=split, grid=n).duration for n in (250, 500, 1000, 2000)}
        print("grid convergence (verified): " + ", ".join(
            f"{n}: {T:.6f} s ({(T - conv[2000]) / conv[2000]:+.1e})" for n, T in conv.items()))


if __name__ == "__main__":
    main()
