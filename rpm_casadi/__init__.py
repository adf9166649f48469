"""rpm-casadi: dynamics and actuator-force distribution of the 2PRU-PUU
reconfigurable parallel mechanism, on CasADi.

Quick start::

    import numpy as np
    import rpm_casadi as rc

    mech = rc.Mechanism("1R2T")                 # q = (theta, x, z) [rad, m, m]
    q = np.array([0.1, -0.02, 0.25])
    F = mech.forces(q, qd=np.zeros(3), qdd=np.zeros(3))   # (4,) [N, N, N, N m]

Subpackages, bottom to top (each imports only those below it): ``io`` (CSV, atomic
writes), ``description`` (parameters, modes, input checks; no CasADi), ``trajectories``
(quintic and paper motions; no CasADi), ``model`` (CasADi graphs of kinematics and
dynamics), ``distribution`` (force-split graphs, QP backends), ``codegen`` (C export,
compiled core), ``backend`` (compiled or SX, chosen once), ``mechanism`` (the numpy API:
Mechanism, distribute, solve_trajectory), ``topp`` (time-optimal motion along a path within the
force bounds), ``optimal`` (optimal motions between poses and through the mode switch, IPOPT),
``analysis`` (dynamic manipulability), ``force_capability`` (wrench-feasible
region and accelerations from rest, over the same grids), ``sweep`` (parameter sweeps on the
parametric core, locally or on a Dask cluster),
``control``, ``simulation`` (forward simulation under given forces), ``export`` (MJCF and URDF),
``verification``, ``plotting``, ``visualization`` (3-D pictures and animations of the mechanism), ``cli``.

Every public name but the errors and ``__version__`` is imported on first use (``rc.Mechanism``
imports CasADi, ``rc.Mode`` numpy), so ``import rpm_casadi`` imports neither, and
``import rpm_casadi.trajectories`` (or ``description``, ``io``, ``errors``) does not import CasADi.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from . import logs as _logs  # noqa: F401  (installs the NullHandler of the package's logger)
from ._version import __version__
from .errors import (
    BuildError,
    ConvergenceError,
    InfeasibleError,
    InputError,
    ParameterError,
    RpmError,
    SingularityError,
    SolverError,
    WorkspaceError,
)

if TYPE_CHECKING:
    from .analysis import DmeIndices, DmeMap, Grid, dme_indices, dme_map
    from .control import ForceController, PlantSetup, TrackingController, TrackResult, track
    from .description import DEFAULT_PARAMETERS, MODES, Mode, Parameters, get_mode, load_parameters
    from .distribution import ForceSplit
    from .drives import Drive, Drives, load_drives
    from .export import MujocoSettings, mjcf_state, to_mjcf, to_urdf, urdf_loops
    from .force_capability import Capability, CapabilityMap, capability, capability_map
    from .identification import Excitation, Identification, Measurement, excitation, identify, measurement
    from .mechanism import (
        ForceDistribution,
        ForceSolution,
        KinematicState,
        Mechanism,
        MethodComparison,
        MinDuration,
        compare_methods,
        distribute,
        distribute_state,
        min_duration,
        solve_trajectories,
        solve_trajectory,
    )
    from .optimal import IpoptOptions, OptimalMotion, OptimalPhase, OptimalProblem, Refinement, optimize
    from .simulation import SimulatedMotion, simulate
    from .sweep import Execution, SweepOptions, sweep
    from .topp import SmoothTimeOptimalMotion, TimeOptimalMotion, retime, smooth_time_optimal, time_optimal
    from .trajectories import (
        Motion,
        MotionLike,
        PhasePlaneLaw,
        QuinticLaw,
        QuinticMotion,
        Scenario,
        SegmentPath,
        SplinePath,
        Trajectory,
        paper_motion,
        paper_scenario,
        quintic,
    )
    from .verification.mujoco_check import verify_mujoco
    from .visualization import animate, plot_pose, pose_points

#: Public names -> the subpackage that defines them, imported on first use (``rpm-casadi --help`` and
#: ``import rpm_casadi`` import neither numpy nor CasADi).
_LAZY = {
    "DEFAULT_PARAMETERS": "description", "MODES": "description", "Mode": "description",
    "Parameters": "description", "get_mode": "description", "load_parameters": "description",
    "Drive": "drives", "Drives": "drives", "load_drives": "drives",
    "Motion": "trajectories", "MotionLike": "trajectories", "PhasePlaneLaw": "trajectories",
    "QuinticLaw": "trajectories", "QuinticMotion": "trajectories", "Scenario": "trajectories",
    "SegmentPath": "trajectories", "SplinePath": "trajectories", "Trajectory": "trajectories",
    "paper_motion": "trajectories", "paper_scenario": "trajectories", "quintic": "trajectories",
    "DmeIndices": "analysis", "DmeMap": "analysis", "dme_indices": "analysis", "dme_map": "analysis",
    "Capability": "force_capability", "CapabilityMap": "force_capability", "capability": "force_capability",
    "capability_map": "force_capability",
    "ForceSplit": "distribution",
    "ForceDistribution": "mechanism", "ForceSolution": "mechanism", "KinematicState": "mechanism",
    "Mechanism": "mechanism", "distribute": "mechanism", "distribute_state": "mechanism",
    "solve_trajectories": "mechanism", "solve_trajectory": "mechanism", "min_duration": "mechanism",
    "compare_methods": "mechanism", "MinDuration": "mechanism", "MethodComparison": "mechanism",
    "ForceController": "control", "TrackingController": "control", "track": "control", "PlantSetup": "control",
    "TrackResult": "control",
    "SimulatedMotion": "simulation", "simulate": "simulation",
    "TimeOptimalMotion": "topp", "time_optimal": "topp", "retime": "topp",
    "SmoothTimeOptimalMotion": "topp", "smooth_time_optimal": "topp",
    "sweep": "sweep", "SweepOptions": "sweep", "Execution": "sweep", "Grid": "analysis",
    "OptimalMotion": "optimal", "OptimalPhase": "optimal", "optimize": "optimal", "OptimalProblem": "optimal",
    "IpoptOptions": "optimal", "Refinement": "optimal",
    "animate": "visualization", "plot_pose": "visualization", "pose_points": "visualization",
    "MujocoSettings": "export", "mjcf_state": "export", "to_mjcf": "export", "to_urdf": "export",
    "urdf_loops": "export", "verify_mujoco": "verification.mujoco_check",
    "Excitation": "identification", "Identification": "identification", "Measurement": "identification",
    "excitation": "identification", "identify": "identification", "measurement": "identification",
}


#: The subpackages, imported on first use as attributes too (``rc.drives.example_drives()``).
_SUBPACKAGES = frozenset({
    "analysis", "backend", "cli", "codegen", "control", "description", "distribution", "drives", "export",
    "force_capability", "identification", "io", "mechanism", "model", "optimal", "plotting", "simulation",
    "sweep", "topp", "trajectories", "verification", "visualization",
})


def __getattr__(name: str) -> Any:
    sub = _LAZY.get(name)
    if sub is None:
        if name in _SUBPACKAGES:  # importing it binds it in globals()
            return importlib.import_module(f".{name}", __name__)
        raise AttributeError(f"module 'rpm_casadi' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{sub}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY) | _SUBPACKAGES)


__all__ = [
    "BuildError", "Capability", "CapabilityMap", "ConvergenceError", "DEFAULT_PARAMETERS", "DmeIndices", "DmeMap",
    "Drive", "Drives", "load_drives",
    "Execution", "ForceController", "ForceDistribution", "ForceSolution", "ForceSplit", "Grid", "InfeasibleError",
    "InputError", "IpoptOptions", "KinematicState", "MODES", "Mechanism", "MethodComparison", "MinDuration", "Mode",
    "Motion", "MotionLike", "OptimalMotion", "OptimalPhase", "OptimalProblem", "ParameterError", "Parameters",
    "PhasePlaneLaw", "QuinticLaw", "QuinticMotion", "Refinement", "RpmError", "Scenario", "SegmentPath",
    "SimulatedMotion", "SingularityError", "SolverError", "SplinePath", "SweepOptions", "TimeOptimalMotion",
    "Trajectory", "WorkspaceError", "__version__", "animate", "capability", "capability_map", "compare_methods",
    "distribute", "distribute_state", "dme_indices", "dme_map", "get_mode", "load_parameters", "min_duration",
    "optimize", "paper_motion", "paper_scenario", "plot_pose", "pose_points", "quintic", "simulate",
    "solve_trajectories", "solve_trajectory", "sweep", "time_optimal",
    # smooth time-optimal motion (force-rate and jerk bounds)
    "SmoothTimeOptimalMotion", "smooth_time_optimal",
    # closed-loop tracking
    "PlantSetup", "TrackResult", "TrackingController", "track",
    # MJCF and URDF export, the MuJoCo check
    "MujocoSettings", "mjcf_state", "to_mjcf", "to_urdf", "urdf_loops", "verify_mujoco",
    # identification of the masses and inertias, excitation motions
    "Excitation", "Identification", "Measurement", "excitation", "identify", "measurement",
    # re-timing a time-optimal motion on the fly
    "retime",
]
