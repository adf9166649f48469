"""Trajectories: paths q(s), time laws s(t), motions, the quintic and the paper's motions."""

from .laws import PhasePlaneLaw, QuinticLaw, TimeLaw
from .motion import Motion
from .paper import PAPER_DURATION, PAPER_POSES, paper_motion, paper_scenario, sample_scenario
from .paths import MODE_COORDINATES, Path, SegmentPath, SplinePath
from .protocol import MotionLike, Scenario
from .quintic import QuinticMotion, quintic
from .sampled import SPLINE_DEGREE, sampled_trajectory
from .trajectory import Trajectory, sample_times

__all__ = [
    "MODE_COORDINATES", "Motion", "MotionLike", "PAPER_DURATION", "PAPER_POSES", "Path", "PhasePlaneLaw", "QuinticLaw",
    "QuinticMotion", "SPLINE_DEGREE", "Scenario", "SegmentPath", "SplinePath", "TimeLaw", "Trajectory", "paper_motion",
    "paper_scenario", "quintic", "sample_scenario", "sample_times", "sampled_trajectory",
]
