"""The API for controllers: preallocated and compiled, one sample a call (times: docs/benchmarks.md).

- :class:`ForceController`: feedforward forces of a given (q, qd, qdd);
- :class:`TrackingController`: computed-torque tracking with saturation handling;
- :func:`track`: closed-loop simulation of a :class:`TrackingController` on a mismatched plant.
"""

from .closed_loop import PlantSetup, TrackFigures, TrackResult, track
from .controller import CONTROLLER_METHODS, ForceController
from .tracking import BISECTIONS, DEFAULT_WN, DEFAULT_ZETA, TrackingController

__all__ = ["BISECTIONS", "CONTROLLER_METHODS", "DEFAULT_WN", "DEFAULT_ZETA", "ForceController", "PlantSetup",
           "TrackFigures", "TrackResult", "TrackingController", "track"]
