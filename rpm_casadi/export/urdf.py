"""URDF export: the spanning tree of :mod:`.tree` as URDF, its loop closures as extra elements and a YAML sidecar.

URDF describes trees only. The file holds the nine-joint spanning tree (the same joints, names and
coordinates as the MJCF: :func:`~rpm_casadi.export.mjcf_state` gives their values), with the
bodies' masses, inertias and joint limits from the :class:`~rpm_casadi.description.Parameters`; the
two loop closures (ball joints at B1 and B2) follow as ``<loop_joint>`` elements, which tree-only
readers (urdfdom, Pinocchio's parser, viewers) skip, and are listed again in a YAML sidecar
(:func:`urdf_loops`) for the tools that close loops from a separate file. Links:

- ``base`` (the base frame o, z up), ``slider1``, ``link1``, ``slider2``, ``link2``, ``slider3``, ``rotor4``,
  ``link3``, ``cross3`` (the massless cross of limb 3's upper U joint);
- ``platform_body``: the platform, its frame at B3 with the platform's axes (joint ``u3_upper_v``
  turns about its v axis there), its centre of mass at (0, -a, 0);
- ``platform``: a massless link at o' with the platform frame (fixed to ``platform_body``).

Each link frame is its joint's frame, laid out so that a joint coordinate of 0 is the zero of the
angle or length it stands for (the MJCF's ``ref`` values are not needed here).
"""

from __future__ import annotations

import math

import numpy as np

from .._version import __version__
from ..description.parameters import Parameters
from ..mechanism.resolve import MechanismLike, as_mechanism
from .tree import JOINTS, joint_ranges
from .tree import fmt_number as _num
from .tree import fmt_vector as _vec

__all__ = ["LOOPS", "to_urdf", "urdf_loops"]

#: The loop closures: name, (link, point in its frame), (link, point in its frame); points as
#: functions of (a, L) [m]. Both are ball joints: the two points coincide.
LOOPS = (
    ("loop1", "link1", lambda a, L: (0.0, 0.0, L), "platform", lambda a, L: (-a, 0.0, 0.0)),
    ("loop2", "link2", lambda a, L: (0.0, 0.0, L), "platform", lambda a, L: (a, 0.0, 0.0)),
)

#: (joint, type, parent, child, origin xyz as a function of (a, L), axis).
_TREE = (
    ("d1", "prismatic", "base", "slider1", lambda a, L: (0.0, 0.0, 0.0), (-1, 0, 0)),
    ("r1", "revolute", "slider1", "link1", lambda a, L: (0.0, 0.0, 0.0), (0, 1, 0)),
    ("d2", "prismatic", "base", "slider2", lambda a, L: (0.0, 0.0, 0.0), (1, 0, 0)),
    ("r2", "revolute", "slider2", "link2", lambda a, L: (0.0, 0.0, 0.0), (0, 1, 0)),
    ("d3", "prismatic", "base", "slider3", lambda a, L: (0.0, 0.0, 0.0), (0, 1, 0)),
    ("d4", "revolute", "slider3", "rotor4", lambda a, L: (0.0, 0.0, 0.0), (0, 1, 0)),
    ("u3_lower", "revolute", "rotor4", "link3", lambda a, L: (0.0, 0.0, 0.0), (1, 0, 0)),
    ("u3_upper_w", "revolute", "link3", "cross3", lambda a, L: (0.0, 0.0, L), (1, 0, 0)),
    ("u3_upper_v", "revolute", "cross3", "platform_body", lambda a, L: (0.0, 0.0, 0.0), (0, 1, 0)),
)

_WHAT = {
    "d1": "slider 1 at P1 = (-d1, 0, 0): coordinate d1, actuated by f1 [N]",
    "r1": "link 1 about y: its angle from z",
    "d2": "slider 2 at P2 = (d2, 0, 0): coordinate d2, actuated by f2 [N]",
    "r2": "link 2 about y: its angle from z",
    "d3": "slider 3 at P3 = (0, d3, 0): coordinate d3, actuated by f3 [N]",
    "d4": "the rotary input of limb 3 about y (lower U joint, first axis): d4, actuated by f4 [N m]",
    "u3_lower": "link 3 about w = Ry(d4) e_x (lower U joint, second axis)",
    "u3_upper_w": "upper U joint of limb 3 at B3, first axis w",
    "u3_upper_v": "upper U joint of limb 3 at B3, second axis: the platform's v",
}


def _inertial(mass: float, com: tuple[float, float, float], inertia: np.ndarray) -> str:
    """An ``<inertial>`` element: mass [kg], centre of mass and inertia about it [kg m^2], link frame."""
    J = inertia
    return (f'    <inertial>\n      <origin xyz="{_vec(com)}" rpy="0 0 0"/>\n      <mass value="{_num(mass)}"/>\n'
            f'      <inertia ixx="{_num(J[0, 0])}" ixy="{_num(J[0, 1])}" ixz="{_num(J[0, 2])}" iyy="{_num(J[1, 1])}" '
            f'iyz="{_num(J[1, 2])}" izz="{_num(J[2, 2])}"/>\n    </inertial>')


def _links(p: Parameters) -> list[str]:
    a, L = p.a, p.L
    assert p.I_links is not None and p.I_platform is not None
    rod = [np.diag([i, i, 0.0]) for i in p.I_links]
    zero = np.zeros((3, 3))
    bodies = [
        ("base", "the base frame o{x, y, z}, z up (fixed)", None),
        ("slider1", "slider 1 (translates only)", (p.m_sliders[0], (0.0, 0.0, 0.0), zero)),
        ("link1", "link 1, along its z axis, centre of mass at mid-length", (p.m_links[0], (0.0, 0.0, L / 2), rod[0])),
        ("slider2", "slider 2", (p.m_sliders[1], (0.0, 0.0, 0.0), zero)),
        ("link2", "link 2", (p.m_links[1], (0.0, 0.0, L / 2), rod[1])),
        ("slider3", "slider 3", (p.m_sliders[2], (0.0, 0.0, 0.0), zero)),
        ("rotor4", "the rotor of actuator 4: I_rotor about y", (0.0, (0.0, 0.0, 0.0), np.diag([0.0, p.I_rotor, 0.0]))),
        ("link3", "link 3", (p.m_links[2], (0.0, 0.0, L / 2), rod[2])),
        ("cross3", "the cross of limb 3's upper U joint (massless)", (0.0, (0.0, 0.0, 0.0), zero)),
        ("platform_body", "the platform; frame at B3 with the platform's axes (u, v, w), centre of mass at o'",
         (p.m_platform, (0.0, -a, 0.0), np.array(p.I_platform))),
        ("platform", "o' with the platform frame (massless marker)", None),
    ]
    out = []
    for name, what, inertial in bodies:
        out.append(f"  <!-- {what} -->")
        out.append(f'  <link name="{name}">' if inertial else f'  <link name="{name}"/>')
        if inertial:
            out += [_inertial(*inertial), "  </link>"]
    return out


def _joints(p: Parameters) -> list[str]:
    rng = joint_ranges(p)
    out = []
    for name, kind, parent, child, origin, axis in _TREE:
        lo, hi = rng[name]
        if not (math.isfinite(lo) and math.isfinite(hi)):
            lo, hi = (-math.pi, math.pi) if kind == "revolute" else (-1e3, 1e3)
        out += [
            f"  <!-- {name}: {_WHAT[name]} -->",
            f'  <joint name="{name}" type="{kind}">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{child}"/>',
            f'    <origin xyz="{_vec(origin(p.a, p.L))}" rpy="0 0 0"/>',
            f'    <axis xyz="{" ".join(str(c) for c in axis)}"/>',
            f'    <limit lower="{_num(lo)}" upper="{_num(hi)}" effort="1e9" velocity="1e9"/>',
            "  </joint>",
        ]
    out += [
        "  <!-- o' on the platform: fixed -->",
        '  <joint name="platform_origin" type="fixed">',
        '    <parent link="platform_body"/>',
        '    <child link="platform"/>',
        f'    <origin xyz="0 {_num(-p.a)} 0" rpy="0 0 0"/>',
        "  </joint>",
    ]
    return out


def to_urdf(mech: MechanismLike, *, params: Parameters | None = None, loops_file: str | None = None) -> str:
    """The URDF text of the mechanism's spanning tree with its loop closures (see the module docstring).

    Parameters
    ----------
    mech : Mechanism or mode name
        The mechanism (a mode builds one with ``params``); the tree is the same in both modes.
    loops_file : str, optional
        The sidecar's file name, to name in the file's comment.

    Returns
    -------
    str
        The XML document. Joint limits: the strokes and d4 range, and the ranges of the link angles
        that the parameters' joint-angle limits imply (docs/export.md); effort and velocity are not
        limited by the parameters (written as 1e9).
    """
    m = as_mechanism(mech, params=params)
    p = m.params
    a, L = p.a, p.L
    closures = []
    for name, l1, p1, l2, p2 in LOOPS:
        closures += [
            f'  <loop_joint name="{name}" type="spherical">',
            f'    <parent link="{l1}"><origin xyz="{_vec(p1(a, L))}"/></parent>',
            f'    <child link="{l2}"><origin xyz="{_vec(p2(a, L))}"/></child>',
            "  </loop_joint>",
        ]
    side = f" (and in {loops_file})" if loops_file else ""
    return "\n".join([
        '<?xml version="1.0" encoding="utf-8"?>',
        "<!-- The 2PRU-PUU reconfigurable parallel mechanism (Sun et al., Mech. Sci. 15, 249, 2024): its spanning",
        f"     tree, written by rpm-casadi {__version__}. SI units: m, kg, rad. Joints (d1..d4 actuated):",
        f"     {', '.join(JOINTS)}; each coordinate is absolute (rpm_casadi.mjcf_state gives them at a pose).",
        f"     The loops are closed by the two <loop_joint> elements at the end{side}: ball joints whose",
        "     two points coincide. Tree-only readers skip them. See docs/export.md of rpm-casadi. -->",
        '<robot name="rpm-2PRU-PUU">',
        *_links(p),
        *_joints(p),
        "  <!-- Loop closures (an extension: not URDF): the parent link's point and the child link's point,",
        "       each in its link's frame [m], coincide. -->",
        *closures,
        "</robot>",
        "",
    ])


def urdf_loops(mech: MechanismLike, *, params: Parameters | None = None, urdf_file: str | None = None) -> str:
    """The YAML sidecar: the URDF's loop closures, actuated joints and the mode lock (written by hand, no YAML library).

    Keys: ``robot``, ``urdf`` (the file, if given), ``actuated`` (joint names, toolkit order), ``closures``
    (each ``name``, ``type: ball``, ``link1``/``point1``, ``link2``/``point2``: points in the links'
    frames [m] that coincide), ``mode`` and ``mode_lock`` (the equation that keeps the reconfigurable
    joint in the mode; implied by the closures away from the switch configuration).
    """
    m = as_mechanism(mech, params=params)
    a, L = m.params.a, m.params.L
    lock = {"1R2T": "u3_upper_w + u3_lower = 0  # phi = 0", "2R1T": "u3_upper_v = 0  # theta = d4"}
    lines = [
        f"# Loop closures of the rpm-casadi URDF of the 2PRU-PUU (rpm-casadi {__version__}); SI units.",
        "robot: rpm-2PRU-PUU",
        *([f"urdf: {urdf_file}"] if urdf_file else []),
        "actuated: [d1, d2, d3, d4]   # coordinates of the toolkit's d; forces f1..f4 along them",
        "closures:",
    ]
    for name, l1, p1, l2, p2 in LOOPS:
        lines += [
            f"  - name: {name}",
            "    type: ball          # 3 equations: point1 on link1 = point2 on link2",
            f"    link1: {l1}",
            f"    point1: [{', '.join(_num(v) for v in p1(a, L))}]",
            f"    link2: {l2}",
            f"    point2: [{', '.join(_num(v) for v in p2(a, L))}]",
        ]
    lines += [f"mode: {m.mode.name}"]
    if m.mode.name in lock:
        lines += [f"mode_lock: {lock[m.mode.name]}"]
    return "\n".join(lines) + "\n"
