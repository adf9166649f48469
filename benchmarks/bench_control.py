"""The tracking controller's step against ForceController's call, same process, compiled core.

Run: ``python benchmarks/bench_control.py [--calls 20000] [--repeat 7] [--quick]``

Both on the 1R2T paper pose with the bounded ``exact`` split (bounds not active):

- ForceController.step(): copies nothing, one call of the compiled split;
- TrackingController.step(): the computed-torque command from the buffers (PD, no integral),
  one call of the compiled split, the feasibility check;
- TrackingController.step() on a saturated sample (bounds below the feedback's needs): the
  bisection of the feedback scale (BISECTIONS + 2 calls of the split).

The tracking section (:func:`tracking_c_section`) then times the exported C step of the C package,
``rpm_1r2t_track_step``, called through ctypes on the compiled package (``--lib`` a built
``librpm_casadi_gen.so``; else the package is written and built into ``--package-dir``, reused
when it is there), on the same unsaturated and saturated samples, against the Python step:
the ratio includes ctypes' call overhead (about a microsecond), which a C program does not pay.

Printed: the best (of ``--repeat``) per-call CPU time [us]. Times are the machine's; nothing
here is asserted.

``retime`` section (:func:`retime_section`): ``rc.retime`` of a time-optimal plan (1R2T spline,
bounds -3..3 N, the default core) at 200 and 1000 gridpoints, from s = 0.3 at 0.9 of the plan's
speed there (and from the gridpoint before, where the model is not evaluated): the median CPU
time of ``--retime-calls`` calls, against a full ``rc.time_optimal``
on the same remainder (the retimed motion's path and gridpoints, the same start and end speeds),
with and without its verification, in the same process.

Besides the human output, one ``BENCH`` row (:func:`common.report`) per item: the tracking steps
against ForceController.step, the C step against the Python step, retime against the full
time_optimal of the remainder, the smooth law against TOPP-RA (wall time of one call).
``--quick``: 2000 calls, best of 3, 50 retime calls, the smooth law on 60 gridpoints and one
force-rate bound per mode.
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from common import add_quick, best_cpu, machine, report  # noqa: E402

import rpm_casadi as rc  # noqa: E402
from rpm_casadi import ForceController, ForceSplit, TrackingController  # noqa: E402


def per_call(fn, calls: int, repeat: int) -> float:
    def loop() -> None:
        for _ in range(calls):
            fn()
    return best_cpu(loop, repeat) / calls * 1e6


def _median_cpu(fn, calls: int) -> float:
    """Median process CPU time of ``calls`` calls [s] (steadier than wall time on a shared machine)."""
    times = []
    for _ in range(calls):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return float(np.median(times))


def _retime_row(path, mech, split, grid: int, calls: int) -> None:
    plan = rc.time_optimal(path, mech, split=split, grid=grid)
    s = 0.3 + 0.37 / (grid - 1)  # between gridpoints: the model is evaluated at s
    sd = 0.9 * float(np.sqrt(plan.law.at_s(s)[0]))
    r = rc.retime(plan, 0.0, s=s, sd=sd)
    t_r = _median_cpu(functools.partial(rc.retime, plan, 0.0, s=s, sd=sd), calls)
    k = int(np.searchsorted(plan.gridpoints, s)) - 1  # the gridpoint before s: no model evaluation
    t_g = _median_cpu(functools.partial(rc.retime, plan, 0.0, s=float(plan.gridpoints[k]), sd=sd), calls)
    L = 1.0 - s
    kw = dict(split=split, grid=(r.gridpoints - s) / L, sd_start=sd / L, sd_end=plan.sd_end / L)
    full = rc.time_optimal(r.path, mech, **kw)
    n = max(5, calls // 50)
    t_f = _median_cpu(functools.partial(rc.time_optimal, r.path, mech, **kw), n)
    t_nv = _median_cpu(functools.partial(rc.time_optimal, r.path, mech, verify=False, **kw), n)
    print(f"  {grid:5d} gridpoints ({len(r.gridpoints)} left): retime {t_r * 1e6:8.1f} us (from a gridpoint "
            f"{t_g * 1e6:6.1f} us); time_optimal of the "
            f"remainder {t_f * 1e3:7.2f} ms ({t_f / t_r:5.1f} x), without verification {t_nv * 1e3:7.2f} ms "
            f"({t_nv / t_r:5.1f} x); durations {r.duration:.6f} s and {full.duration:.6f} s")
    what = f"rc.retime 1R2T spline, {grid} gridpoints, from s = 0.3, per call (median CPU)"
    base = f"time_optimal of the remainder ({len(r.gridpoints)} gridpoints)"
    report(what, t_r, baseline=base + ", verified", baseline_s=t_f,
           note=f"from a gridpoint {t_g * 1e6:.1f} us; target < 1 ms at 200")
    report(what, t_r, baseline=base + ", unverified", baseline_s=t_nv)


def retime_section(calls: int = 500) -> None:
    """Print rc.retime's median time at 200 and 1000 gridpoints against a full time_optimal of the remainder."""
    path = rc.SplinePath([[0.17, -0.03, 0.25], [0.10, -0.01, 0.245], [0.0, 0.0, 0.23]], mode="1R2T")
    split = ForceSplit("exact", fmin=-3.0, fmax=3.0)
    mech = rc.Mechanism("1R2T")
    print(f"retime (1R2T spline, bounds -3..3, from s = 0.3 at 0.9 of the plan's speed; median of {calls} calls)")
    for grid in (200, 1000):
        _retime_row(path, mech, split, grid, calls)


def _c_library(lib: str | None, package_dir: str) -> str:
    """The compiled package's shared library: ``lib``, or built once into ``package_dir``."""
    if lib:
        return lib
    from rpm_casadi.codegen.package import build_package, write_package

    so = os.path.join(package_dir, "librpm_casadi_gen.so")
    if not os.path.exists(so):
        print(f"building the C package in {package_dir} (once; some tens of seconds) ...", flush=True)
        os.makedirs(os.path.dirname(os.path.abspath(package_dir)), exist_ok=True)
        write_package(package_dir)
        build_package(package_dir)
    return so


def tracking_c_section(tc: TrackingController, sat: TrackingController, calls: int, repeat: int, lib: str,
                       t_tc: float, t_sat: float) -> None:
    """rpm_1r2t_track_step through ctypes on the states of ``tc`` (unsaturated) and ``sat`` (saturated)."""
    import ctypes

    from rpm_casadi.codegen.track import TRACK_METHODS

    d3, d4 = ctypes.c_double * 3, ctypes.c_double * 4

    class State(ctypes.Structure):
        _fields_ = [("kp", d3), ("kd", d3), ("ki", d3), ("dt", ctypes.c_double), ("w", d4), ("fmin", d4),
                    ("fmax", d4), ("method", ctypes.c_int), ("integral", d3), ("qdd_cmd", d3),
                    ("scale", ctypes.c_double), ("saturated", ctypes.c_int)]

    so = ctypes.CDLL(lib)
    step = so.rpm_1r2t_track_step
    step.argtypes = [ctypes.POINTER(State)] + [ctypes.POINTER(ctypes.c_double)] * 6
    step.restype = ctypes.c_int
    out = {}
    for name, ctrl in (("unsaturated", tc), ("saturated", sat)):
        s = State()
        so.rpm_track_init(ctypes.byref(s))
        s.kp[:], s.kd[:], s.ki[:], s.dt = ctrl.kp, ctrl.kd, ctrl.ki, ctrl.dt
        s.w[:], s.fmin[:], s.fmax[:] = ctrl.split.w.tolist(), ctrl.split.lower.tolist(), ctrl.split.upper.tolist()
        s.method = TRACK_METHODS[ctrl.split.method]
        args = [ctypes.pointer(s)] + [(ctypes.c_double * 3)(*v) for v in (ctrl.q, ctrl.qd, ctrl.q_ref,
                                                                         ctrl.qd_ref, ctrl.qdd_ref)]
        f = (ctypes.c_double * 4)()
        call = [*args, f]
        assert step(*call) == 0 and bool(s.saturated) == ctrl.saturated
        n = calls if name == "unsaturated" else max(calls // 10, 1)
        out[name] = per_call(lambda call=call: step(*call), n, repeat)
        ref = ctrl.step()
        assert max(abs(f[i] - ref[i]) for i in range(4)) <= 1e-12 * (1 + max(abs(ref)))
    print(f"rpm_1r2t_track_step via ctypes       {out['unsaturated']:7.2f} us  (Python step / C: "
          f"{t_tc / out['unsaturated']:.2f})")
    print(f"rpm_1r2t_track_step via ctypes, sat. {out['saturated']:7.2f} us  (Python step / C: "
          f"{t_sat / out['saturated']:.2f})")
    report("rpm_1r2t_track_step via ctypes, per call", out["unsaturated"] * 1e-6,
           baseline="TrackingController.step()", baseline_s=t_tc * 1e-6, note="includes ctypes' call overhead")
    report("rpm_1r2t_track_step via ctypes, saturated, per call", out["saturated"] * 1e-6,
           baseline="TrackingController.step(), saturated", baseline_s=t_sat * 1e-6,
           note="includes ctypes' call overhead")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--retime-calls", type=int, default=500)
    ap.add_argument("--smooth-grid", type=int, default=150, help="gridpoints of the smooth law's section")
    ap.add_argument("--lib", help="a built librpm_casadi_gen.so of the C package (default: build one)")
    ap.add_argument("--package-dir", default=os.path.join(os.path.expanduser("~"), ".cache", "rpm_casadi",
                                                          "bench-package"),
                    help="where the C package is written and built when --lib is not given")
    ap.add_argument("--no-c", action="store_true", help="skip the exported C step")
    add_quick(ap)
    a = ap.parse_args()
    if a.quick:
        a.calls, a.repeat = min(a.calls, 2000), min(a.repeat, 3)
        a.retime_calls, a.smooth_grid = min(a.retime_calls, 50), min(a.smooth_grid, 60)
    pose = [0.1, 0.0, 0.25]
    split = ForceSplit("exact", fmin=-3000, fmax=3000)
    fc = ForceController("1R2T", split)
    fc.q[:] = pose
    tc = TrackingController("1R2T", split)
    tc.q[:], tc.q_ref[:] = pose, [0.1, 0.001, 0.25]
    sat = TrackingController("1R2T", ForceSplit("exact", fmin=-3, fmax=3))
    sat.q[:], sat.q_ref[:] = pose, [0.1, 0.02, 0.25]
    sat.step()
    assert sat.saturated and tc.step() is not None and not tc.saturated
    print(machine())
    print(f"backend: {tc.backend}")
    t_fc = per_call(fc.step, a.calls, a.repeat)
    t_tc = per_call(tc.step, a.calls, a.repeat)
    t_sat = per_call(sat.step, a.calls // 10, a.repeat)
    print(f"ForceController.step()               {t_fc:7.2f} us")
    print(f"TrackingController.step()            {t_tc:7.2f} us  ({t_tc / t_fc:.2f} x)")
    print(f"TrackingController.step(), saturated {t_sat:7.2f} us  (scale {sat.scale:.4f})")
    report("TrackingController.step(), 1R2T, per call", t_tc * 1e-6, baseline="ForceController.step()",
           baseline_s=t_fc * 1e-6, note=f"backend {tc.backend}")
    report("TrackingController.step(), saturated, per call", t_sat * 1e-6, baseline="ForceController.step()",
           baseline_s=t_fc * 1e-6, note=f"feedback scale {sat.scale:.3f}")
    if not a.no_c:
        tracking_c_section(tc, sat, a.calls, a.repeat, _c_library(a.lib, a.package_dir), t_tc, t_sat)
    retime_section(a.retime_calls)
    smooth_section(a.smooth_grid, quick=a.quick)


def smooth_section(grid: int, *, quick: bool = False) -> None:
    """The smooth time-optimal law against TOPP-RA on the same path (issue 21 item 4).

    Per paper segment (bounds 3 N, N m): TOPP-RA on 1000 gridpoints (the bang-bang law; its
    verification included), then ``smooth_time_optimal`` on ``grid`` gridpoints for a few
    force-rate bounds and one jerk bound: wall and CPU time of the whole call (TOPP-RA start,
    IPOPT solves, 20 kHz verification), the durations and their ratio, the solves needed.
    ``quick``: the force rate 200 N/s alone.
    """
    import time

    from rpm_casadi import ForceSplit, Mechanism, smooth_time_optimal, time_optimal
    from rpm_casadi.trajectories import PAPER_POSES, SegmentPath

    split = ForceSplit("exact", fmin=-3.0, fmax=3.0)
    print(f"\nsmooth time-optimal law ({grid} gridpoints) against TOPP-RA (1000 gridpoints), bounds 3 N (N m)")
    print(f"{'path':<6} {'bound':<22} {'wall [ms]':>10} {'cpu [ms]':>9} {'T [s]':>9} {'T_bb [s]':>9} {'ratio':>7} "
          f"{'solves':>6}")
    cases = (("|dF/dt| <= 50 N/s", {"force_rate": 50.0}), ("|dF/dt| <= 200 N/s", {"force_rate": 200.0}),
             ("|dF/dt| <= 1e5 N/s", {"force_rate": 1e5}), ("|jerk| <= 20 m/s^3", {"jerk": 20.0}))
    if quick:
        cases = cases[1:2]
    for mode in ("1R2T", "2R1T"):
        path = SegmentPath(*PAPER_POSES[mode], mode=mode)
        mech = Mechanism(mode)
        time_optimal(path, mech, split=split, grid=100)  # warm: the model's functions built
        w0, c0 = time.perf_counter(), time.process_time()
        bb = time_optimal(path, mech, split=split, grid=1000)
        t_bb = time.perf_counter() - w0
        print(f"{mode:<6} {'TOPP-RA (bang-bang)':<22} {1e3 * (time.perf_counter() - w0):>10.1f} "
              f"{1e3 * (time.process_time() - c0):>9.1f} {bb.duration:>9.5f} {bb.duration:>9.5f} {1.0:>7.3f} {1:>6}")
        for label, kw in cases:
            w0, c0 = time.perf_counter(), time.process_time()
            m = smooth_time_optimal(path, mech, split=split, grid=grid, **kw)
            wall = time.perf_counter() - w0
            print(f"{mode:<6} {label:<22} {1e3 * wall:>10.1f} "
                  f"{1e3 * (time.process_time() - c0):>9.1f} {m.duration:>9.5f} {m.bang_bang.duration:>9.5f} "
                  f"{m.duration / m.bang_bang.duration:>7.3f} {m.iterations:>6}")
            report(f"smooth_time_optimal {mode} segment, {grid} gridpoints, {label}, per call", wall,
                   baseline="time_optimal (TOPP-RA), 1000 gridpoints, verified", baseline_s=t_bb,
                   note=f"T / T_bang-bang {m.duration / m.bang_bang.duration:.3f}; {m.iterations} solves; one run")


if __name__ == "__main__":
    main()
