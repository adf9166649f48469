"""Time-optimal motion along a path under the actuator-force bounds (exact, redundancy-aware TOPP).

As in toppra, three separate things: the path (:mod:`rpm_casadi.trajectories.paths`), the
constraints (:mod:`.constraints`: the force zonotope of ``split``, always in, and the composable
:class:`ActuatorSpeed`, :class:`ActuatorAcceleration`, :class:`PlatformSpeed`,
:class:`PathConstraint`) and the algorithm (:mod:`.reachability`). :func:`time_optimal` puts them
together and returns a :class:`TimeOptimalMotion`; :func:`retime` continues one from a new state;
:func:`smooth_time_optimal` (:mod:`.smooth`) adds bounds on the force rates and the actuator jerks.
"""

from .constraints import (
    ActuatorAcceleration,
    ActuatorSpeed,
    Constraint,
    ForceConstraint,
    ForceRows,
    PathConstraint,
    PathSamples,
    PlatformSpeed,
    Rows,
    actuator_accelerations,
)
from .drive_limits import DriveLimits, DriveTimeOptimal, drive_time_optimal
from .dynamics import PathDynamics, path_dynamics, path_mechanism
from .reachability import (
    StageRows,
    backward_pass,
    forward_pass,
    max_velocity_curve,
    stage_rows,
    static_bounds,
)
from .retime import RetimedMotion, retime
from .rows import path_rows, path_rows_and_midpoints
from .smooth import (
    DEFAULT_SMOOTH_GRID,
    MAX_SMOOTH_GRID,
    JerkLaw,
    SmoothBounds,
    SmoothCheck,
    SmoothTimeOptimalMotion,
    smooth_time_optimal,
)
from .solve import (
    BYTES_PER_GRIDPOINT,
    DEFAULT_GRID,
    MAX_GRID,
    MIN_GRID,
    EndSpeedError,
    RetimeData,
    TimeOptimalMotion,
    check_grid,
    time_optimal,
)

__all__ = [
    "ActuatorAcceleration", "ActuatorSpeed", "BYTES_PER_GRIDPOINT", "Constraint", "DEFAULT_GRID",
    "DEFAULT_SMOOTH_GRID", "DriveLimits", "DriveTimeOptimal", "EndSpeedError", "ForceConstraint", "ForceRows",
    "JerkLaw", "MAX_GRID", "MAX_SMOOTH_GRID", "MIN_GRID", "PathConstraint", "PathDynamics", "PathSamples",
    "PlatformSpeed", "RetimeData", "RetimedMotion", "Rows", "SmoothBounds", "SmoothCheck", "SmoothTimeOptimalMotion",
    "StageRows", "TimeOptimalMotion", "actuator_accelerations", "backward_pass", "check_grid", "drive_time_optimal",
    "forward_pass", "max_velocity_curve", "path_dynamics", "path_mechanism", "path_rows", "path_rows_and_midpoints",
    "retime", "smooth_time_optimal",
    "stage_rows", "static_bounds", "time_optimal",
]
