"""MJCF (MuJoCo) export: the mechanism as a MuJoCo model, written without MuJoCo.

The kinematic tree of :mod:`.tree` (nine 1-DOF joints), the bodies' masses and inertias from
the :class:`~rpm_casadi.description.Parameters`, the two loop closures as ``connect`` equality
constraints between sites, force actuators ``f1..f4`` (``motor``, gear 1) on the actuated joints
``d1..d4``, a site ``platform`` at o' with the platform frame, and keyframes at the paper's poses
with ``ctrl`` set to the toolkit's static forces there. See docs/export.md.

The closure settings (:class:`MujocoSettings`) are part of the file: MuJoCo's equality constraints
are soft, and how far a closure opens under load depends on ``solref``, ``solimp`` and the time
step together; the defaults are the ones the MuJoCo check (:func:`rpm_casadi.verify_mujoco`) was
tuned and is tested with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._version import __version__
from ..description.parameters import Parameters
from ..errors import InputError
from ..mechanism.mechanism import Mechanism
from ..mechanism.resolve import MechanismLike, as_mechanism
from ..trajectories import PAPER_DURATION, paper_motion
from .tree import ACTUATED, JOINTS, REFERENCE_Q4, joint_ranges, tree_coordinates
from .tree import fmt_number as _num
from .tree import fmt_vector as _vec

__all__ = ["INTEGRATORS", "MujocoSettings", "to_mjcf", "keyframe_poses"]

#: MuJoCo's integrators (the ``integrator`` attribute of ``<option>``).
INTEGRATORS = ("Euler", "implicit", "implicitfast", "RK4")


@dataclass(frozen=True, kw_only=True)
class MujocoSettings:
    """The simulation settings written into the MJCF file.

    Attributes
    ----------
    timestep : float [s]
        MuJoCo's time step (``<option timestep>``).
    integrator : str
        One of :data:`INTEGRATORS`.
    solref : (float, float), optional
        ``(timeconst [s], dampratio)`` of the equality constraints (loop closures and mode locks);
        default ``(2 timestep, 1)``, the stiffest MuJoCo advises (``timeconst >= 2 timestep`` is
        checked; ``(-stiffness, -damping)``, MuJoCo's direct form, is accepted as it is).
    solimp : (float, float, float, float, float)
        ``(dmin, dmax, width [m], midpoint, power)`` of the equality constraints; ``dmin, dmax`` in
        (0, 1); default 0.9999 (MuJoCo's largest) throughout.

    The defaults keep the closure error of the paper's motions below the tolerance that
    :func:`rpm_casadi.verify_mujoco` states (see docs/export.md).
    """

    timestep: float = 5e-4
    integrator: str = "implicitfast"
    solref: tuple[float, float] | None = None
    solimp: tuple[float, float, float, float, float] = (0.9999, 0.9999, 1e-3, 0.5, 2.0)

    def __post_init__(self) -> None:
        if not (isinstance(self.timestep, (int, float)) and math.isfinite(self.timestep) and self.timestep > 0):
            raise InputError(f"timestep must be a positive number of seconds, got {self.timestep!r}")
        if self.integrator not in INTEGRATORS:
            raise InputError(f"integrator must be one of {', '.join(INTEGRATORS)}, got {self.integrator!r}")
        solref = (2.0 * self.timestep, 1.0) if self.solref is None else _floats("solref", self.solref, 2)
        solimp = _floats("solimp", self.solimp, 5)
        direct = solref[0] < 0 and solref[1] < 0     # (-stiffness, -damping), MuJoCo's direct form
        if not direct and (solref[0] < 2 * self.timestep or solref[1] <= 0):
            raise InputError(f"solref = {solref}: the time constant must be at least twice the time step "
                             f"({2 * self.timestep:g} s) and the damping ratio positive")
        if not (0 < solimp[0] < 1 and 0 < solimp[1] < 1 and solimp[2] > 0):
            raise InputError(f"solimp = {solimp}: dmin and dmax must lie in (0, 1) and the width be positive")
        object.__setattr__(self, "timestep", float(self.timestep))
        object.__setattr__(self, "solref", solref)
        object.__setattr__(self, "solimp", solimp)


def _floats(name: str, value: object, n: int) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise InputError(f"{name} must be {n} numbers, got {value!r}") from None
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise InputError(f"{name} must be {n} finite numbers, got {value!r}")
    return out


def keyframe_poses(mech: Mechanism) -> list[tuple[str, np.ndarray]]:
    """The keyframes' names and poses (in the mode's coordinates) for ``mech``.

    1R2T and 2R1T: the start, middle (half-time) and end of the mode's paper motion (Eq. 37 or
    38); 4DOF: the reference pose (the switch configuration).
    """
    if mech.mode.name not in ("1R2T", "2R1T"):
        return [("reference", np.array(REFERENCE_Q4))]
    td = PAPER_DURATION
    q = paper_motion(mech.mode.name, td).evaluate(np.array([0.0, td / 2, td]))[0]
    return list(zip(("start", "middle", "end"), q, strict=True))


def _range(lo: float, hi: float) -> str:
    """`` range="lo hi"`` for finite limits, nothing for a joint without them."""
    return f' range="{_num(lo)} {_num(hi)}"' if math.isfinite(lo) and math.isfinite(hi) else ""


#: Inertia [kg m^2] given where the parameters have none but MuJoCo needs a positive value: about the
#: axes a body never turns about (the sliders', the rotor's x and z) it cannot act; about the links' own
#: axes it adds 1e-9 kg m^2 where the toolkit has none (link 3 spins about its axis with d4: a change of
#: order 1e-7 of its rotational inertia).
FILL_INERTIA = 1e-9


def _quat_xy(ax: float, ay: float) -> np.ndarray:
    """The quaternion (w, x, y, z) of Rx(ax) Ry(ay)."""
    qx = np.array([math.cos(ax / 2), math.sin(ax / 2), 0.0, 0.0])
    cy, sy = math.cos(ay / 2), math.sin(ay / 2)
    w, x, y, z = qx
    return np.array([w * cy - y * sy, x * cy - z * sy, w * sy + y * cy, z * cy + x * sy])


def _limb_lines(k: int, p: Parameters, r: dict[str, float], rng: dict[str, str]) -> list[str]:
    """Limb k = 1 or 2 (PRU): slider body, link body, the tip site B_k."""
    sign, rgba = (-1, ".8 .2 .2 1") if k == 1 else (1, ".2 .6 .2 1")
    d, rj = f"d{k}", f"r{k}"
    I_l, fill, w = p.I_links, FILL_INERTIA, 0.25 * p.a
    assert I_l is not None
    return [
        f'    <!-- Limb {k} (PRU): slider {k} at P{k} = ({"-" if k == 1 else ""}d{k}, 0, 0), joint {d} = d{k} '
        f'(axis {"-" if k == 1 else "+"}x); link {k} turns about y',
        f'         (joint {rj}: its angle from z); the tip B{k} is closed on the platform by connect "loop{k}". -->',
        f'    <body name="slider{k}" pos="{_num(sign * r[d])} 0 0">',
        f'      <inertial pos="0 0 0" mass="{_num(p.m_sliders[k - 1])}" diaginertia="{_vec((fill,) * 3)}"/>',
        f'      <joint name="{d}" type="slide" axis="{sign} 0 0" ref="{_num(r[d])}"{rng[d]}/>',
        f'      <geom type="box" size="{_num(w)} {_num(w)} {_num(w / 2)}" rgba="{rgba}"/>',
        f'      <body name="link{k}" axisangle="0 1 0 {_num(r[rj])}">',
        f'        <inertial pos="0 0 {_num(p.L / 2)}" mass="{_num(p.m_links[k - 1])}" '
        f'diaginertia="{_vec((I_l[k - 1], I_l[k - 1], fill))}"/>',
        f'        <joint name="{rj}" type="hinge" axis="0 1 0" ref="{_num(r[rj])}"{rng[rj]}/>',
        f'        <geom type="capsule" fromto="0 0 0 0 0 {_num(p.L)}" size="0.005" rgba="{rgba}"/>',
        f'        <site name="limb{k}_B{k}" pos="0 0 {_num(p.L)}" size="0.006"/>',
        '      </body>',
        '    </body>',
        '',
    ]


def _limb3_lines(p: Parameters, r: dict[str, float], rng: dict[str, str]) -> list[str]:
    """Limb 3 (PUU) and the platform hanging from it."""
    L, a, fill, w = p.L, p.a, FILL_INERTIA, 0.25 * p.a
    I_l = p.I_links
    assert I_l is not None and p.I_platform is not None
    Ip = np.array(p.I_platform)
    g1, g2 = r["u3_upper_w"], r["u3_upper_v"]
    # The platform body in link 3's frame at the reference pose: orientation Rx(g1) Ry(g2), B3 at (0, 0, L).
    pos = (0.0, -a * math.cos(g1), L - a * math.sin(g1))
    axis_w = (math.cos(g2), 0.0, math.sin(g2))     # w in the platform frame: Ry(-g2) e_x
    I_r = max(p.I_rotor, fill)
    return [
        '    <!-- Limb 3 (PUU), the trunk of the tree. Slider 3 at P3 = (0, d3, 0), joint d3 = d3 (axis +y), with',
        '         the rotor of actuator 4 on it (its lower U joint\'s first axis): joint d4 = d4 about y. The',
        '         rotor has no mass of its own (slider 3\'s sits on the axis) and I_rotor about y. -->',
        f'    <body name="slider3" pos="0 {_num(r["d3"])} 0">',
        f'      <inertial pos="0 0 0" mass="{_num(p.m_sliders[2])}" diaginertia="{_vec((I_r, p.I_rotor, I_r))}"/>',
        f'      <joint name="d3" type="slide" axis="0 1 0" ref="{_num(r["d3"])}"{rng["d3"]}/>',
        f'      <joint name="d4" type="hinge" axis="0 1 0" ref="{_num(r["d4"])}"{rng["d4"]}/>',
        f'      <geom type="box" size="{_num(w)} {_num(w)} {_num(w / 2)}" rgba=".2 .3 .8 1"/>',
        '      <geom type="cylinder" fromto="0 -0.012 0 0 0.012 0" size="0.012" rgba=".3 .4 .9 1"/>',
        '      <!-- Link 3 turns about w = Ry(d4) e_x, the lower U joint\'s second axis (joint u3_lower). -->',
        f'      <body name="link3" axisangle="1 0 0 {_num(r["u3_lower"])}">',
        f'        <inertial pos="0 0 {_num(L / 2)}" mass="{_num(p.m_links[2])}" '
        f'diaginertia="{_vec((I_l[2], I_l[2], fill))}"/>',
        f'        <joint name="u3_lower" type="hinge" axis="1 0 0" ref="{_num(r["u3_lower"])}"{rng["u3_lower"]}/>',
        f'        <geom type="capsule" fromto="0 0 0 0 0 {_num(L)}" size="0.005" rgba=".2 .3 .8 1"/>',
        '        <!-- The platform: origin o\' (its centre of mass), axes (u, v, w). It hangs from the upper U',
        '             joint of limb 3 at B3: about w (joint u3_upper_w), then about its own v axis (u3_upper_v);',
        '             R = Ry(d4) Rx(u3_lower + u3_upper_w) Ry(u3_upper_v) = Ry(theta) Rx(phi). -->',
        f'        <body name="platform" pos="{_vec(pos)}" quat="{_vec(_quat_xy(g1, g2))}">',
        f'          <inertial pos="0 0 0" mass="{_num(p.m_platform)}" '
        f'fullinertia="{_vec((Ip[0, 0], Ip[1, 1], Ip[2, 2], Ip[0, 1], Ip[0, 2], Ip[1, 2]))}"/>',
        f'          <joint name="u3_upper_w" type="hinge" pos="0 {_num(a)} 0" axis="{_vec(axis_w)}" '
        f'ref="{_num(g1)}"{rng["u3_upper_w"]}/>',
        f'          <joint name="u3_upper_v" type="hinge" pos="0 {_num(a)} 0" axis="0 1 0" '
        f'ref="{_num(g2)}"{rng["u3_upper_v"]}/>',
        f'          <geom type="cylinder" size="{_num(a)} 0.003" rgba=".9 .7 .1 .8"/>',
        '          <!-- o\' with the platform frame: its xpos is (x, 0, z), its xmat R = Ry(theta) Rx(phi). -->',
        '          <site name="platform" pos="0 0 0" size="0.008"/>',
        f'          <site name="platform_B1" pos="{_num(-a)} 0 0" size="0.006"/>',
        f'          <site name="platform_B2" pos="{_num(a)} 0 0" size="0.006"/>',
        f'          <site name="platform_B3" pos="0 {_num(a)} 0" size="0.006"/>',
        '        </body>',
        '      </body>',
        '    </body>',
    ]


def _body_lines(p: Parameters, ref: np.ndarray) -> list[str]:
    """The worldbody: base, three limbs, platform (bodies laid out at the reference pose)."""
    r = dict(zip(JOINTS, ref.tolist(), strict=True))
    rng = {k: _range(*v) for k, v in joint_ranges(p).items()}
    rail = 1.5 * max(r["d1"], r["d2"], r["d3"])
    return [
        '  <worldbody>',
        '    <!-- The base frame o{x, y, z}, z up; the three slider rails along -x, +x and +y (display only). -->',
        '    <site name="base" pos="0 0 0" size="0.01"/>',
        *(f'    <geom name="rail{k + 1}" type="capsule" fromto="0 0 0 {_vec(e)}" size="0.004" rgba=".5 .5 .5 1"/>'
          for k, e in enumerate(((-rail, 0, 0), (rail, 0, 0), (0, rail, 0)))),
        '',
        *_limb_lines(1, p, r, rng),
        *_limb_lines(2, p, r, rng),
        *_limb3_lines(p, r, rng),
        '  </worldbody>',
    ]


def to_mjcf(mech: MechanismLike, *, params: Parameters | None = None, settings: MujocoSettings | None = None) -> str:
    """The MJCF text of the mechanism (see the module docstring and docs/export.md).

    Parameters
    ----------
    mech : Mechanism or mode name
        The mechanism; a mode builds one with ``params``. The mode picks the keyframes (its paper
        motion's poses); the model itself is the same for both modes.
    settings : MujocoSettings, optional
        Time step, integrator and the loop closures' ``solref``/``solimp``; default ``MujocoSettings()``.

    Returns
    -------
    str
        The XML document (MuJoCo 3.3 or later reads it: ``connect`` between sites).
    """
    m = as_mechanism(mech, params=params)
    s = MujocoSettings() if settings is None else settings
    if not isinstance(s, MujocoSettings):
        raise InputError(f"settings must be a MujocoSettings, got {type(s).__name__}")
    p = m.params
    ref = tree_coordinates(p, np.array(REFERENCE_Q4))[0]
    return "\n".join(_head(m, s) + _body_lines(p, ref) + _tail(m, s, ref))


def _head(m: Mechanism, s: MujocoSettings) -> list[str]:
    return [
        '<?xml version="1.0" encoding="utf-8"?>',
        '<!-- The 2PRU-PUU reconfigurable parallel mechanism (Sun et al., Mech. Sci. 15, 249, 2024) for MuJoCo,',
        f'     written by rpm-casadi {__version__}, locked in mode {m.mode.name}. SI units: m, kg, s, rad, N, N m.',
        f'     qpos = ({", ".join(JOINTS)}):',
        '     every joint coordinate is absolute (rpm_casadi.mjcf_state gives it at a pose);',
        '     ctrl = (f1, f2, f3, f4) = the toolkit\'s forces F. See docs/export.md of rpm-casadi. -->',
        f'<mujoco model="rpm-2PRU-PUU-{m.mode.name}">',
        '  <!-- Angles in radians; masses and inertias only from the <inertial> elements (geoms are for display). -->',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        '  <!-- Gravity g along -z. The time step and integrator belong with the equality constraints\' solref/solimp:',
        '       together they keep the loop closures shut to about 1e-7 m along the paper\'s motions. -->',
        f'  <option timestep="{_num(s.timestep)}" gravity="0 0 {_num(-m.params.g)}" integrator="{s.integrator}">',
        '    <flag contact="disable"/>',
        '  </option>',
        '  <default>',
        '    <!-- No collisions: the geoms only show the mechanism. -->',
        '    <geom contype="0" conaffinity="0" group="1"/>',
        '    <site group="2" rgba="1 1 1 .6"/>',
        '  </default>',
        '',
    ]


def _tail(m: Mechanism, s: MujocoSettings, ref: np.ndarray) -> list[str]:
    """Equality constraints, actuators, keyframes."""
    r = dict(zip(JOINTS, ref.tolist(), strict=True))
    assert s.solref is not None  # filled in by MujocoSettings
    eq = f'solref="{_vec(s.solref)}" solimp="{_vec(s.solimp)}"'
    mode = m.mode.name
    keys = keyframe_poses(m)
    qs = np.array([q for _, q in keys])
    m.check_reach(qs)
    qpos = tree_coordinates(m.params, m.to_q4(qs).reshape(-1, 4))
    F = np.atleast_2d(m.forces(qs, np.zeros_like(qs), np.zeros_like(qs)))
    # MuJoCo's joint equality reads y - y0 = a0 + a1 (x - x0), y0 and x0 the reference values.
    a0_1r2t, a0_2r1t = -(r["u3_upper_w"] + r["u3_lower"]), -r["u3_upper_v"]
    coords = ", ".join(m.mode.coordinates)
    return [
        '',
        '  <equality>',
        '    <!-- The loop closures: ball joints at B1 and B2 between the link tips and the platform. -->',
        f'    <connect name="loop1" site1="limb1_B1" site2="platform_B1" {eq}/>',
        f'    <connect name="loop2" site1="limb2_B2" site2="platform_B2" {eq}/>',
        '    <!-- The mode locks of the reconfigurable joint (limb 3\'s upper U), one active: 1R2T keeps phi = 0',
        '         (u3_upper_w = -u3_lower), 2R1T keeps theta = d4 (u3_upper_v = 0). Each is implied by the closures',
        '         away from the switch configuration; it keeps MuJoCo\'s soft closures from yielding along the',
        '         direction that leaves the mode, which they barely resist near the switch. -->',
        f'    <joint name="lock_1R2T" joint1="u3_upper_w" joint2="u3_lower" polycoef="{_num(a0_1r2t)} -1 0 0 0" '
        f'active="{str(mode == "1R2T").lower()}" {eq}/>',
        f'    <joint name="lock_2R1T" joint1="u3_upper_v" polycoef="{_num(a0_2r1t)} 0 0 0 0" '
        f'active="{str(mode == "2R1T").lower()}" {eq}/>',
        '  </equality>',
        '',
        '  <!-- Force actuators: ctrl = F, each positive along increasing d_i [N, N, N, N m]. -->',
        '  <actuator>',
        *(f'    <motor name="f{i + 1}" joint="{j}" gear="1"/>' for i, j in enumerate(ACTUATED)),
        '  </actuator>',
        '',
        '  <!-- Poses at rest; ctrl = the toolkit\'s static forces there (pinv split, W = I). -->',
        '  <keyframe>',
        *(line for k, (name, q) in enumerate(keys) for line in (
            f'    <!-- {name}: {mode} ({coords}) = ({", ".join(_num(v) for v in q)}) [rad, m] -->',
            f'    <key name="{name}" qpos="{_vec(qpos[k])}" ctrl="{_vec(F[k])}"/>')),
        '  </keyframe>',
        '</mujoco>',
        '',
    ]

