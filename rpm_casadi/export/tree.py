"""The spanning tree that the MJCF and URDF exports share, and its joint coordinates at a pose.

The mechanism is cut into a tree of nine 1-DOF joints, rooted at the base (world):

===  ==============  =======  ==========  ===============================================================
 #   joint           type     body moved  coordinate [m or rad]
===  ==============  =======  ==========  ===============================================================
 0   ``d1``          slide    slider1     d1: slider 1 at P1 = (-d1, 0, 0), axis -x (actuated, ``f1``)
 1   ``r1``          hinge    link1       angle of link 1 from z about y: n1 = Ry(r1) e_z
 2   ``d2``          slide    slider2     d2: slider 2 at P2 = (d2, 0, 0), axis +x (actuated, ``f2``)
 3   ``r2``          hinge    link2       angle of link 2 from z about y: n2 = Ry(r2) e_z
 4   ``d3``          slide    slider3     d3: slider 3 at P3 = (0, d3, 0), axis +y (actuated, ``f3``)
 5   ``d4``          hinge    rotor4      d4: the rotary input, about y (actuated, ``f4``)
 6   ``u3_lower``    hinge    link3       link 3 about w = Ry(d4) e_x: n3 = Ry(d4) Rx(u3_lower) e_z
 7   ``u3_upper_w``  hinge    cross3      upper U joint of limb 3, first axis w, at B3
 8   ``u3_upper_v``  hinge    platform    upper U joint of limb 3, second axis v (platform y), at B3
===  ==============  =======  ==========  ===============================================================

so that the platform orientation is ``R = Ry(d4) Rx(u3_lower + u3_upper_w) Ry(u3_upper_v)``. Limb 3
(PUU) carries the platform; limbs 1 and 2 end at the tips of their links and are closed on the
platform by ball joints at B1 and B2 (three equations each, MuJoCo's ``connect``). Those balls
stand for the U joints of limbs 1 and 2 without changing the mechanism: the two closures put
B1 and B2, and so o' and the platform axis u, in the x-z plane, which is all the two U joints add
(their second constraint, u in the x-z plane, is implied). The perpendicular axes of limb 3's
upper U joint stay in the tree, so the mode constraint ``sin(phi) sin(theta - d4) = 0`` holds as
in the mechanism. 9 coordinates, 6 closure equations: 3 DOF (4 instantaneously at the switch).

Every coordinate is the *absolute* value: a slide coordinate equals the toolkit's ``d_i``, a hinge
coordinate the angle above, not an offset from some reference pose. The exports place the bodies
at :data:`REFERENCE_Q4` (the switch configuration, where the platform frame is the base frame) and
state those values as the joints' reference (MJCF ``ref``; in the URDF the joint origins are laid
out so that zero is the angle's zero).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.parameters import Parameters
from ..mechanism.resolve import MechanismLike, as_mechanism
from ..model.batch import as_batch, evaluate
from ..model.kinematics import geometry, rot_y

__all__ = ["JOINTS", "ACTUATED", "HINGES", "REFERENCE_Q4", "tree_function", "tree_coordinates", "mjcf_state",
           "joint_ranges", "fmt_number", "fmt_vector"]

#: The tree's joints in MuJoCo's qpos order (and the URDF's joint names).
JOINTS = ("d1", "r1", "d2", "r2", "d3", "d4", "u3_lower", "u3_upper_w", "u3_upper_v")
#: The actuated joints, in the toolkit's order d1..d4; their motors are named f1..f4.
ACTUATED = ("d1", "d2", "d3", "d4")
#: Which of JOINTS are hinges (the others slide).
HINGES = ("r1", "r2", "d4", "u3_lower", "u3_upper_w", "u3_upper_v")
#: The pose the exported bodies are laid out at, q4 = (theta, phi, x, z) [rad, rad, m, m]: the
#: switch configuration of the paper's motions (theta = phi = x = 0, z = 230 mm).
REFERENCE_Q4 = (0.0, 0.0, 0.0, 0.23)


def _link_angle(n: ca.SX) -> ca.SX:
    """Angle about y of a direction in the x-z plane, measured from z: n = Ry(angle) e_z."""
    return ca.atan2(n[0], n[2])


@lru_cache(maxsize=16)
def tree_function(params: Parameters) -> ca.Function:
    """CasADi Function ``q4 (4,) -> joints (9,)``: the tree's coordinates (order :data:`JOINTS`).

    Built from the model's closed-form position analysis (:func:`rpm_casadi.model.kinematics.geometry`).
    """
    q4 = ca.SX.sym("q4", 4)
    geo = geometry(q4, params)
    n = [(geo.B[i] - geo.P[i]) / params.L for i in range(3)]
    d4 = geo.d[3]
    n3 = n[2]
    lower = ca.atan2(-n3[1], n3[0] * ca.sin(d4) + n3[2] * ca.cos(d4))
    Mp = ca.mtimes(rot_y(-d4), geo.R)                    # = Rx(lower + upper_w) Ry(upper_v)
    upper_w = ca.atan2(Mp[2, 1], Mp[1, 1]) - lower
    upper_w = ca.atan2(ca.sin(upper_w), ca.cos(upper_w))  # wrapped to (-pi, pi]
    upper_v = ca.atan2(Mp[0, 2], Mp[0, 0])
    out = ca.vertcat(geo.d[0], _link_angle(n[0]), geo.d[1], _link_angle(n[1]), geo.d[2], d4,
                     lower, upper_w, upper_v)
    return ca.Function("tree_coordinates", [q4], [out], ["q4"], ["joints"])


def tree_coordinates(params: Parameters, q4: ArrayLike) -> NDArray[np.float64]:
    """The tree's coordinates (N, 9) at poses q4 (N, 4) [rad, rad, m, m] (no reach check)."""
    arr, _ = as_batch(q4, 4, "q4")
    return evaluate(tree_function(params), len(arr), arr)[0]


def mjcf_state(mech: MechanismLike, q: ArrayLike, *, params: Parameters | None = None) -> NDArray[np.float64]:
    """MuJoCo's ``qpos`` of the exported model at a pose: every joint of the tree.

    Parameters
    ----------
    mech : Mechanism or mode name
        The mechanism (a mode builds one with ``params``); ``q`` is in its coordinates.
    q : array, shape (n,) or (N, n) [rad, m]
        Pose(s), e.g. ``(theta, x, z)`` in 1R2T.

    Returns
    -------
    qpos : array, shape (9,) or (N, 9) [m for d1-d3, rad for the others]
        In the order of :data:`JOINTS` (``d1, r1, d2, r2, d3, d4, u3_lower, u3_upper_w,
        u3_upper_v``), which is MuJoCo's qpos order for the file :func:`~rpm_casadi.export.to_mjcf`
        writes; the URDF's joints of the same names take the same values (Pinocchio: map by name).
        The four actuated entries equal ``mech.ik(q)``.

    Raises :class:`~rpm_casadi.errors.WorkspaceError` for a pose out of reach or outside the limits.
    """
    m = as_mechanism(mech, params=params)
    arr, single = as_batch(q, m.dof, "q")
    m.check_reach(arr)
    out = tree_coordinates(m.params, m.to_q4(arr).reshape(-1, 4))
    return out[0] if single else out


def fmt_number(x: float) -> str:
    """A float as the shortest text that reads back to the same double (no ``-0``)."""
    x = float(x)
    return "0" if x == 0 else repr(x)


def fmt_vector(values: Sequence[float] | np.ndarray) -> str:
    return " ".join(fmt_number(v) for v in values)


def joint_ranges(p: Parameters) -> dict[str, tuple[float, float]]:
    """Each joint's range [m or rad] from the parameters' limits (see docs/export.md)."""
    half = math.pi / 2
    (b1, b2, b3), (_, _, g3) = p.base_joint_range, p.platform_joint_range
    return {
        "d1": p.d1_range, "d2": p.d2_range, "d3": p.d3_range, "d4": p.d4_range,
        # angle between link and slider axis = pi/2 - r1 (limb 1), pi/2 + r2 (limb 2), pi/2 - u3_lower
        "r1": (half - b1[1], half - b1[0]), "r2": (b2[0] - half, b2[1] - half),
        "u3_lower": (half - b3[1], half - b3[0]),
        # cos(gamma_3) = cos(upper_w) cos(upper_v): the box |angle| <= gamma_3,max holds the admissible set
        "u3_upper_w": (-g3[1], g3[1]), "u3_upper_v": (-g3[1], g3[1]),
    }
