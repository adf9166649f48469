"""Operation modes: each is only a map from its coordinates to q4 = (theta, phi, x, z).

The base model lives in the four coordinates of the switch configuration,
``q4 = (theta, phi, x, z)`` [rad, rad, m, m]. An operation mode selects a
3-dimensional submanifold of q4 by a map ``q -> q4``:

- ``1R2T``: ``q = (theta, x, z) -> (theta, 0, x, z)``
- ``2R1T``: ``q = (theta, phi, z) -> (theta, phi, z tan(theta), z)``
- ``4DOF``: the identity on q4; the switch configuration's 4 instantaneous DOF,
  where the four actuators are not redundant (used by the zero-reaction split).

Adding a mode means adding one map here; no physics code changes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..errors import InputError

__all__ = ["Mode", "MODES", "OPERATION_MODES", "get_mode", "Q4_NAMES"]

#: Names of the base coordinates, in order.
Q4_NAMES = ("theta", "phi", "x", "z")
_UNITS = {"theta": "rad", "phi": "rad", "x": "m", "z": "m"}


@dataclass(frozen=True)
class Mode:
    """An operation mode of the mechanism.

    Attributes
    ----------
    name : str
        ``"1R2T"``, ``"2R1T"`` or ``"4DOF"``.
    coordinates : tuple of str
        Names of the mode's generalised coordinates, e.g. ``("theta", "x", "z")``.
    q4_map : callable
        ``(q, tan) -> (theta, phi, x, z)``: the map from the mode's coordinates to q4,
        written for any algebra: ``q`` indexable with n scalars (floats, numpy arrays
        or CasADi SX) and ``tan`` that algebra's tangent (``math.tan``, ``numpy.tan``,
        ``casadi.tan``). See :meth:`to_q4`.
    """

    name: str
    coordinates: tuple[str, ...]
    q4_map: Callable[[Any, Callable[[Any], Any]], tuple[Any, Any, Any, Any]]

    def to_q4(self, q: Any, tan: Callable[[Any], Any] = math.tan) -> tuple[Any, Any, Any, Any]:
        """The four base coordinates (theta, phi, x, z) of ``q`` [rad, rad, m, m], in q's algebra."""
        return self.q4_map(q, tan)

    @property
    def dof(self) -> int:
        """Number of generalised coordinates."""
        return len(self.coordinates)

    @property
    def units(self) -> tuple[str, ...]:
        """SI unit of each coordinate (``rad`` or ``m``)."""
        return tuple(_UNITS[c] for c in self.coordinates)

    @property
    def slug(self) -> str:
        """Lower-case name for identifiers, e.g. ``1r2t``."""
        return self.name.lower()

    def __str__(self) -> str:
        return self.name


def _map_1r2t(q: Any, tan: Callable[[Any], Any]) -> tuple[Any, Any, Any, Any]:
    theta, x, z = q[0], q[1], q[2]
    return theta, 0.0, x, z


def _map_2r1t(q: Any, tan: Callable[[Any], Any]) -> tuple[Any, Any, Any, Any]:
    theta, phi, z = q[0], q[1], q[2]
    return theta, phi, z * tan(theta), z


def _map_4dof(q: Any, tan: Callable[[Any], Any]) -> tuple[Any, Any, Any, Any]:
    return q[0], q[1], q[2], q[3]


MODES: dict[str, Mode] = {
    "1R2T": Mode("1R2T", ("theta", "x", "z"), _map_1r2t),
    "2R1T": Mode("2R1T", ("theta", "phi", "z"), _map_2r1t),
    "4DOF": Mode("4DOF", Q4_NAMES, _map_4dof),
}

#: The paper's two operation modes (3 DOF, redundantly actuated).
OPERATION_MODES = ("1R2T", "2R1T")


def get_mode(mode: str | Mode) -> Mode:
    """Look a mode up by name, in any letter case (``"1r2t"`` is ``"1R2T"``).

    An unknown name is an :class:`~rpm_casadi.errors.InputError` listing the operation modes
    (:data:`OPERATION_MODES`); ``"4DOF"``, the switch configuration's internal mode, is accepted
    but not listed.
    """
    if isinstance(mode, Mode):
        return mode
    if isinstance(mode, str):
        m = MODES.get(mode.strip().upper())
        if m is not None:
            return m
    raise InputError(f"unknown mode {mode!r}; the operation modes are {' and '.join(OPERATION_MODES)}")
