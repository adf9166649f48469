"""The paper's motions (Eqs. 37 and 38) and its reconfiguration scenario (Fig. 3).

- Eq. (37), 1R2T: theta 10 deg -> 0, x -30 mm -> 0, z 250 mm -> 230 mm.
- Eq. (38), 2R1T: theta 0 -> 10 deg, phi 0 -> 10 deg, z 230 mm -> 250 mm.

Both are quintic rest-to-rest motions of duration td (default 5 s). The scenario
runs 1R2T on [0, td], ending at the switch configuration (theta = phi = x = 0,
z = 230 mm), then 2R1T on [td, 2 td].
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..description.modes import get_mode
from ..errors import InputError
from .protocol import MotionLike, Scenario
from .quintic import QuinticMotion
from .trajectory import Trajectory

__all__ = ["PAPER_DURATION", "PAPER_POSES", "paper_motion", "paper_scenario", "sample_scenario"]

#: The paper's duration td [s].
PAPER_DURATION = 5.0

_DEG = math.pi / 180

#: Start and end poses of Eqs. (37) and (38), SI units, in each mode's coordinates.
PAPER_POSES = {
    "1R2T": ((10 * _DEG, -0.030, 0.250), (0.0, 0.0, 0.230)),
    "2R1T": ((0.0, 0.0, 0.230), (10 * _DEG, 10 * _DEG, 0.250)),
}


def paper_motion(mode: str, duration: float = PAPER_DURATION, t0: float = 0.0) -> QuinticMotion:
    """The paper's motion of ``mode`` (Eq. 37 for 1R2T, Eq. 38 for 2R1T), lasting ``duration`` [s]."""
    m = get_mode(mode)
    if m.name not in PAPER_POSES:
        raise InputError(f"the paper gives motions for 1R2T and 2R1T only, not {m.name}")
    start, end = PAPER_POSES[m.name]
    return QuinticMotion(m, start, end, duration=duration, t0=t0)


def paper_scenario(duration: float = PAPER_DURATION) -> Scenario:
    """The reconfiguration scenario: 1R2T on [0, td], then 2R1T on [td, 2 td] (td = duration [s])."""
    return Scenario([paper_motion("1R2T", duration, 0.0), paper_motion("2R1T", duration, duration)])


def sample_scenario(motions: Sequence[MotionLike], rate: float = 1000.0) -> list[Trajectory]:
    """Sample each motion at ``rate`` [Hz], both ends of each included."""
    return [m.sample(rate) for m in motions]
