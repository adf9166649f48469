"""Drive-aware time-optimal motion against the ideal-drive law, same process, same path.

Run: ``python benchmarks/bench_drives.py [--grid 1000] [--repeat 3] [--quick]``

Both solve the paper's 1R2T segment (Eq. 37) rest to rest at ``--grid`` gridpoints with the
verification between gridpoints:

- ideal: ``time_optimal`` with the force box ``-P..P`` (P the example drives' peak torque
  times ``r eta``: the force law of today);
- drives: ``topp.drive_time_optimal`` with the example drives of ``rpm-casadi params --drives``
  (rotor inertia, viscous and Coulomb friction, falling torque envelope, speed limit), every
  outer iteration included.

Printed: wall times (best of ``--repeat``), the ratio, the number of outer iterations and both
durations, and one ``BENCH`` row (drives against the ideal-drive law). Times are the machine's;
nothing here is asserted. ``--quick``: at most 1000 gridpoints, best of 2.
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
from common import add_quick, best_of, machine, report  # noqa: E402

from rpm_casadi import ForceSplit, Mechanism, SegmentPath, time_optimal  # noqa: E402
from rpm_casadi.drives import example_drives  # noqa: E402
from rpm_casadi.topp import drive_time_optimal  # noqa: E402
from rpm_casadi.trajectories import PAPER_POSES  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    add_quick(ap)
    a = ap.parse_args()
    if a.quick:
        a.grid, a.repeat = min(a.grid, 1000), min(a.repeat, 2)
    path = SegmentPath(*PAPER_POSES["1R2T"], mode="1R2T")
    mech = Mechanism("1R2T")
    drives = example_drives()
    P = drives.peak * drives.load_scale
    box = ForceSplit("exact", fmin=-P, fmax=P)
    ideal = time_optimal(path, mech, split=box, grid=a.grid)
    res = drive_time_optimal(path, mech, drives, grid=a.grid)
    t_ideal = best_of(lambda: time_optimal(path, mech, split=box, grid=a.grid), a.repeat)
    t_drive = best_of(lambda: drive_time_optimal(path, mech, drives, grid=a.grid), a.repeat)
    print(machine())
    print(f"1R2T segment, {a.grid} gridpoints, verified between gridpoints")
    print(f"ideal drives (force box +-r eta P): {t_ideal * 1e3:8.1f} ms, duration {ideal.duration:.6g} s")
    print(f"example drives ({len(res.durations)} solves):   {t_drive * 1e3:8.1f} ms, duration "
          f"{res.motion.duration:.6g} s, converged {res.converged}")
    print(f"ratio drives / ideal: {t_drive / t_ideal:.2f}")
    report(f"drive_time_optimal 1R2T segment, {a.grid} gridpoints, verified, per call", t_drive,
           baseline="time_optimal with the ideal-drive force box, same path", baseline_s=t_ideal,
           note=f"{len(res.durations)} solves; durations {res.motion.duration:.4g} s vs {ideal.duration:.4g} s")


if __name__ == "__main__":
    main()
