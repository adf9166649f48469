"""Independent verification of the model (in place of the paper's ADAMS check).

Nothing here shares code with :mod:`rpm_casadi.model` except the
:class:`~rpm_casadi.model.Parameters` object:

- :mod:`.multibody`: the full-coordinate model, eight rigid bodies and ten joints,
  Newton-Euler with constraint multipliers (Lagrange's equations of the first kind);
- :mod:`.pinocchio_check`: the same mechanism in Pinocchio (optional extra ``verify``);
- :mod:`.simulation`: forward simulation with feedforward forces and a weak PD;
- :mod:`.protocol`: the paper's protocol (impose d1-d3 and f4, recover f1-f3);
- :mod:`.report`: every check on a motion, with tolerances, for ``rpm-casadi verify``.
"""

from .bodies import BODY_NAMES, Poses, body_poses
from .constraints import Constraints, mechanism_joints
from .motion import ModeMotion, mode_motion
from .multibody import (EXTENDED_EPS, METHODS, SWITCH_TOL, BodyMotion, FullCoordinateModel,
                        FullCoordinateResult)

__all__ = [
    "BODY_NAMES", "BodyMotion", "Constraints", "EXTENDED_EPS", "FullCoordinateModel",
    "FullCoordinateResult", "METHODS", "ModeMotion", "Poses", "SWITCH_TOL", "body_poses",
    "mechanism_joints", "mode_motion",
]
