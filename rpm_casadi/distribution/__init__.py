"""Actuator-force distribution: all methods behind :func:`distribute`."""

from .closed_form import DEFAULT_COND_MAX, check_weights, pinv_forces, pinv_sx
from .api import METHODS, ForceDistribution, distribute

__all__ = [
    "DEFAULT_COND_MAX", "METHODS", "ForceDistribution", "check_weights", "distribute",
    "pinv_forces", "pinv_sx",
]
