"""The tracking controller's step against ForceController's call, same process, compiled core.

Run: ``python benchmarks/bench_control.py [--calls 20000] [--repeat 7]``

Both on the 1R2T paper pose with the bounded ``exact`` split (bounds not active):

- ForceController.step(): copies nothing, one call of the compiled split;
- TrackingController.step(): the computed-torque command from the buffers (PD, no integral),
  one call of the compiled split, the feasibility check;
- TrackingController.step() on a saturated sample (bounds below the feedback's needs): the
  bisection of the feedback scale (BISECTIONS + 2 calls of the split).

Printed: the best (of ``--repeat``) per-call CPU time [us]. Times are the machine's; nothing
here is asserted.
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
from common import best_cpu, machine  # noqa: E402

from rpm_casadi import ForceController, ForceSplit, TrackingController  # noqa: E402


def per_call(fn, calls: int, repeat: int) -> float:
    def loop() -> None:
        for _ in range(calls):
            fn()
    return best_cpu(loop, repeat) / calls * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--smooth-grid", type=int, default=150, help="gridpoints of the smooth law's section")
    a = ap.parse_args()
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

    smooth_section(a.smooth_grid)


def smooth_section(grid: int) -> None:
    """The smooth time-optimal law against TOPP-RA on the same path (issue 21 item 4).

    Per paper segment (bounds 3 N, N m): TOPP-RA on 1000 gridpoints (the bang-bang law; its
    verification included), then ``smooth_time_optimal`` on ``grid`` gridpoints for a few
    force-rate bounds and one jerk bound: wall and CPU time of the whole call (TOPP-RA start,
    IPOPT solves, 20 kHz verification), the durations and their ratio, the solves needed.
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
    for mode in ("1R2T", "2R1T"):
        path = SegmentPath(*PAPER_POSES[mode], mode=mode)
        mech = Mechanism(mode)
        time_optimal(path, mech, split=split, grid=100)  # warm: the model's functions built
        w0, c0 = time.perf_counter(), time.process_time()
        bb = time_optimal(path, mech, split=split, grid=1000)
        print(f"{mode:<6} {'TOPP-RA (bang-bang)':<22} {1e3 * (time.perf_counter() - w0):>10.1f} "
              f"{1e3 * (time.process_time() - c0):>9.1f} {bb.duration:>9.5f} {bb.duration:>9.5f} {1.0:>7.3f} {1:>6}")
        for label, kw in cases:
            w0, c0 = time.perf_counter(), time.process_time()
            m = smooth_time_optimal(path, mech, split=split, grid=grid, **kw)
            print(f"{mode:<6} {label:<22} {1e3 * (time.perf_counter() - w0):>10.1f} "
                  f"{1e3 * (time.process_time() - c0):>9.1f} {m.duration:>9.5f} {m.bang_bang.duration:>9.5f} "
                  f"{m.duration / m.bang_bang.duration:>7.3f} {m.iterations:>6}")


if __name__ == "__main__":
    main()
