"""Mechanism parameters of the 2PRU-PUU: one immutable object, loadable from TOML.

Defaults are the paper's values (Sect. 4.5) and the assumptions of the reading
notes (docs/model.md): the platform is a thin disc of radius ``a``, the links are slender
rods, the rotor of actuator 4 has inertia 1e-4 kg m^2 about y, gravity is
9.81 m/s^2 along -z. All values are SI.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError, ParameterError
from ..io.atomic import atomic_write_text
from ..io.inputs import PARAMETER_FILE_LIMIT, read_input_text

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Parameters", "DEFAULT_PARAMETERS", "PARAMETER_BOUNDS", "load_parameters", "read_parameter_table"]

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]
Range = tuple[float, float]
Ranges3 = tuple[Range, Range, Range]

_DEG = math.pi / 180


def _round15(x: float) -> float:
    """``x`` to 15 significant digits: a derived default then prints as it reads (0.00051435, not
    0.0005143499999999999) and a printed file loads back the identical value."""
    return float(f"{x:.15g}")


def _disc_inertia(m: float, a: float) -> Mat3:
    """Thin disc of mass m [kg] and radius a [m] about its centre, axis w (15 significant digits)."""
    r, z = _round15(m * a * a / 4), _round15(m * a * a / 2)
    return ((r, 0.0, 0.0), (0.0, r, 0.0), (0.0, 0.0, z))


def _rod_inertia(m_links: Vec3, L: float) -> Vec3:
    """Slender rods of length L [m]: m L^2 / 12 about a transverse axis through the centre (15 digits)."""
    return tuple(_round15(m * L * L / 12) for m in m_links)  # type: ignore[return-value]


# Units and one-line descriptions, in the order the TOML file lists them.
_FIELDS: dict[str, tuple[str, str]] = {
    "a": ("m", "distance from the platform centre o' to each attachment point B_i"),
    "L": ("m", "length of every link P_i B_i"),
    "m_platform": ("kg", "mass of the moving platform (centre of mass at o')"),
    "m_links": ("kg", "masses of links 1-3 (centre of mass at mid-length)"),
    "m_sliders": ("kg", "masses of sliders 1-3 (translate along their axes only)"),
    "I_platform": ("kg m^2", "platform inertia tensor about o', platform frame (u, v, w)"),
    "I_links": ("kg m^2", "link inertia about any axis through its centre normal to the link"),
    "I_rotor": ("kg m^2", "rotor inertia of actuator 4 about y (rate d(d4)/dt)"),
    "g": ("m/s^2", "gravitational acceleration, acting along -z"),
    # The mechanism's range limits (rpm_casadi.description.workspace); every entry point checks them.
    "z_min": ("m", "the platform origin o' must stay strictly above this height (z > z_min)"),
    "d1_range": ("m", "stroke of slider 1, [lowest, highest] d1"),
    "d2_range": ("m", "stroke of slider 2, [lowest, highest] d2"),
    "d3_range": ("m", "stroke of slider 3, [lowest, highest] d3"),
    "d4_range": ("rad", "range of the rotary input d4 of limb 3 (angle of link 3's x-z projection from z)"),
    "base_joint_range": ("rad", "limbs 1-3: range of the angle between link i and its slider axis "
                                "(pointing towards the platform), at the lower joint; 90 deg = reach boundary"),
    "platform_joint_range": ("rad", "limbs 1-3: range of the angle between link i and the platform "
                                    "normal w, at the upper U joint"),
}

#: Fields derived from others when not given: name -> the fields they are derived from.
_DERIVED = {"I_platform": ("m_platform", "a"), "I_links": ("m_links", "L")}
_DERIVED_NOTE = {
    "I_platform": "derived from m_platform and a (thin disc: m a^2/4, m a^2/4, m a^2/2)",
    "I_links": "derived from m_links and L (slender rods: m L^2/12)",
}
#: Comment of the limits block in the TOML file: what the limits mean and what the defaults admit.
_LIMITS_COMMENT = (
    "",
    "# Mechanism limits: every command and the API reject a pose outside them (WorkspaceError naming",
    "# the limit). Angles in rad. The joint angles are defined in rpm_casadi/description/workspace.py:",
    "# base_joint = angle between link i and its slider axis (90 deg = link normal to it, the reach",
    "# boundary); platform_joint = angle between link i and the platform normal w.",
    "# The default limits admit the paper's workspace: the motions of Eqs. (37)/(38), the default",
    "# grids of `rpm-casadi dme` (z = 230 mm, theta and phi +-15 deg, x +-50 mm) and the test poses.",
    "# Default margins to the paper's motions and dme grids: z 230 mm above z_min = 0; d1-d3 span",
    "# 236.8-405.8 mm there (237 mm and 94 mm inside [0, 500] mm); d4 +-15 deg (45 deg inside",
    "# +-60 deg); base_joint 38.8-54.7 deg (34 and 30 deg inside [5, 85] deg); platform_joint",
    "# 22.6-67.1 deg (23 deg inside [0, 90] deg).",
)

#: Plausible magnitudes of the physical parameters, ``key -> (smallest, largest)`` in the key's SI
#: unit; for ``g`` and the inertias the bound is on the magnitude (g may be 0 or negative, an
#: inertia 0). A value outside is a :class:`ParameterError`: a slip such as ``g = 1e308`` or a
#: length typed in mm would otherwise give forces near 1e307 or a mechanism 1000 times too large.
PARAMETER_BOUNDS: dict[str, tuple[float, float]] = {
    "a": (1e-4, 10.0),
    "L": (1e-4, 10.0),
    "m_platform": (1e-6, 1e4),
    "m_links": (1e-6, 1e4),
    "m_sliders": (1e-6, 1e4),
    "I_platform": (0.0, 1e4),
    "I_links": (0.0, 1e4),
    "I_rotor": (0.0, 1e4),
    "g": (0.0, 1000.0),
}

#: Fields written as arrays of rows in TOML.
_NESTED = ("I_platform", "base_joint_range", "platform_joint_range")

# Default limits (see the TOML comment in Parameters.to_toml for what they admit).
_D13_RANGE: Range = (0.0, 0.50)
_D4_RANGE: Range = (-60 * _DEG, 60 * _DEG)
_BASE_RANGE: Range = (5 * _DEG, 85 * _DEG)
_PLATFORM_RANGE: Range = (0.0, 90 * _DEG)


@dataclass(frozen=True)
class Parameters:
    """Geometry and inertia of the 2PRU-PUU mechanism, SI units.

    Parameters
    ----------
    a : float [m]
        Distance from the platform centre o' to each attachment point B_i (> 0).
    L : float [m]
        Length of every link (> 0).
    m_platform : float [kg]
        Platform mass (> 0).
    m_links : tuple of 3 floats [kg]
        Link masses, links 1-3 (> 0).
    m_sliders : tuple of 3 floats [kg]
        Slider masses, sliders 1-3 (> 0).
    I_platform : 3x3 nested tuple [kg m^2], optional
        Platform inertia about o' in the platform frame; symmetric positive
        definite. Default: thin disc of radius ``a``, ``diag(m a^2/4, m a^2/4, m a^2/2)``.
    I_links : tuple of 3 floats [kg m^2], optional
        Transverse inertia of each link about its centre (>= 0); no inertia about
        the link axis. Default: slender rods, ``m L^2 / 12``.
    I_rotor : float [kg m^2]
        Rotor inertia of actuator 4 about y (>= 0). Default 1e-4.
    g : float [m/s^2]
        Gravitational acceleration along -z (finite; 0 switches gravity off,
        a negative value points gravity along +z). Default 9.81.
    z_min : float [m]
        The platform origin must stay strictly above this height (default 0: above the base;
        -inf for no limit).
    d1_range, d2_range, d3_range : (float, float) [m]
        Strokes of the sliders, ``[lowest, highest]`` (``lo <= hi``; +-inf for no limit).
    d4_range : (float, float) [rad]
        Range of the rotary input d4.
    base_joint_range : 3 pairs [rad]
        Per limb, the range of the angle between link i and its slider axis (lower joint);
        precise definition in :mod:`rpm_casadi.description.workspace`.
    platform_joint_range : 3 pairs [rad]
        Per limb, the range of the angle between link i and the platform normal (upper joint).

    Every physical value must be plausible (:data:`PARAMETER_BOUNDS`): lengths ``a`` and
    ``L`` from 0.1 mm to 10 m, masses from 1 mg to 10 t, inertias at most 1e4 kg m^2 and
    ``|g|`` at most 1000 m/s^2; a value outside is a :class:`ParameterError` naming the key.

    The default limits admit the paper's workspace: the motions of Eqs. (37)/(38), the
    default grids of ``rpm-casadi dme`` and the package's test poses (``rpm-casadi params``
    prints them with their margins). Every entry point (:class:`~rpm_casadi.Mechanism`,
    ``solve``, ``dme``, the time-optimal paths, forward kinematics) raises
    :class:`~rpm_casadi.errors.WorkspaceError` naming the limit a pose breaks.

    Instances are immutable and hashable; derive a variant with :meth:`replace`. The
    inertias ``I_platform`` and ``I_links`` left out are derived from the masses and lengths
    (disc, rods); :meth:`replace` derives them again from the new values, unless they were
    given explicitly (to the constructor, in a file, or to ``replace``), which are kept.
    """

    a: float = 0.09
    L: float = 0.33
    m_platform: float = 0.254
    m_links: Vec3 = (0.238, 0.238, 0.393)
    m_sliders: Vec3 = (0.053, 0.053, 0.041)
    I_platform: Mat3 | None = None
    I_links: Vec3 | None = None
    I_rotor: float = 1.0e-4
    g: float = 9.81
    z_min: float = 0.0
    d1_range: Range = _D13_RANGE
    d2_range: Range = _D13_RANGE
    d3_range: Range = _D13_RANGE
    d4_range: Range = _D4_RANGE
    base_joint_range: Ranges3 = (_BASE_RANGE, _BASE_RANGE, _BASE_RANGE)
    platform_joint_range: Ranges3 = (_PLATFORM_RANGE, _PLATFORM_RANGE, _PLATFORM_RANGE)

    def __new__(cls, *args: Any, **kwargs: Any) -> Parameters:
        # Runs before the generated __init__, so that a wrong keyword is a ParameterError
        # naming it rather than the bare TypeError of a dataclass.
        if len(args) > len(_FIELDS):
            raise ParameterError("<root>", f"Parameters takes at most {len(_FIELDS)} values, got {len(args)}")
        for key in kwargs:
            if key not in _FIELDS:
                raise ParameterError(key, f"unknown parameter; valid keys are {', '.join(_FIELDS)}")
        return super().__new__(cls)

    def __post_init__(self) -> None:
        def setf(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        setf("a", _positive("a", self.a))
        setf("L", _positive("L", self.L))
        setf("m_platform", _positive("m_platform", self.m_platform))
        setf("m_links", tuple(_positive("m_links", v) for v in _triple("m_links", self.m_links)))
        setf("m_sliders", tuple(_positive("m_sliders", v) for v in _triple("m_sliders", self.m_sliders)))
        # Which inertias are derived (not given): replace() derives those again from new values.
        setf("_derived", frozenset(k for k in _DERIVED if getattr(self, k) is None))
        if self.I_platform is None:
            setf("I_platform", _disc_inertia(self.m_platform, self.a))
        setf("I_platform", _spd_tensor("I_platform", self.I_platform))
        if self.I_links is None:
            setf("I_links", _rod_inertia(self.m_links, self.L))
        setf("I_links", tuple(_nonneg("I_links", v) for v in _triple("I_links", self.I_links)))
        setf("I_rotor", _nonneg("I_rotor", self.I_rotor))
        setf("g", _finite("g", self.g))
        for key in PARAMETER_BOUNDS:
            _plausible(key, getattr(self, key))
        setf("z_min", _number("z_min", self.z_min))
        if self.z_min == math.inf:
            raise ParameterError("z_min", "must be below +inf (-inf for no limit)")
        for k in ("d1_range", "d2_range", "d3_range", "d4_range"):
            setf(k, _range(k, getattr(self, k)))
        for k in ("base_joint_range", "platform_joint_range"):
            setf(k, tuple(_range(k, r) for r in _triple(k, getattr(self, k))))

    def d_range(self, i: int) -> Range:
        """The range of actuator ``i + 1`` (i = 0..3): ``(lo, hi)`` [m for d1-d3, rad for d4]."""
        return (self.d1_range, self.d2_range, self.d3_range, self.d4_range)[i]

    # -- conversions -------------------------------------------------------------------
    def replace(self, **changes: Any) -> Parameters:
        """A copy with some fields changed (validated like the constructor).

        Inertias that were derived (not given) are derived again from the new masses and
        lengths; inertias given explicitly, here or before, are kept.
        """
        for name in getattr(self, "_derived", ()):
            changes.setdefault(name, None)
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of all fields (lists instead of tuples), as in the TOML file."""
        out: dict[str, Any] = {}
        for name in _FIELDS:
            v = getattr(self, name)
            out[name] = [list(r) for r in v] if name in _NESTED else (list(v) if isinstance(v, tuple) else v)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "parameters") -> Parameters:
        """Build from a mapping with the TOML keys; missing keys take the defaults.

        Raises :class:`ParameterError` naming the key for unknown keys and bad values.
        Omitted inertias are derived from the given masses and lengths (disc, rods).
        """
        if not isinstance(data, Mapping):
            raise ParameterError("<root>", f"{source} must be a table of key = value pairs")
        for key in data:
            if key not in _FIELDS:
                raise ParameterError(
                    key, f"unknown key in {source}; valid keys are {', '.join(_FIELDS)}"
                )
        kwargs: dict[str, Any] = {}
        for key, value in data.items():
            if isinstance(value, Mapping):
                raise ParameterError(key, f"expected a number or an array, got a table in {source}")
            kwargs[key] = value
        return cls(**kwargs)

    def to_toml(self) -> str:
        """The parameters as a TOML document that :func:`load_parameters` reads back unchanged.

        Derived inertias are written commented out (with the rule they follow), so that a file
        whose masses or lengths are edited derives them again; explicit inertias are values.
        """
        lines = [
            "# rpm-casadi mechanism parameters, SI units.",
            "# Frames: base o{x, y, z} (z up), platform o'{u, v, w}.",
            "",
        ]
        for name, (unit, text) in _FIELDS.items():
            v = getattr(self, name)
            if name in _NESTED:
                rows = ", ".join("[" + ", ".join(_fmt(x) for x in r) + "]" for r in v)
                val = f"[{rows}]"
            elif isinstance(v, tuple):
                val = "[" + ", ".join(_fmt(x) for x in v) + "]"
            else:
                val = _fmt(v)
            if name == "z_min":
                lines.extend(_LIMITS_COMMENT)
            lines.append(f"# {text} [{unit}]")
            if unit == "rad":  # the same in degrees, as a trailing comment
                flat = np.ravel(np.asarray(v, dtype=float))
                val += "  # deg: " + ", ".join(f"{math.degrees(x):.6g}" for x in flat)
            if name in getattr(self, "_derived", ()):
                # Written as a comment, so that editing the masses or lengths derives it again.
                lines.append(f"# {name} = {val}  # {_DERIVED_NOTE[name]}; uncomment to fix it")
            else:
                lines.append(f"{name} = {val}")
        return "\n".join(lines) + "\n"

    def save(self, path: str | os.PathLike) -> None:
        """Write :meth:`to_toml` to ``path`` atomically (temporary file, then rename)."""
        atomic_write_text(path, self.to_toml())

    @property
    def total_mass(self) -> float:
        """Sum of the platform, link and slider masses [kg]."""
        return self.m_platform + sum(self.m_links) + sum(self.m_sliders)


def load_parameters(path: str | os.PathLike) -> Parameters:
    """Read parameters from a TOML file (keys as printed by ``rpm-casadi params``).

    Raises
    ------
    ParameterError
        The file cannot be read, is not a regular file (or ``-`` for standard input), is
        larger than :data:`~rpm_casadi.io.inputs.PARAMETER_FILE_LIMIT`, is not valid TOML,
        or holds an unknown key or an invalid or implausible value (the message names the key).
    """
    return Parameters.from_dict(read_parameter_table(path), source=os.fspath(path))


def read_parameter_table(path: str | os.PathLike) -> dict[str, Any]:
    """The key = value table of a TOML parameter file, not yet checked (see :func:`load_parameters`).

    ``path`` is a regular file or ``-`` (standard input), at most
    :data:`~rpm_casadi.io.inputs.PARAMETER_FILE_LIMIT` bytes of UTF-8 (a leading BOM is dropped).

    Raises
    ------
    ParameterError
        The file cannot be read, is not a regular file, is too large, is not UTF-8 or
        not valid TOML.
    """
    try:
        text = read_input_text(path, limit=PARAMETER_FILE_LIMIT, what="parameter file")
    except InputError as exc:
        raise ParameterError("<file>", str(exc)) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError("<file>", f"{os.fspath(path)!r} is not valid TOML: {exc}") from exc



# -- validation helpers ---------------------------------------------------------------
def _range(key: str, v: Any) -> Range:
    if isinstance(v, (str, bytes)) or not hasattr(v, "__len__") or len(v) != 2:
        raise ParameterError(key, f"expected a range [lowest, highest], got {v!r}")
    lo, hi = (_number(key, x) for x in v)
    if not lo <= hi:
        raise ParameterError(key, f"the lower end must not exceed the upper end, got [{lo!r}, {hi!r}]")
    return (lo, hi)


def _number(key: str, v: Any) -> float:
    """A float that may be +-inf (no limit on that side), never NaN."""
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
        raise ParameterError(key, f"expected a number, got {v!r}")
    v = float(v)
    if math.isnan(v):
        raise ParameterError(key, "must not be NaN")
    return v


def _fmt(x: float) -> str:
    return repr(float(x))


def _finite(key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
        raise ParameterError(key, f"expected a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise ParameterError(key, f"must be finite, got {v!r}")
    return v


def _positive(key: str, v: Any) -> float:
    v = _finite(key, v)
    if v <= 0:
        raise ParameterError(key, f"must be positive, got {v!r}")
    return v


def _nonneg(key: str, v: Any) -> float:
    v = _finite(key, v)
    if v < 0:
        raise ParameterError(key, f"must not be negative, got {v!r}")
    return v


def _plausible(key: str, v: Any) -> None:
    """Raise a ParameterError if a value of ``v`` (a number, or nested tuples) is outside PARAMETER_BOUNDS[key]."""
    lo, hi = PARAMETER_BOUNDS[key]
    unit = _FIELDS[key][0]
    flat = np.abs(np.ravel(np.asarray(v, dtype=float)))
    magnitude = key == "g" or key.startswith("I_")
    what = "its magnitude" if magnitude else "it"
    big = float(flat.max())
    if big > hi:
        raise ParameterError(key, f"{big:g} {unit} is not plausible: {what} must be at most {hi:g} {unit} "
                                  "(the bounds are in docs/model.md, Parameters; SI units: a length in m, "
                                  "a mass in kg)")
    small = float(flat.min())
    if lo > 0 and small < lo:
        raise ParameterError(key, f"{small:g} {unit} is not plausible: it must be at least {lo:g} {unit} "
                                  "(the bounds are in docs/model.md, Parameters)")


def _triple(key: str, v: Any) -> tuple:
    if isinstance(v, (str, bytes)) or not hasattr(v, "__len__") or len(v) != 3:
        raise ParameterError(key, f"expected 3 values (limbs 1-3), got {v!r}")
    return tuple(v)


def _spd_tensor(key: str, v: Any) -> Mat3:
    rows = _triple(key, v)
    m = np.array([[_finite(key, x) for x in _triple(key, r)] for r in rows], dtype=float)
    scale = max(float(np.max(np.abs(m))), 1e-300)
    if not np.allclose(m, m.T, rtol=0, atol=1e-12 * scale):
        raise ParameterError(key, f"inertia tensor must be symmetric, got {m.tolist()}")
    eig = np.linalg.eigvalsh(0.5 * (m + m.T))
    if eig[0] <= 0:
        raise ParameterError(
            key, f"inertia tensor must be positive definite, smallest eigenvalue is {eig[0]:.3g}"
        )
    return tuple(tuple(float(x) for x in r) for r in m)  # type: ignore[return-value]


#: The paper's values with the assumptions of docs/model.md.
DEFAULT_PARAMETERS = Parameters()
