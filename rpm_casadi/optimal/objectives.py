"""The objectives of an optimal motion and their checks.

- ``time``: the total duration, each phase's final time free.
- ``effort``: ``integral of F^T W F dt`` over a given duration per phase [N^2 s].
- ``energy``: ``integral of sum_i |f_i d_i'| dt`` over a given duration per phase [J], the
  mechanical work the actuators do, counting braking as work too. ``|p|`` is not smooth at
  ``p = 0``, so each power ``p_i = f_i d_i'`` is written ``|p_i| = p_i + 2 s_i`` with one slack
  variable ``s_i >= max(0, -p_i)`` (``s_i >= 0``, ``s_i >= -p_i``, minimised: equal at the optimum):
  no smoothing error, and IPOPT sees smooth functions only. ``sum_i p_i = tau^T qd`` whatever the
  split, so only the slacks see it.

With drives that have torque constants and resistances (``ForceSplit(..., drives=D)``) ``energy``
is the electrical energy instead, ``integral of sum_i (max(0, tm_i w_i) + R_i (tm_i / kt_i)^2) dt``
[J] (braking power not recovered), or with ``regen=True`` ``integral of sum_i (tm_i w_i +
R_i (tm_i / kt_i)^2) dt`` (recovered); ``max(0, p)`` through an epigraph slack, exact at the
optimum (:mod:`.drive_terms`). Drives without them keep the mechanical energy above.

The effort (and the RMS torque) is the trapezoidal rule on every interval of the transcription (the
forces at both ends of each interval are decision variables); both energies are Simpson's rule with
the interval's midpoint as well (the motion and the forces carried there), so that no power can
hide between the nodes.
"""

from __future__ import annotations

from ..drives.model import Drives
from ..errors import InputError

__all__ = ["OBJECTIVES", "REGULARISATION", "check_objective", "check_regen", "is_electrical"]

#: The objective names.
OBJECTIVES = ("time", "effort", "energy")

#: Weight of the normalised effort added to ``time`` and ``energy`` (whose force split is otherwise not unique):
#: among the equally good splits it picks the one of least F^T W F, the ``exact`` split, at a relative cost this small.
REGULARISATION = {"time": 1e-6, "effort": 0.0, "energy": 1e-4}


def check_objective(objective: str, duration: float | None) -> str:
    """The objective's name, checked against the duration it needs; returns the lower-case name."""
    if not isinstance(objective, str) or objective.strip().lower() not in OBJECTIVES:
        raise InputError(f"unknown objective {objective!r}; use one of {', '.join(OBJECTIVES)}")
    name = objective.strip().lower()
    if name == "time":
        if duration is not None:
            raise InputError("the time objective chooses the duration itself; do not give a duration")
        return name
    if duration is None:
        raise InputError(f"the {name} objective needs a duration (the integral runs over it): give --duration S")
    if not (isinstance(duration, (int, float)) and duration > 0 and duration < float("inf")):
        raise InputError(f"duration must be a positive number of seconds, got {duration!r}")
    return name


def is_electrical(objective: str, drives: Drives | None) -> bool:
    """Whether ``objective`` with ``drives`` is the electrical energy (drives with kt and R on every drive)."""
    return objective == "energy" and drives is not None and drives.kt is not None and drives.R is not None


def check_regen(regen: object, objective: str, drives: Drives | None) -> bool:
    """Check ``regen=`` (braking power recovered): a bool, and True only with the electrical energy objective."""
    if not isinstance(regen, bool):
        raise InputError(f"regen must be True or False, got {regen!r}")
    if regen and not is_electrical(objective, drives):
        raise InputError("regen (braking power recovered) is for the energy objective with drives that have "
                         "torque_constant and resistance (the electrical energy); drop it or give such drives")
    return regen
