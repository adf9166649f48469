"""Trajectories: the quintic time law, point-to-point motions, the paper's motions."""

from .paper import PAPER_DURATION, PAPER_POSES, paper_motion, paper_scenario, sample_scenario
from .quintic import QuinticMotion, quintic
from .trajectory import Trajectory, sample_times

__all__ = [
    "PAPER_DURATION", "PAPER_POSES", "QuinticMotion", "Trajectory", "paper_motion",
    "paper_scenario", "quintic", "sample_scenario", "sample_times",
]
