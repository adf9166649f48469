"""Force capability: where the static load is within the force bounds, and how fast the platform can accelerate.

- :mod:`.terms`: J, M, G (payload included) and the reach mask at a batch of poses, one CasADi call.
- :mod:`.distance`: the signed Euclidean distance from a generalised force to the zonotope's boundary.
- :mod:`.pose`: :func:`capability` at a batch of poses (feasibility, margin, accelerations at rest).
- :mod:`.maps`: :func:`capability_map` over the grids of the dynamic manipulability maps.
- :mod:`.summary`: extremes and the feasible share of a map.
"""

from .distance import signed_distance
from .maps import MAP_FIELDS, CapabilityMap, capability_map
from .pose import (
    LENGTH_RANGE,
    Capability,
    capability,
    capability_from_terms,
    check_length,
    scale_vector,
    split_bounds,
)
from .summary import capability_summary, extreme
from .terms import RestTerms, check_payload, rest_function, rest_terms

__all__ = [
    "LENGTH_RANGE", "MAP_FIELDS", "Capability", "CapabilityMap", "RestTerms", "capability", "capability_from_terms",
    "capability_map", "capability_summary", "check_length", "check_payload", "extreme", "rest_function",
    "rest_terms", "scale_vector", "signed_distance", "split_bounds",
]
