"""The API for controllers: preallocated and compiled, one sample a call (times: docs/benchmarks.md).

- :class:`ForceController`: feedforward forces of a given (q, qd, qdd);
- :class:`TrackingController`: computed-torque tracking with saturation handling;
- :func:`track`: closed-loop simulation of a :class:`TrackingController` on a mismatched plant (one
  motion, or a Scenario through the switch; plant drives; the joint's reaction; the reserve used).
"""

from .closed_loop import (
    PlantSetup,
    SampledMotion,
    ScenarioTrackResult,
    SwitchRecord,
    TrackFigures,
    TrackResult,
    carry_state,
    reserve_used,
    sampled_motion,
    track,
)
from .controller import CONTROLLER_METHODS, ForceController
from .tracking import BISECTIONS, DEFAULT_WN, DEFAULT_ZETA, TrackingController

__all__ = ["BISECTIONS", "CONTROLLER_METHODS", "DEFAULT_WN", "DEFAULT_ZETA", "ForceController", "PlantSetup",
           "SampledMotion", "ScenarioTrackResult", "SwitchRecord", "TrackFigures", "TrackResult", "TrackingController",
           "carry_state", "reserve_used", "sampled_motion", "track"]
