"""Forward simulation: integrate the mechanism's motion under given actuator forces, or track a motion.

- :mod:`.integrate`: :func:`simulate` (forces given: a law, samples), the shared :func:`rk4`, and
  :class:`SimulatedMotion` (a MotionLike);
- :mod:`.track`: :func:`track`, feedforward + PD tracking of a motion on the same RK4.
"""

from .integrate import INTEGRATORS, MAX_STEPS, SimulatedMotion, check_step_count, rk4, simulate
from .track import DEFAULT_WN, DEFAULT_ZETA, Plant, Tracking, track

__all__ = ["DEFAULT_WN", "DEFAULT_ZETA", "INTEGRATORS", "MAX_STEPS", "Plant", "SimulatedMotion", "Tracking",
           "check_step_count", "rk4", "simulate", "track"]
