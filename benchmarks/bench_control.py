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


if __name__ == "__main__":
    main()
