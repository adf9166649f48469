"""Time-optimal path parametrisation: rpm-casadi against its own force batch, toppra and COPP on the same rows.

Run: ``python benchmarks/bench_time_optimal.py [--grids 100 1000] [--repeat 20] [--quick]``

The problem: the 1R2T segment of ``rc.paper_scenario(0.5)`` (and a 2R1T spline through three
waypoints), rest to rest, every force split within the bounds (``ForceSplit("exact", -60..60)``;
the spline ``-4..4`` N, ``-1..1`` N m), the constraints at both ends of every grid interval
(the interpolation scheme), on the compiled core.

Timed, best of ``--repeat`` (wall and process CPU time):

(a) ``time_optimal`` verified and unverified at each grid (with a split of one run's time into
    dynamics and facet rows (one fused evaluation), set-up, reachability and verification);
(b) the baseline in the same process: ``ForceController.batch`` (the checked batch of the exact
    split) for the 9 (K + 1) samples the old verification evaluated (9000 at 1000 gridpoints) and
    for the K + 1 gridpoints, and the ratios issue 19 states: verified within 3x the batch of
    9 (K + 1), unverified within 2x the batch of K + 1, and under 0.3 ms at 100 gridpoints;
(c) toppra 0.6 (seidel) given the same 12 facet rows per gridpoint precomputed (a
    ``LinearConstraint`` returning our rows: algorithm against algorithm);
(d) COPP's TOPP2-RA (``copp-py``, Rust) on the same rows (``Constraints.add_constraint_2nd``);
(e) COPP "with our dynamics included": the rows made as ``time_optimal`` makes them
    (:func:`rpm_casadi.topp.rows.path_rows`, one fused evaluation of path, model and facet rows)
    and then COPP's solve, so that ours against it is solver against solver on equal footing.

toppra and COPP in (c), (d) solve from rows that are already there; rpm-casadi's times include
the path, the model and the rows. toppra and copp-py are in the ``bench`` extra (``pip install .[bench]``);
either missing is said and skipped.

Besides the human table, one ``BENCH`` row (:func:`common.report`) per case, grid and item: verified
against the batch of 9 (K + 1), unverified against the batch of K + 1, and unverified against toppra
and COPP on the rows precomputed and against COPP with our dynamics included (ratios of best wall
times). ``--quick``: best of 100 (toppra of 5): the calls take milliseconds.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from common import add_quick, best_cpu, best_of, machine, report  # noqa: E402

import rpm_casadi as rc  # noqa: E402
from rpm_casadi.codegen.build import CFLAGS, compiler_identity, find_compiler  # noqa: E402
from rpm_casadi.control.controller import ForceController  # noqa: E402
from rpm_casadi.topp.constraints import ForceConstraint, ForceRows  # noqa: E402
from rpm_casadi.topp.dynamics import path_dynamics  # noqa: E402
from rpm_casadi.topp.kernel import reach_kernel  # noqa: E402
from rpm_casadi.topp.rows import path_rows  # noqa: E402
from rpm_casadi.topp.solve import _samples  # noqa: E402


def cases() -> dict[str, tuple[str, rc.SegmentPath | rc.SplinePath, rc.ForceSplit]]:
    seg = rc.paper_scenario(0.5)[0]
    return {
        "1R2T segment of paper_scenario(0.5), -60..60": (
            "1R2T", rc.SegmentPath(seg.start, seg.end, mode="1R2T"), rc.ForceSplit("exact", fmin=-60, fmax=60)),
        "2R1T spline (3 waypoints), -4..4 N, -1..1 N m": (
            "2R1T", rc.SplinePath([[0.0, 0.0, 0.23], [0.08, 0.06, 0.24], [0.17, 0.17, 0.25]], mode="2R1T"),
            rc.ForceSplit("exact", fmin=[-4, -4, -4, -1], fmax=[4, 4, 4, 1])),
    }


def facet_rows(path, mech: rc.Mechanism, split: rc.ForceSplit, s: np.ndarray) -> ForceRows:
    return ForceConstraint(split.lower, split.upper).rows(path_dynamics(path, mech, s))


def duration(s: np.ndarray, x: np.ndarray) -> float:
    sd = np.sqrt(np.maximum(x, 0.0))
    return float(np.sum(2 * np.diff(s) / (sd[:-1] + sd[1:])))


def toppra_solver(rows: ForceRows, s: np.ndarray) -> Callable[[], float] | None:
    """toppra's TOPPRA (seidel) on our precomputed facet rows ``alpha u + beta x <= gamma``; None without it."""
    try:
        import toppra
        import toppra.algorithm as algo
        from toppra.constraint import DiscretizationType, LinearConstraint, canlinear_colloc_to_interpolate
        from toppra.interpolator import AbstractGeometricPath
    except ImportError:
        return None

    class Rows(LinearConstraint):
        def __init__(self) -> None:
            super().__init__()
            self.discretization_type = DiscretizationType.Interpolation
            self.identical = True

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            m = rows.alpha.shape[1]
            return canlinear_colloc_to_interpolate(rows.alpha, rows.beta, -np.maximum(rows.gamma(0.0), 0.0),
                                                   np.eye(m), np.zeros(m), None, None, gridpoints, identical=True)

    class Unit(AbstractGeometricPath):  # the rows carry the path; toppra only needs its interval
        def __call__(self, s, order=0):
            return np.zeros((len(np.atleast_1d(s)), 3))

        @property
        def dof(self) -> int:
            return 3

        @property
        def path_interval(self) -> np.ndarray:
            return np.array([0.0, 1.0])

    toppra.setup_logging("WARNING")

    def solve() -> float:
        inst = algo.TOPPRA([Rows()], Unit(), gridpoints=s, solver_wrapper="seidel")
        _, sd, _, _ = inst.compute_parameterization(0, 0, return_data=True)
        return float("nan") if sd is None else duration(s, sd**2)

    return solve


def copp_solver(rows: ForceRows, s: np.ndarray) -> tuple[Callable[[ForceRows], float] | None, str]:
    """COPP's TOPP2-RA on given rows (``acc_a x + acc_b u <= acc_max``): a function of the rows (tried once on
    ``rows``); None and why without it."""
    try:
        import copp_py as copp
    except ImportError:
        return None, "copp-py not installed (pip install .[bench])"

    def solve(r: ForceRows) -> float:
        gamma = np.ascontiguousarray(np.maximum(r.gamma(0.0), 0.0))
        beta, alpha = np.ascontiguousarray(r.beta), np.ascontiguousarray(r.alpha)
        c = copp.Constraints(3, capacity=len(s))
        c.append_s(s)
        c.add_constraint_2nd(beta, alpha, gamma, 0)
        problem = copp.solver.topp2_ra.Problem(c, idx_s_interval=(0, len(s) - 1), a_boundary=(0.0, 0.0))
        return duration(s, copp.solver.topp2_ra.solve(problem))

    try:
        solve(rows)
    except Exception as exc:  # noqa: BLE001 - any API mismatch of the external package
        return None, f"copp-py could not take the rows ({type(exc).__name__}: {exc})"
    return solve, f"copp-py {getattr(copp, '__version__', '?')}"


def bench_copp(cp: Callable[[ForceRows], float], what: str, path, mech: rc.Mechanism, split: rc.ForceSplit,
               s: np.ndarray, rows: ForceRows, T_ours: float, t_unv: float, item: str, repeat: int) -> None:
    """(d) COPP on the rows precomputed and (e) with our dynamics included, against ours unverified."""
    T = cp(rows)
    t_cp = best_of(lambda: cp(rows), repeat)
    row(f"COPP TOPP2-RA ({what}), rows precomputed", T, t_cp, best_cpu(lambda: cp(rows), repeat), T_ours,
        f"ours unverified / COPP: {t_unv / t_cp:.2f}")
    report(f"{item}, unverified, per call", t_unv, baseline=f"COPP TOPP2-RA ({what}), rows precomputed",
           baseline_s=t_cp, note=f"durations differ by {(T - T_ours) / T_ours:+.1e}")

    # The rows made as time_optimal makes them (one fused evaluation), then COPP's solve; ours unverified
    # does the same plus its checks and the result.
    def ours_rows() -> ForceRows:
        return path_rows(path, mech, s, force=ForceConstraint.of_split(split))[1]

    def copp_dyn() -> float:
        return cp(ours_rows())

    t_cd, t_rows = best_of(copp_dyn, repeat), best_of(ours_rows, repeat)
    row(f"COPP TOPP2-RA + our rows ({what})", copp_dyn(), t_cd, best_cpu(copp_dyn, repeat), T_ours,
        f"our rows alone {t_rows * 1e3:.3f} ms; ours unverified / this: {t_unv / t_cd:.2f}")
    report(f"{item}, unverified, per call", t_unv,
           baseline=f"COPP TOPP2-RA ({what}) with our dynamics included (path_rows + solve)",
           baseline_s=t_cd, note=f"our rows alone {t_rows * 1e3:.3f} ms")


def timed(fn: Callable[[], object], repeat: int) -> tuple[float, float]:
    """Best wall and best process CPU time of ``repeat`` calls [s]."""
    return best_of(fn, repeat), best_cpu(fn, repeat)


def verdict(wall: float, cpu: float, limit: float) -> str:
    """A ratio against its target, judged on CPU time (steadier than wall time on a shared machine)."""
    return f"{wall:.2f} wall, {cpu:.2f} cpu ({'met' if cpu <= limit else 'NOT met'}, target <= {limit:g})"


def row(label: str, T: float, wall: float, cpu: float, ref: float | None = None, note: str = "") -> None:
    rel = "" if ref is None or not np.isfinite(T) else f"{(T - ref) / ref:+.1e}"
    print(f"  {label:<40} {T:>11.7f} {wall * 1e3:>9.3f} {cpu * 1e3:>9.3f} {rel:>9}  {note}")


def bench_case(name: str, mode: str, path, split: rc.ForceSplit, grids: list[int], repeat: int,
               label: str) -> None:
    mech = rc.Mechanism(mode, compiled=True)
    ctrl = ForceController(mech, split)
    print(f"\n{name}  (backend: {ctrl.backend})")
    print(f"  {'':<40} {'duration s':>11} {'wall ms':>9} {'cpu ms':>9} {'vs ours':>9}")
    for n in grids:
        s = np.linspace(0.0, 1.0, n)
        print(f" {n} gridpoints")

        def ours(v: bool, n: int = n) -> rc.TimeOptimalMotion:
            return rc.time_optimal(path, mech, split=split, grid=n, verify=v)

        unv, ver = ours(False), ours(True)
        t_unv, c_unv = timed(lambda: ours(False), repeat)
        t_ver, c_ver = timed(lambda: ours(True), repeat)
        row("rpm-casadi, unverified", unv.duration, t_unv, c_unv)
        tm = ver.timings
        row("rpm-casadi, verified", ver.duration, t_ver, c_ver, unv.duration,
            f"shrink {ver.shrink:.2g}, {ver.iterations} solve(s)")
        print(f"  {'':<40} one verified run: dynamics and facet rows {tm['dynamics'] * 1e3:.3f}, set-up "
              f"{tm['constraints'] * 1e3:.3f}, reachability {tm['reachability'] * 1e3:.3f}, verification "
              f"{tm['verification'] * 1e3:.3f} ms")
        # (b) the baseline: the checked batch of the exact split on the motion's own states
        smp = _samples(path, mech, unv.law, 8, 0, n - 1)
        q1, qd1 = unv.dynamics.q, unv.dynamics.dq * unv.sdot_grid[:, None]
        qdd1 = unv.dynamics.dq * np.append(unv.u, 0.0)[:, None] + unv.dynamics.ddq * unv.x[:, None]
        b9, c9 = timed(lambda s=smp: ctrl.batch(s.q, s.qd, s.qdd), repeat)
        b1, c1 = timed(lambda a=(q1, qd1, qdd1): ctrl.batch(*a), repeat)
        print(f"  {f'ForceController.batch, {len(smp.s)} samples':<40} {'':>11} {b9 * 1e3:>9.3f} {c9 * 1e3:>9.3f}")
        print(f"  {f'ForceController.batch, {n} samples':<40} {'':>11} {b1 * 1e3:>9.3f} {c1 * 1e3:>9.3f}")
        item = f"time_optimal {label}, {n} gridpoints"
        report(f"{item}, verified, per call", t_ver, baseline=f"ForceController.batch of {len(smp.s)} samples",
               baseline_s=b9, note=f"target: ratio <= 3; cpu ratio {c_ver / c9:.2f}")
        report(f"{item}, unverified, per call", t_unv, baseline=f"ForceController.batch of {n} samples",
               baseline_s=b1, note=f"target: ratio <= 2; cpu ratio {c_unv / c1:.2f}"
               + ("; target < 0.3 ms" if n == 100 else ""))
        print(f"  ratios: verified / batch of {len(smp.s)}: {verdict(t_ver / b9, c_ver / c9, 3.0)}; unverified / "
              f"batch of {n}: {verdict(t_unv / b1, c_unv / c1, 2.0)}")
        if n == 100:
            print(f"  at 100 gridpoints: unverified {t_unv * 1e3:.3f} ms wall, {c_unv * 1e3:.3f} ms cpu; verified "
                  f"{t_ver * 1e3:.3f} ms wall (target < 0.3 ms: {'met' if c_unv < 3e-4 else 'NOT met'})")
        # (c), (d): the same rows, precomputed
        rows = facet_rows(path, mech, split, s)
        tp = toppra_solver(rows, s)
        if tp is None:
            print("  toppra not installed (pip install .[bench]): skipped")
        else:
            T = tp()
            r = max(1, min(repeat // 5, 5))
            t_tp = best_of(tp, r)
            row("toppra 0.6 seidel, rows precomputed", T, t_tp, best_cpu(tp, r), unv.duration)
            report(f"{item}, unverified, per call", t_unv, baseline="toppra 0.6 seidel, rows precomputed",
                   baseline_s=t_tp, note=f"durations differ by {(T - unv.duration) / unv.duration:+.1e}")
        cp, what = copp_solver(rows, s)
        if cp is None:
            print(f"  {what}: skipped")
        else:
            bench_copp(cp, what, path, mech, split, s, rows, unv.duration, t_unv, item, repeat)
    conv = {n: rc.time_optimal(path, mech, split=split, grid=n).duration for n in (250, 500, 1000, 2000)}
    print("  grid convergence (verified): " + ", ".join(
        f"{n}: {T:.6f} s ({(T - conv[2000]) / conv[2000]:+.1e})" for n, T in conv.items()))


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--grids", type=int, nargs="+", default=[100, 1000])
    ap.add_argument("--repeat", type=int, default=20)
    add_quick(ap)
    args = ap.parse_args()
    if args.quick:  # the calls are short: best of many is cheap and less noisy; toppra is timed a few times
        args.repeat = 100
    cc = find_compiler()
    print(f"machine: {machine()}")
    print(f"compiler: {compiler_identity(cc) if cc else 'none'}; flags {' '.join(CFLAGS)}; reachability kernel "
          f"{'compiled C' if reach_kernel(True) is not None else 'numpy (no compiler)'}")
    t0 = time.perf_counter()
    for name, (mode, path, split) in cases().items():
        bench_case(name, mode, path, split, args.grids, args.repeat, name.split(" of ")[0].split(" (")[0])
    print(f"\n(total {time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
