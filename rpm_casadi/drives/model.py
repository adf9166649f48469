"""The drive model: motor, transmission, friction and torque-speed limits of the four actuators.

Actuator i (1-3 the sliders, travel d_i in m; 4 the rotary input, d_4 in rad) is driven by a
motor through a transmission of ratio ``r_i`` (motor rad per m of slider travel, ``2 pi gear /
lead`` for a screw; motor rad per rad for the rotary drive) and efficiency ``eta_i`` in (0, 1].
With the motor speed ``w_i = r_i d_i'`` [rad/s] and acceleration ``a_i = r_i d_i''`` [rad/s^2]
the motor torque [N m] is

    tm_i = F_i / (r_i eta_i) + Jm_i a_i + b_i w_i + c_i sign(w_i)        (sign(0) = 0)

``F_i`` the actuator force [N, N m for actuator 4], ``Jm_i`` the rotor inertia [kg m^2, motor
side, screw included], ``b_i`` the viscous [N m s/rad] and ``c_i`` the Coulomb friction [N m],
both motor side. The efficiency divides the load torque whatever the direction of the power:
when the load drives the motor the true torque is ``F eta / r``, smaller than ``F / (r eta)``,
so the model overstates the torque then (conservative for sizing and limits).

Limits: ``|w_i| <= w_max_i``; ``|tm_i| <= tm_peak_i`` up to the corner speed ``w_corner_i``
(default ``w_max_i``), falling linearly to 0 at ``w_max_i`` (:meth:`Drives.envelope`); the RMS
of ``tm_i`` over a motion against the rated torque ``tm_rated_i``. With the torque constant
``kt_i`` [N m/A] and winding resistance ``R_i`` [ohm] the current is ``i_i = tm_i / kt_i`` [A]
and the copper loss ``R_i i_i^2`` [W].

numpy only (no CasADi).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError, ParameterError

__all__ = ["DRIVE_KEYS", "Drive", "DriveOutputs", "Drives", "drive_outputs", "drive_weights", "force_box"]

Array = NDArray[np.float64]

#: Keys of one ``[drive.i]`` table: (unit, meaning); ``lead``/``gear`` may replace ``ratio``.
DRIVE_KEYS: dict[str, tuple[str, str]] = {
    "ratio": ("rad/m (sliders), rad/rad (rotary)", "transmission ratio r, motor rad per unit of actuator travel"),
    "lead": ("m/rev", "screw lead (with gear, instead of ratio: r = 2 pi gear / lead)"),
    "gear": ("-", "gear ratio between motor and screw (with lead)"),
    "efficiency": ("-", "transmission efficiency eta in (0, 1]"),
    "rotor_inertia": ("kg m^2", "rotor inertia Jm, motor side, screw and coupling included"),
    "viscous": ("N m s/rad", "viscous friction b, motor side"),
    "coulomb": ("N m", "Coulomb friction c, motor side"),
    "peak_torque": ("N m", "peak motor torque up to the corner speed"),
    "rated_torque": ("N m", "rated (continuous, RMS) motor torque"),
    "max_speed": ("rad/s", "maximum motor speed"),
    "corner_speed": ("rad/s", "speed where the peak torque starts to fall (optional; default max_speed)"),
    "torque_constant": ("N m/A", "torque constant kt (optional)"),
    "resistance": ("ohm", "winding resistance R (optional, with torque_constant)"),
}


def _num(key: str, v: Any, *, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise ParameterError(key, f"expected a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise ParameterError(key, f"must be finite, got {v!r}")
    if positive and f <= 0:
        raise ParameterError(key, f"must be positive, got {v!r}")
    if f < 0:
        raise ParameterError(key, f"must not be negative, got {v!r}")
    return f


@dataclass(frozen=True, kw_only=True)
class Drive:
    """One actuator's drive (SI, motor side; see the module docstring for the model).

    Parameters
    ----------
    ratio : float [rad/m for a slider, rad/rad for the rotary input]    positive
    efficiency : float in (0, 1]
    rotor_inertia : float [kg m^2] >= 0
    viscous : float [N m s/rad] >= 0
    coulomb : float [N m] >= 0
    peak_torque, rated_torque : float [N m] > 0, rated <= peak
    max_speed : float [rad/s] > 0
    corner_speed : float [rad/s], optional     in (0, max_speed]; default max_speed
    torque_constant : float [N m/A], optional  > 0
    resistance : float [ohm], optional         >= 0, only with torque_constant

    Raises ParameterError naming the key (``drive.<i>.<key>`` through :class:`Drives`).
    """

    ratio: float
    efficiency: float
    rotor_inertia: float
    viscous: float
    coulomb: float
    peak_torque: float
    rated_torque: float
    max_speed: float
    corner_speed: float | None = None
    torque_constant: float | None = None
    resistance: float | None = None

    def __post_init__(self) -> None:
        self._check("")

    def _check(self, prefix: str) -> None:
        set_ = object.__setattr__
        for k in ("ratio", "peak_torque", "rated_torque", "max_speed"):
            set_(self, k, _num(prefix + k, getattr(self, k), positive=True))
        for k in ("rotor_inertia", "viscous", "coulomb"):
            set_(self, k, _num(prefix + k, getattr(self, k)))
        eta = _num(prefix + "efficiency", self.efficiency, positive=True)
        if eta > 1:
            raise ParameterError(prefix + "efficiency", f"must be in (0, 1], got {eta!r}")
        set_(self, "efficiency", eta)
        if self.rated_torque > self.peak_torque:
            raise ParameterError(prefix + "rated_torque", f"{self.rated_torque!r} N m exceeds peak_torque "
                                 f"{self.peak_torque!r} N m")
        if self.corner_speed is not None:
            wc = _num(prefix + "corner_speed", self.corner_speed, positive=True)
            if wc > self.max_speed:
                raise ParameterError(prefix + "corner_speed", f"{wc!r} rad/s exceeds max_speed {self.max_speed!r}")
            set_(self, "corner_speed", wc)
        if self.torque_constant is not None:
            set_(self, "torque_constant", _num(prefix + "torque_constant", self.torque_constant, positive=True))
        if self.resistance is not None:
            if self.torque_constant is None:
                raise ParameterError(prefix + "resistance", "needs torque_constant (the current is tm / kt)")
            set_(self, "resistance", _num(prefix + "resistance", self.resistance))

    @classmethod
    def from_table(cls, table: Mapping[str, Any], *, prefix: str = "") -> Drive:
        """A Drive from one ``[drive.i]`` TOML table (keys of :data:`DRIVE_KEYS`; ``lead`` [m/rev] and ``gear``
        may replace ``ratio``: ``r = 2 pi gear / lead``)."""
        if not isinstance(table, Mapping):
            raise ParameterError(prefix.rstrip(".") or "<root>", f"expected a table of drive data, got {table!r}")
        unknown = sorted(set(table) - set(DRIVE_KEYS))
        if unknown:
            raise ParameterError(prefix + unknown[0], f"unknown key; known: {', '.join(DRIVE_KEYS)}")
        data = dict(table)
        if "lead" in data or "gear" in data:
            if "ratio" in data:
                raise ParameterError(prefix + "ratio", "give either ratio or lead and gear, not both")
            if "lead" not in data:
                raise ParameterError(prefix + "lead", "gear needs lead (r = 2 pi gear / lead)")
            lead = _num(prefix + "lead", data.pop("lead"), positive=True)
            gear = _num(prefix + "gear", data.pop("gear", 1.0), positive=True)
            data["ratio"] = 2 * math.pi * gear / lead
        required = [f.name for f in fields(cls) if f.default is not None and f.name not in data
                    and f.name not in ("corner_speed", "torque_constant", "resistance")]
        if required:
            raise ParameterError(prefix + required[0], "missing" + (" (or lead and gear)" if required[0] == "ratio"
                                                                      else ""))
        out = cls.__new__(cls)
        for f in fields(cls):
            object.__setattr__(out, f.name, data.get(f.name))
        out._check(prefix)
        return out


@dataclass(frozen=True)
class DriveOutputs:
    """Motor quantities of N samples: speed w [rad/s], torque tm [N m], (N, 4) each; with kt on every
    drive the current i [A] (N, 4), and with R on every drive too the total electrical power pe [W] (N,)
    (mechanical ``sum tm w`` plus copper losses ``sum R i^2``; negative while the drives brake)."""

    w: Array
    tm: Array
    i: Array | None
    pe: Array | None


class Drives:
    """The four actuators' drives: frozen, validated, with the model's vectorised arrays.

    Parameters
    ----------
    drives : sequence of 4 Drive
        Actuators 1-3 (the sliders) and 4 (the rotary input), in that order.

    Attributes (arrays of shape (4,))
    ----------
    r, eta, Jm, b, c : ratio, efficiency, rotor inertia, viscous and Coulomb friction
    peak, rated, w_max, w_corner : torque limits [N m] and speeds [rad/s]
    kt, R : torque constant and resistance, or None when some drive lacks them
    """

    __slots__ = ("drives", "r", "eta", "Jm", "b", "c", "peak", "rated", "w_max", "w_corner", "kt", "R")
    drives: tuple[Drive, ...]
    r: Array
    eta: Array
    Jm: Array
    b: Array
    c: Array
    peak: Array
    rated: Array
    w_max: Array
    w_corner: Array
    kt: Array | None
    R: Array | None

    def __init__(self, drives: Sequence[Drive]) -> None:
        ds = tuple(drives) if not isinstance(drives, (str, bytes, Mapping)) else ()
        if len(ds) != 4 or not all(isinstance(d, Drive) for d in ds):
            raise InputError(f"Drives needs four Drive objects (actuators 1-4), got {drives!r}")

        def arr(name: str) -> Array:
            return np.array([float(getattr(d, name)) for d in ds])

        set_ = object.__setattr__
        set_(self, "drives", ds)
        for attr, name in (("r", "ratio"), ("eta", "efficiency"), ("Jm", "rotor_inertia"), ("b", "viscous"),
                           ("c", "coulomb"), ("peak", "peak_torque"), ("rated", "rated_torque"),
                           ("w_max", "max_speed")):
            v = arr(name)
            v.setflags(write=False)
            set_(self, attr, v)
        wc = np.array([d.max_speed if d.corner_speed is None else d.corner_speed for d in ds])
        wc.setflags(write=False)
        set_(self, "w_corner", wc)
        kt = arr("torque_constant") if all(d.torque_constant is not None for d in ds) else None
        R = arr("resistance") if kt is not None and all(d.resistance is not None for d in ds) else None
        set_(self, "kt", kt)
        set_(self, "R", R)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("Drives is frozen")

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Drives) and self.drives == other.drives

    def __hash__(self) -> int:
        return hash(self.drives)

    def __repr__(self) -> str:
        return f"Drives({list(self.drives)!r})"

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Drives:
        """Drives from a parsed drives file: ``{"drive": {"1": {...}, ..., "4": {...}}}``."""
        if not isinstance(data, Mapping) or set(data) != {"drive"}:
            extra = sorted(set(data) - {"drive"}) if isinstance(data, Mapping) else []
            raise ParameterError(extra[0] if extra else "drive",
                                 "a drives file holds exactly the tables [drive.1] ... [drive.4]")
        tables = data["drive"]
        if not isinstance(tables, Mapping) or sorted(tables) != ["1", "2", "3", "4"]:
            got = sorted(tables) if isinstance(tables, Mapping) else tables
            raise ParameterError("drive", f"needs exactly the tables [drive.1] ... [drive.4], got {got!r}")
        return cls([Drive.from_table(tables[k], prefix=f"drive.{k}.") for k in ("1", "2", "3", "4")])

    @property
    def load_scale(self) -> Array:
        """``r_i eta_i``: force per unit of motor load torque [N/(N m), (N m)/(N m) for actuator 4], shape (4,)."""
        return self.r * self.eta

    def envelope(self, w: ArrayLike) -> Array:
        """The largest |tm| [N m] at motor speeds ``w`` [rad/s] (..., 4): the peak torque up to the corner speed,
        falling linearly to 0 at the maximum speed, 0 beyond."""
        aw = np.abs(np.asarray(w, dtype=float))
        span = self.w_max - self.w_corner
        with np.errstate(divide="ignore", invalid="ignore"):
            fall = np.where(span > 0, self.peak * (self.w_max - aw) / np.where(span > 0, span, 1.0), self.peak)
        out = np.where(aw <= self.w_corner, self.peak, np.where(aw <= self.w_max, fall, 0.0))
        return np.asarray(np.maximum(out, 0.0), dtype=float)


def _rates(x: ArrayLike, what: str) -> Array:
    a = np.asarray(x, dtype=float)
    a = a.reshape(1, 4) if a.shape == (4,) else a
    if a.ndim != 2 or a.shape[1] != 4:
        raise InputError(f"{what} must have shape (N, 4) (actuators 1-4), got {np.shape(x)}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{what} must be finite")
    return a


def _check_drives(drives: object) -> Drives:
    if not isinstance(drives, Drives):
        raise InputError(f"drives must be a Drives object (rc.Drives, rc.load_drives), got {type(drives).__name__}")
    return drives


def drive_outputs(drives: Drives, d_dot: ArrayLike, d_ddot: ArrayLike, *, F: ArrayLike) -> DriveOutputs:
    """Motor speeds, torques (and currents, electrical power) of N samples.

    Parameters
    ----------
    drives : Drives
    d_dot : array, shape (N, 4) [m/s, m/s, m/s, rad/s]         actuator rates
    d_ddot : array, shape (N, 4) [m/s^2, ..., rad/s^2]         actuator accelerations
    F : array, shape (N, 4) [N, N, N, N m]                     actuator forces

    Returns
    -------
    DriveOutputs : ``w = r d_dot``, ``tm = F / (r eta) + Jm r d_ddot + b w + c sign(w)``, ``i = tm / kt``
    and ``pe = sum(tm w + R i^2)`` (when the data are given).
    """
    dr = _check_drives(drives)
    v, acc, f = _rates(d_dot, "d_dot"), _rates(d_ddot, "d_ddot"), _rates(F, "F")
    if not (len(v) == len(acc) == len(f)):
        raise InputError(f"d_dot, d_ddot and F must have the same number of samples, got {len(v)}, {len(acc)}, "
                         f"{len(f)}")
    w = dr.r * v
    tm = f / dr.load_scale + dr.Jm * dr.r * acc + dr.b * w + dr.c * np.sign(w)
    cur = tm / dr.kt if dr.kt is not None else None
    pe = None
    if cur is not None and dr.R is not None:
        pe = np.sum(tm * w + dr.R * cur * cur, axis=1)
    return DriveOutputs(w=w, tm=tm, i=cur, pe=pe)


def force_box(drives: Drives, d_dot: ArrayLike, d_ddot: ArrayLike) -> tuple[Array, Array]:
    """The actuator forces the drive envelope admits at N samples' rates and accelerations.

    ``|tm_i| <= envelope_i(w_i)`` with tm affine in F_i gives, per sample,
    ``F_i in r_i eta_i [-E_i - m_i, E_i - m_i]``, ``m_i = Jm_i a_i + b_i w_i + c_i sign(w_i)``,
    ``E_i`` the envelope at ``|w_i|`` (0 at and beyond the maximum speed: the box shrinks to a point).

    Returns lo, hi : arrays, shape (N, 4) [N, N, N, N m].
    """
    dr = _check_drives(drives)
    v, acc = _rates(d_dot, "d_dot"), _rates(d_ddot, "d_ddot")
    if len(v) != len(acc):
        raise InputError(f"d_dot and d_ddot must have the same number of samples, got {len(v)}, {len(acc)}")
    return box_at(dr, dr.r * v, dr.r * acc, dr.envelope(dr.r * v))


def box_at(drives: Drives, w: Array, a: Array, E: Array) -> tuple[Array, Array]:
    """The force box ``r eta [-E - m, E - m]``, ``m = Jm a + b w + c sign(w)``, at motor speeds w [rad/s],
    accelerations a [rad/s^2] and torque limits E [N m], all (N, 4); lo, hi (N, 4) [N, N, N, N m]."""
    m = drives.Jm * a + drives.b * w + drives.c * np.sign(w)
    rho = drives.load_scale
    return rho * (-E - m), rho * (E - m)


def drive_weights(drives: Drives) -> Array:
    """The pinv weights of the drives, ``W_i = 1 / (r_i eta_i tm_rated_i)^2``, normalised to a largest of 1 (4,).

    ``F^T W F = sum_i (F_i / (r_i eta_i tm_rated_i))^2``: the load torques relative to the rated torques.
    """
    dr = _check_drives(drives)
    w = 1.0 / (dr.load_scale * dr.rated) ** 2
    return np.asarray(w / w.max(), dtype=float)
