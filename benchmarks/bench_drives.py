"""Drive-aware time-optimal motion against the ideal-drive law, same process, same path.

Run: ``python benchmarks/bench_drives.py [--grid 1000] [--repeat 3]``

Both solve the paper's 1R2T segment (Eq. 37) rest to rest at ``--grid`` gridpoints with the
verification between gridpoints:

- ideal: ``time_optimal`` with the force box ``-P..P`` (P the example drives' peak torque
  times ``r eta``: the force law of today);
- drives: ``topp.drive_time_optimal`` with the example drives of ``rpm-casadi params --drives``
  (rotor inertia, viscous and Coulomb friction, falling torque envelope, speed limit), every
  outer iteration included.

Printed: wall times (best of ``--repeat``), the ratio, the number of outer iterations and both
durations. Times are the machine's; nothing here is asserted.
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
from common import best_of, machine  # noqa: E402

from rpm_casadi import ForceSplit, Mechanism, SegmentPath, time_optimal  # noqa: E402
from rpm_casadi.drives import example_drives  # noqa: E402
from rpm_casadi.topp import drive_time_optimal  # noqa: E402
from rpm_casadi.trajectories import PAPER_POSES  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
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


if __name__ == "__main__":
    main()
