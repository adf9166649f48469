"""The API for controllers: preallocated, compiled, about 1 us per sample from Python."""

from .controller import CONTROLLER_METHODS, ForceController

__all__ = ["CONTROLLER_METHODS", "ForceController"]
