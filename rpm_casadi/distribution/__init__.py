"""Actuator-force distribution as CasADi graphs, their input checks and the QP backends.

Closed-form methods (each a CasADi SX graph, see :mod:`.split`; names in
:mod:`.methods`): ``pinv``, ``exact``, ``max-margin``, ``min-max``, ``zero-reaction``;
general QP solvers through qpsolvers (:mod:`.qp`). The numpy entry points that run
them on batches, :func:`rpm_casadi.distribute` and :func:`rpm_casadi.distribute_state`,
are in :mod:`rpm_casadi.mechanism`. The feasible generalised-force set of the
bounded actuators is a zonotope (:mod:`.zonotope`).
"""

from ..description.limits import check_bounds, check_weights
from .closed_form import DEFAULT_COND_MAX, check_conditioning, condition_numbers, pinv_sx, weighted_gram
from .force_split import ForceSplit, SplitLike, as_split, check_reserve, known_method
from .methods import CLOSED_FORM_METHODS, SX_METHODS, Method, method_info
from .nullspace import cofactor_null_sx, null_vectors
from .qp import available_qp_solvers
from .split import assess_function, method_function, method_sx
from .zonotope import facet_margin, zonotope_facets

__all__ = [
    "CLOSED_FORM_METHODS", "DEFAULT_COND_MAX", "ForceSplit", "Method", "SX_METHODS", "SplitLike", "as_split",
    "check_reserve",
    "assess_function", "available_qp_solvers", "check_bounds", "check_conditioning", "check_weights",
    "cofactor_null_sx", "condition_numbers", "facet_margin", "known_method", "method_function", "method_info",
    "method_sx", "null_vectors", "pinv_sx", "weighted_gram", "zonotope_facets",
]
