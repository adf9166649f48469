"""The numpy API of the mechanism: what a user calls with arrays.

:class:`Mechanism` (kinematics, dynamics, forces of one operation mode, batched),
its :class:`KinematicState`, the force distribution (:func:`distribute` for arrays
J and tau, :func:`distribute_state` for a state) with its result
:class:`ForceDistribution`, forces along trajectories (:func:`solve_trajectory`) and the
planning on top of them (:func:`min_duration`, :func:`compare_methods`).

It sits above the model graphs (:mod:`rpm_casadi.model`), the distribution graphs
(:mod:`rpm_casadi.distribution`) and the choice of backend (:mod:`rpm_casadi.backend`),
and joins them.
"""

from .distribute import METHODS, available_methods, distribute, distribute_state
from .mechanism import Mechanism
from .planning import MethodComparison, MinDuration, compare_methods, min_duration
from .resolve import MechanismLike, as_mechanism
from .result import ForceDistribution
from .solution import ForceSolution, infeasible_spans, solve_trajectories, solve_trajectory
from .state import KinematicState

__all__ = [
    "ForceDistribution", "ForceSolution", "KinematicState", "METHODS", "Mechanism", "MechanismLike",
    "MethodComparison", "MinDuration", "as_mechanism", "available_methods", "compare_methods", "distribute",
    "distribute_state", "infeasible_spans", "min_duration", "solve_trajectories", "solve_trajectory",
]
