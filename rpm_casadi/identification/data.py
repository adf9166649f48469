"""Measured motions for identification: poses, rates and the actuator forces at each sample.

A :class:`Measurement` comes from arrays (:func:`measurement`) or from a CSV in the format of
``rpm-casadi solve`` (:func:`read_measurement`): ``t``, the mode's pose columns (a ``mode``
column optional), the rate columns ``d<name>``, ``dd<name>`` optional, and the measured
``f1..f4`` [N, N, N, N m]. A file of a real machine's encoders may give the actuator values
``d1..d4`` [m, m, m, rad] instead of the pose columns: the poses are then their forward
kinematics (:meth:`~rpm_casadi.Mechanism.fk` with the prior parameters; such a file needs the
mode, from ``mode=`` or a ``mode`` column). Missing rates are the derivatives of a smoothing spline of each pose
coordinate (:func:`scipy.interpolate.make_smoothing_spline`, its smoothing chosen by generalised
cross-validation), so that noisy poses do not give noisy accelerations. That spline is natural (its
second derivative vanishes at both ends), so its accelerations are wrong near the ends: the
samples within :data:`SPLINE_EDGE` of the samples of each end are then dropped.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import make_smoothing_spline

from ..description.modes import OPERATION_MODES, Mode, get_mode
from ..description.parameters import Parameters
from ..drives import Drives
from ..errors import InputError, RpmError, WorkspaceError
from ..io.motion_csv import read_motion_csv
from ..io.table import read_table
from ..mechanism.mechanism import Mechanism

__all__ = ["ACTUATOR_COLUMNS", "FORCE_COLUMNS", "SPLINE_EDGE", "Measurement", "measurement", "read_measurement",
           "spline_rates", "torque_forces"]

#: The measured force columns of a data file.
FORCE_COLUMNS = ("f1", "f2", "f3", "f4")
#: The actuator-value (encoder) columns a data file may give instead of the poses [m, m, m, rad].
ACTUATOR_COLUMNS = ("d1", "d2", "d3", "d4")
#: Share of the samples dropped at each end when the rates come from the smoothing spline (at least 3).
SPLINE_EDGE = 0.03


@dataclass(frozen=True, kw_only=True)
class Measurement:
    """One measured motion in one mode.

    mode : Mode
    t : array, shape (N,) [s]           strictly increasing
    q, qd, qdd : array, shape (N, n)    [rad, m], [rad/s, m/s], [rad/s^2, m/s^2]
    F : array, shape (N, 4)             measured actuator forces [N, N, N, N m]
    source : str                        where it came from (a file name), for messages
    tm : array, shape (N, 4) or None    measured motor torques [N m] (then F is filled in from them
                                        by ``identify(..., drives=)``, :func:`torque_forces`)
    """

    mode: Mode
    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]
    F: NDArray[np.float64]
    source: str = "<arrays>"
    tm: NDArray[np.float64] | None = None

    def __len__(self) -> int:
        return len(self.t)


def spline_rates(t: NDArray[np.float64], q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Velocities and accelerations, each shape (N, n), from a smoothing spline of each column of ``q``."""
    if len(t) < 5:
        raise InputError("rates from a smoothing spline need at least 5 samples")
    splines = [make_smoothing_spline(t, q[:, j]) for j in range(q.shape[1])]
    qd = np.column_stack([s.derivative(1)(t) for s in splines])
    qdd = np.column_stack([s.derivative(2)(t) for s in splines])
    return qd, qdd


def _rates(t: NDArray[np.float64], Q: NDArray[np.float64], qd: ArrayLike | None, qdd: ArrayLike | None,
           source: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    if qd is None or qdd is None:
        Qd, Qdd = spline_rates(t, Q)
        if qd is not None:
            Qd = np.asarray(qd, dtype=float)
    else:
        Qd, Qdd = np.asarray(qd, dtype=float), np.asarray(qdd, dtype=float)
    for name, v in (("qd", Qd), ("qdd", Qdd)):
        if v.shape != Q.shape or not np.isfinite(v).all():
            raise InputError(f"{source}: {name} must be finite with shape {Q.shape}, got {v.shape}")
    return Qd, Qdd


def measurement(mode: str | Mode, t: ArrayLike, q: ArrayLike, *, F: ArrayLike, qd: ArrayLike | None = None,
                qdd: ArrayLike | None = None, source: str = "<arrays>", tm: ArrayLike | None = None) -> Measurement:
    """A :class:`Measurement` from arrays (shapes as there); rates left out come from a smoothing spline.

    ``tm`` (N, 4): measured motor torques [N m] instead of forces (``F`` is then ignored: give zeros),
    for ``identify(..., drives=)``. ``qdd`` without ``qd`` takes both from the spline; the samples
    near the ends are then dropped (:data:`SPLINE_EDGE`). Raises InputError for wrong shapes,
    values that are not finite, or times not strictly increasing.
    """
    m = get_mode(mode)
    tt = np.asarray(t, dtype=float).reshape(-1)
    Q = np.asarray(q, dtype=float)
    FF = np.asarray(F, dtype=float)
    TM = None if tm is None else np.asarray(tm, dtype=float)
    if TM is not None and (TM.shape != FF.shape or not np.isfinite(TM).all()):
        raise InputError(f"{source}: tm must be finite with shape ({len(tt)}, 4), got {TM.shape}")
    if Q.shape != (len(tt), m.dof):
        raise InputError(f"{source}: q must have shape ({len(tt)}, {m.dof}), got {Q.shape}")
    if FF.shape != (len(tt), 4):
        raise InputError(f"{source}: F must have shape ({len(tt)}, 4), got {FF.shape}")
    if not (np.isfinite(tt).all() and np.isfinite(Q).all() and np.isfinite(FF).all()):
        raise InputError(f"{source}: times, poses and forces must be finite")
    if len(tt) < 2 or np.any(np.diff(tt) <= 0):
        raise InputError(f"{source}: the times must be strictly increasing (at least 2 samples)")
    Qd, Qdd = _rates(tt, Q, qd, qdd, source)
    if qd is None or qdd is None:
        e = max(3, int(np.ceil(SPLINE_EDGE * len(tt))))
        if len(tt) <= 2 * e + 5:
            raise InputError(f"{source}: {len(tt)} samples are too few for rates from a spline")
        keep = slice(e, len(tt) - e)
        return Measurement(mode=m, t=tt[keep], q=Q[keep], qd=Qd[keep], qdd=Qdd[keep], F=FF[keep], source=source,
                           tm=None if TM is None else TM[keep])
    return Measurement(mode=m, t=tt, q=Q, qd=Qd, qdd=Qdd, F=FF, source=source, tm=TM)


def torque_forces(drives: Drives, tm: NDArray[np.float64], d_ddot: NDArray[np.float64]) -> NDArray[np.float64]:
    """The actuator forces (N, 4) [N, N, N, N m] that measured motor torques ``tm`` (N, 4) [N m] stand for.

    Inverting the drive model (docs/drives.md) without its friction, which is what identification
    fits: ``F_i + viscous_i d_i' + coulomb_i sign(d_i') = r_i eta_i (tm_i - Jm_i r_i d_i'')``, with the
    joint-side friction ``viscous_i = r_i^2 eta_i b_i`` and ``coulomb_i = r_i eta_i c_i``.
    ``d_ddot`` (N, 4) are the actuator accelerations [m/s^2, rad/s^2].
    """
    return np.asarray(drives.r * drives.eta * (tm - drives.Jm * drives.r * d_ddot), dtype=np.float64)


def _measured_torques(cols: dict[str, NDArray[np.float64]], rows: NDArray[np.int_], drives: Drives | None,
                      name: str) -> NDArray[np.float64] | None:
    """tm (N, 4) from the tm1..tm4 columns, or from i1..i4 and the drives' torque constants; None if absent."""
    if drives is None:
        return None
    if all(f"tm{i}" in cols for i in range(1, 5)):
        return np.column_stack([cols[f"tm{i}"][rows] for i in range(1, 5)])
    if all(f"i{i}" in cols for i in range(1, 5)):
        if drives.kt is None:
            raise InputError(f"{name}: currents i1..i4 need every drive's torque_constant")
        return np.column_stack([cols[f"i{i}"][rows] for i in range(1, 5)]) * drives.kt
    return None


def read_measurement(path: str | os.PathLike, *, mode: str | None = None, drives: Drives | None = None,
                     params: Parameters | None = None) -> Measurement:
    """A measured motion from a CSV in the format of ``rpm-casadi solve`` (see the module text).

    With ``drives``, a file without ``f1..f4`` may give the motor torques ``tm1..tm4`` [N m] or the
    currents ``i1..i4`` [A]: :attr:`Measurement.tm` holds them, and :attr:`Measurement.F` the
    forces they stand for (:func:`torque_forces`; friction included, for identification to fit).
    A file with ``t`` and the actuator values ``d1..d4`` but no pose columns gives the poses by the
    forward kinematics of ``params`` (default the paper's), the rates by the smoothing spline.

    Raises InputError naming the file for a missing force column or a bad value; an actuator
    sample that no pose of the mode produces is named with its line.
    """
    name = os.fspath(path)
    modes = {k: get_mode(k).coordinates for k in OPERATION_MODES}
    cols = read_table(path)
    if all(c in cols for c in ACTUATOR_COLUMNS) and not any(all(c in cols for c in co) for co in modes.values()):
        return _encoder_measurement(name, cols, mode, drives, params)
    table = read_motion_csv(path, modes, mode=mode, timed=True, option="identify")
    rows = np.asarray(table.lines, dtype=int) - 2  # line 1 is the header
    F, tm = _measured_forces(cols, rows, drives, name)
    assert table.t is not None
    return measurement(table.mode, table.t, table.q, F=F, qd=table.qd, qdd=table.qdd, source=name, tm=tm)


def _measured_forces(cols: dict[str, NDArray[np.float64]], rows: NDArray[np.int_], drives: Drives | None,
                     name: str) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """``(F, tm)`` of the file's rows: the forces f1..f4, or zeros and the motor torques (with drives)."""
    missing = [c for c in FORCE_COLUMNS if c not in cols]
    tm = _measured_torques(cols, rows, drives, name) if missing else None
    if tm is not None:
        return np.zeros_like(tm), tm
    if missing:
        raise InputError(f"{name}: no measured force column {', '.join(missing)} (expected {', '.join(FORCE_COLUMNS)})")
    return np.column_stack([cols[c][rows] for c in FORCE_COLUMNS]), None


def _encoder_measurement(name: str, cols: dict[str, NDArray[np.float64]], mode: str | None, drives: Drives | None,
                         params: Parameters | None) -> Measurement:
    """A measurement from ``t`` and the actuator values d1..d4: the poses by forward kinematics."""
    modes_in_file = sorted(set(cols["mode"].tolist())) if "mode" in cols else []
    if mode is None and len(modes_in_file) != 1:
        raise InputError(f"{name}: actuator values d1..d4 without pose columns need the mode: give --mode "
                         "(mode=) or a mode column naming one mode")
    m = get_mode(mode if mode is not None else modes_in_file[0])
    if modes_in_file and [get_mode(k).name for k in modes_in_file] != [m.name]:
        raise InputError(f"{name}: the mode column names {', '.join(modes_in_file)}, expected {m.name}")
    if "t" not in cols:
        raise InputError(f"{name}: no time column t")
    rows = np.arange(len(cols["t"]))
    D = np.column_stack([cols[c] for c in ACTUATOR_COLUMNS])
    if not np.isfinite(D).all():
        raise InputError(f"{name}: the actuator values d1..d4 must be finite")
    try:
        q = Mechanism(m, params=params, compiled=False).fk(D)
    except RpmError as exc:  # out of reach, did not converge, singular: the line of the sample
        k = getattr(exc, "index", None)
        text = f"{name}{'' if k is None else f', line {k + 2}'}: the actuator values are no pose of {m.name}: {exc}"
        if isinstance(exc, WorkspaceError):
            raise exc.reworded(text, index=k) from None
        raise InputError(text) from exc
    F, tm = _measured_forces(cols, rows, drives, name)
    return measurement(m, cols["t"], q, F=F, source=name, tm=tm)
