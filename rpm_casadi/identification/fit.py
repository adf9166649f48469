"""Weighted least squares of the base parameters, standard deviations, a physically consistent fit.

Equations: at every sample ``J^T F = Y pi`` (n per sample; the left side is the measured forces
mapped to the mode's coordinates, which does not depend on how the machine split them). Each
sample is whitened by the Cholesky factor of ``J^T diag(sigma^2) J``, the covariance of
``J^T F`` for independent force noise of standard deviation ``sigma_i`` per actuator, estimated
from the data (:func:`noise_estimate`). Then

1. the base parameters ``beta`` (:mod:`.base`) by least squares, with covariance
   ``s^2 (A_b^T A_b)^-1`` (``s^2`` the whitened residual variance, about 1 when the noise
   estimate is right);
2. a full parameter set: the one nearest the prior (relative change, the unidentifiable
   directions kept at the prior) with exactly those base parameters; if that breaks
   physical consistency (a mass not positive, ``I_platform`` not positive definite, a negative
   link or rotor inertia), a constrained least squares (:func:`scipy.optimize.least_squares`,
   ``I_platform = C C^T`` by its Cholesky factor, bounds on the rest) instead.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from ..description.parameters import Parameters
from ..drives import Drives, drives_toml
from ..errors import InputError, ParameterError
from ..mechanism.drive_bounds import actuator_accelerations
from ..mechanism.mechanism import Mechanism
from ..mechanism.resolve import MechanismLike, as_mechanism
from ..model.dynamics import model_functions
from .base import RANK_TOLERANCE, BaseParameters, base_parameters
from .data import Measurement, read_measurement, torque_forces
from .regressor import INERTIAL_NAMES, inertial_vector, regressor, with_inertial

__all__ = ["DataLike", "Check", "FRICTION_NAMES", "INERTIA_NAMES", "Identification", "identify", "noise_estimate"]

LOGGER = logging.getLogger(__name__)

#: What ``identify`` takes as data: a Measurement, a file name, or a sequence of either.
DataLike = Measurement | str | Sequence[Measurement | str]

#: The joint-friction coefficients of ``identify(..., friction=True)``, in order; units
#: N s/m and N for actuators 1-3, N m s/rad and N m for actuator 4.
FRICTION_NAMES: tuple[str, ...] = tuple(f"viscous[{i}]" for i in range(1, 5)) + tuple(
    f"coulomb[{i}]" for i in range(1, 5))

#: The drives' reflected rotor inertias ``r_i^2 eta_i Jm_i`` (joint side; kg for actuators 1-3, kg m^2 for
#: actuator 4) that ``identify(..., drives=)`` fits from measured motor torques, in order.
INERTIA_NAMES: tuple[str, ...] = tuple(f"rotor_inertia[{i}]" for i in range(1, 5))

#: The smallest mass the constrained fit allows [kg] (the plausibility bound of Parameters).
_MIN_MASS = 1e-6


def noise_estimate(F: NDArray[np.float64]) -> NDArray[np.float64]:
    """Model-free standard deviation of the noise of each column of ``F`` (N, k), shape (k,).

    From the second differences, ``var(x[i+1] - 2 x[i] + x[i-1]) = 6 sigma^2`` for white noise,
    taken robustly (1.4826 times the median absolute deviation). It assumes samples dense
    against the motion, so that the signal's own second difference is small.
    """
    F = np.asarray(F, dtype=float)
    if len(F) < 3:
        raise InputError("a noise estimate needs at least 3 samples")
    d2 = F[2:] - 2 * F[1:-1] + F[:-2]
    mad = np.median(np.abs(d2 - np.median(d2, axis=0)), axis=0)
    return np.asarray(1.4826 * mad / np.sqrt(6.0), dtype=np.float64)


@dataclass(frozen=True, kw_only=True)
class Check:
    """How well a parameter set predicts measured forces.

    residual_rms : array, shape (4,)   RMS of measured minus predicted F (default pinv split) [N, N, N, N m]
    tau_rms : array, shape (n,)        RMS of ``J^T F - tau`` (independent of the split) [N m, N]
    noise : array, shape (4,)          the data's own noise estimate (:func:`noise_estimate`)
    samples : int
    tm_rms, tm_noise : array, shape (4,), or None
        With drives and measured motor torques only: the same residual and noise in motor torque [N m]
        (``residual_rms / (r eta)``, the drive model being affine in F).
    """

    residual_rms: NDArray[np.float64]
    tau_rms: NDArray[np.float64]
    noise: NDArray[np.float64]
    samples: int
    tm_rms: NDArray[np.float64] | None = None
    tm_noise: NDArray[np.float64] | None = None


@dataclass(frozen=True, kw_only=True)
class Identification:
    """The result of :func:`identify`.

    Attributes
    ----------
    params : Parameters
        The fitted parameters (geometry, g and limits of the prior), physically consistent.
    prior : Parameters
        The parameters the fit started from (its unidentifiable directions keep their values).
    base : BaseParameters
        Which combinations the data identify (``base.names()``, ``base.unidentifiable()``).
    beta, beta_std : array, shape (nb,)
        The base parameters by weighted least squares and their standard deviations [kg, kg m^2].
    pi : array, shape (17,)
        The fitted inertial parameters (:data:`~.regressor.INERTIAL_NAMES`).
    friction : array, shape (8,) or None
        With ``friction=True``: the joint friction (:data:`FRICTION_NAMES`), viscous then Coulomb.
    motor_friction : array, shape (2, 4) or None
        With ``drives=``: the same on the motor side, the drives file's ``viscous`` [N m s/rad]
        (``viscous_i / (r_i^2 eta_i)``) and ``coulomb`` [N m] (``coulomb_i / (r_i eta_i)``) rows.
    motor_friction_std : array, shape (2, 4) or None
        Their standard deviations; NaN where the coefficient is not identifiable on its own.
    rotor_inertia, rotor_inertia_std : array, shape (4,), or None
        With ``drives=`` and measured motor torques: the fitted rotor inertias ``Jm_i`` [kg m^2, motor
        side] (the joint-side ``r_i^2 eta_i Jm_i`` is fitted, :data:`INERTIA_NAMES`) and their standard
        deviations (NaN where ``Jm_i`` is not identifiable on its own: it moves with a body's inertia
        and kept the drives file's share). None with measured forces: a force at the joint does
        not see the rotor, the drives file's ``Jm`` is kept.
    sigma : array, shape (4,)
        The per-actuator noise the weights assume [N, N, N, N m].
    fit : Check
        Residuals on the data fitted.
    validation : Check or None
        Residuals on held-out data (``validate=``).
    constrained : bool
        The plain least-squares parameters broke physical consistency, the constrained fit replaced them.
    scale : float
        ``s``, the whitened residual RMS (near 1 when the noise estimate explains the residuals).
    mode : str
        The mode of the data.
    drives : Drives or None
        The drives the fit started from (``drives=``).
    fitted_drives : Drives or None
        ``drives`` with the fitted ``viscous``, ``coulomb`` and (from motor torques) ``rotor_inertia``:
        what :meth:`drives_toml` writes; it turns motor torques of further data into forces.
    scope : str
        ``identify``'s ``fit``: ``"all"``, or ``"drives"`` (``params`` is then the prior, and ``base``,
        ``beta`` hold the drive terms only).
    """

    params: Parameters
    prior: Parameters
    base: BaseParameters
    beta: NDArray[np.float64]
    beta_std: NDArray[np.float64]
    pi: NDArray[np.float64]
    friction: NDArray[np.float64] | None
    motor_friction: NDArray[np.float64] | None
    sigma: NDArray[np.float64]
    fit: Check
    validation: Check | None = None
    constrained: bool = False
    scale: float = 1.0
    mode: str = field(default="1R2T")
    drives: Drives | None = None
    fitted_drives: Drives | None = None
    motor_friction_std: NDArray[np.float64] | None = None
    rotor_inertia: NDArray[np.float64] | None = None
    rotor_inertia_std: NDArray[np.float64] | None = None
    scope: str = "all"

    def summary(self) -> str:
        """A plain-text report: the base parameters with their std, what is not identifiable, residuals."""
        lines = [f"identification, mode {self.mode}, {self.fit.samples} samples, "
                 f"{self.base.count} of {len(self.base.labels)} combinations identifiable"
                 + (" (constrained fit: the plain one was not physically consistent)" if self.constrained else "")]
        if self.scope == "drives":
            lines.append("the drives only (fit='drives'): the masses and inertias held at the prior")
        lines.append("base parameters [kg, kg m^2; friction N s/m, N (N m s/rad, N m for actuator 4)]: "
                     "least-squares estimate +- std"
                     + ("  (the consistent fit's value)" if self.constrained else ""))
        consistent = self.base.beta(self._full())
        for name, b, s, c in zip(self.base.names(), self.beta, self.beta_std, consistent, strict=True):
            lines.append(f"  {name} = {b:.6g} +- {s:.2g}" + (f"  ({c:.6g})" if self.constrained else ""))
        if self.base.unidentifiable():
            lines.append("not identifiable from these data (kept at the prior):")
            lines += [f"  {u}" for u in self.base.unidentifiable()]
        if self.friction is not None:
            lines.append("joint friction (viscous [N s/m, N m s/rad], Coulomb [N, N m]):")
            lines += [f"  {k} = {v:.6g}" for k, v in zip(FRICTION_NAMES, self.friction, strict=True)]
        lines += self._drive_lines()
        lines += _check_lines("fit", self.fit)
        if self.validation is not None:
            lines += _check_lines("held-out", self.validation)
        return "\n".join(lines)

    def _full(self) -> NDArray[np.float64]:
        """The fitted vector of the base map's columns: pi, then friction and rotor inertias where fitted."""
        parts = [np.zeros(0) if self.scope == "drives" else self.pi,
                 self.friction if self.friction is not None else np.zeros(0)]
        if self.rotor_inertia is not None and self.drives is not None:
            parts.append(self.rotor_inertia * self.drives.r**2 * self.drives.eta)
        return np.concatenate(parts)

    def _drive_lines(self) -> list[str]:
        if self.motor_friction is None:
            return []
        mf, sd = self.motor_friction, self.motor_friction_std
        lines = ["motor side, for the drives file (viscous [N m s/rad], coulomb [N m]" +
                 (", rotor_inertia [kg m^2]" if self.rotor_inertia is not None else "") + ") +- std:"]
        for i in range(4):
            text = (f"  drive.{i + 1}: viscous = {mf[0, i]:.6g}" + _pm(sd, (0, i)) + f", coulomb = {mf[1, i]:.6g}"
                    + _pm(sd, (1, i)))
            if self.rotor_inertia is not None:
                text += f", rotor_inertia = {self.rotor_inertia[i]:.6g}" + _pm(self.rotor_inertia_std, (i,))
            lines.append(text)
        if self.rotor_inertia is None:
            lines.append("  rotor_inertia: not fitted (forces measured at the joints do not see the rotors; the "
                         "drives file's values are kept)")
        elif self.rotor_inertia_std is not None and np.isnan(self.rotor_inertia_std).any():
            lines.append("  (no std: not identifiable on its own, see the combinations above; the unidentifiable "
                         "part keeps the drives file's value)")
        if self.fit.tm_rms is not None and self.fit.tm_noise is not None:
            lines.append("motor-torque residual RMS per drive [N m] (noise): " + ", ".join(
                f"{r:.4g} ({n:.4g})" for r, n in zip(self.fit.tm_rms, self.fit.tm_noise, strict=True)))
        return lines

    def drives_toml(self, sources: Sequence[str] = ()) -> str:
        """The fitted drives file (:attr:`fitted_drives`; the keys :func:`~rpm_casadi.drives.load_drives` reads),
        headed by a comment block with the fit quality (needs ``drives=``)."""
        if self.fitted_drives is None:
            raise InputError("no drives were fitted (identify(..., drives=))")
        head = ["# Drives fitted by `rpm-casadi identify`" + (" from " + ", ".join(sources) if sources else "")
                + ": viscous, coulomb" + (" and rotor_inertia" if self.rotor_inertia is not None else "")
                + " fitted; every other key copied from the input drives file."]
        head += ["# " + line for line in self._drive_lines()]
        return "\n".join(head) + "\n\n" + drives_toml(self.fitted_drives)

    def predictions(self, data: DataLike) -> list[tuple[Measurement, NDArray[np.float64]]]:
        """Each measurement with the forces the fitted parameters predict for it (N, 4), default pinv split."""
        return [(d, _predict(self.params, [d], False, self.friction)) for d in self._data(data)]

    def _data(self, data: DataLike) -> list[Measurement]:
        mech = Mechanism(self.mode, params=self.params, compiled=False)
        return _with_forces(mech, _measurements(data, self.mode, self.prior), self.fitted_drives or self.drives)

    def check(self, data: DataLike) -> Check:
        """Residuals of the fitted parameters on other measurements (of the same mode)."""
        return _check(self.params, self._data(data), False, self.friction, self.fitted_drives)


def _pm(std: NDArray[np.float64] | None, k: tuple[int, ...]) -> str:
    return "" if std is None or not np.isfinite(std[k]) else f" +- {std[k]:.2g}"


def _check_lines(what: str, c: Check) -> list[str]:
    out = [f"{what}: residual RMS per actuator against the noise estimate ({c.samples} samples)"]
    for i in range(4):
        unit = "N m" if i == 3 else "N"
        out.append(f"  f{i + 1}: {c.residual_rms[i]:.4g} {unit}  (noise {c.noise[i]:.4g} {unit})")
    return out


def _measurements(data: DataLike, mode: str, params: Parameters) -> list[Measurement]:
    """The measurements of ``data``; files are read with ``params`` (the forward kinematics of encoder files)."""
    items = [data] if isinstance(data, (Measurement, str)) else list(data)
    if not items:
        raise InputError("identify needs at least one measurement")
    out = [d if isinstance(d, Measurement) else read_measurement(d, mode=mode, params=params) for d in items]
    for d in out:
        if not isinstance(d, Measurement):
            raise InputError(f"expected a Measurement or a file name, got {type(d).__name__}")
        if d.mode.name != mode:
            raise InputError(f"{d.source}: a {d.mode.name} motion, expected {mode}")
    return out


def _stack(params: Parameters, data: list[Measurement]) -> tuple[NDArray[np.float64], ...]:
    """Y (N, n, 17), J (N, 4, n), y = J^T F (N, n), F (N, 4), q, qd, qdd over all measurements."""
    mode = data[0].mode.name
    q = np.concatenate([d.q for d in data])
    qd = np.concatenate([d.qd for d in data])
    qdd = np.concatenate([d.qdd for d in data])
    F = np.concatenate([d.F for d in data])
    Y = regressor(mode, q, qd, qdd, params=params)
    jac = model_functions(params, mode)["jacobian"]
    J = np.asarray(jac.map(len(q))(q.T)).reshape(4, len(q), -1).transpose(1, 0, 2)
    bad = ~(np.isfinite(Y).all(axis=(1, 2)) & np.isfinite(J).all(axis=(1, 2)))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        ends = np.cumsum([len(d) for d in data])
        i = int(np.searchsorted(ends, k, side="right"))
        row = k - (int(ends[i - 1]) if i else 0)
        raise InputError(f"{data[i].source}: the pose of sample {row} (t = {data[i].t[row]:g} s) is out of "
                         f"reach: {data[i].q[row].tolist()}")
    y = np.einsum("kin,ki->kn", J, F)
    return Y, J, y, F, q, qd, qdd


def _friction_columns(J: NDArray[np.float64], qd: NDArray[np.float64]) -> NDArray[np.float64]:
    """C, shape (N, 4, 8): the actuator forces of unit viscous and Coulomb coefficients, ``F = C theta``."""
    dd = np.einsum("kin,kn->ki", J, qd)  # actuator rates d' [m/s, rad/s]
    C = np.zeros((len(dd), 4, 8))
    idx = np.arange(4)
    C[:, idx, idx] = dd
    C[:, idx, 4 + idx] = np.sign(dd)
    return C


def _whiten(J: NDArray[np.float64], sigma: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per sample the inverse Cholesky factor of J^T diag(sigma^2) J, shape (N, n, n)."""
    S = np.einsum("kin,i,kim->knm", J, sigma**2, J)
    C = np.linalg.cholesky(S)
    eye = np.broadcast_to(np.eye(J.shape[2]), S.shape)
    return np.asarray(np.linalg.solve(C, eye), dtype=np.float64)


def _predict(params: Parameters, data: list[Measurement], compiled: bool | None,
             friction: NDArray[np.float64] | None) -> NDArray[np.float64]:
    """The forces ``params`` predict (default split, plus the joint friction) at the samples of ``data``, (N, 4)."""
    mech = Mechanism(data[0].mode.name, params=params, compiled=compiled)
    q, qd, qdd = (np.concatenate([getattr(d, k) for d in data]) for k in ("q", "qd", "qdd"))
    F = np.asarray(mech.forces(q, qd, qdd), dtype=np.float64)
    if friction is not None:
        jac = model_functions(params, data[0].mode.name)["jacobian"]
        J = np.asarray(jac.map(len(q))(q.T)).reshape(4, len(q), -1).transpose(1, 0, 2)
        F = F + _friction_columns(J, qd) @ friction
    return F


def _check(params: Parameters, data: list[Measurement], compiled: bool | None = None,
           friction: NDArray[np.float64] | None = None, drives: Drives | None = None) -> Check:
    _, J, y, F, *_ = _stack(params, data)
    pred = _predict(params, data, compiled, friction)
    tau = np.einsum("kin,ki->kn", J, pred)
    rms, noise = np.sqrt(np.mean((F - pred) ** 2, axis=0)), _pooled_noise(data)
    torques = drives is not None and all(d.tm is not None for d in data)
    return Check(residual_rms=rms, tau_rms=np.sqrt(np.mean((y - tau) ** 2, axis=0)), noise=noise, samples=len(F),
                 tm_rms=rms / drives.load_scale if torques and drives is not None else None,
                 tm_noise=noise / drives.load_scale if torques and drives is not None else None)


def _pooled_noise(data: list[Measurement]) -> NDArray[np.float64]:
    """The noise estimate of each actuator over several measurements (variances weighted by length), (4,)."""
    var = np.sum([noise_estimate(d.F) ** 2 * len(d) for d in data], axis=0) / sum(len(d) for d in data)
    return np.asarray(np.sqrt(var), dtype=np.float64)


def _consistent(params: Parameters, pi: NDArray[np.float64]) -> Parameters | None:
    if np.any(pi[:7] < _MIN_MASS) or np.any(pi[13:] < 0):  # masses; link, rotor inertias and friction
        return None
    try:
        return with_inertial(params, pi[:len(INERTIAL_NAMES)])
    except ParameterError:
        return None


def _pi_of(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Constrained-fit variables -> pi: x holds the Cholesky factor of I_platform in place of its entries."""
    c11, c21, c31, c22, c32, c33 = x[7:13]
    C = np.array([[c11, 0, 0], [c21, c22, 0], [c31, c32, c33]])
    T = C @ C.T
    return np.concatenate([x[:7], [T[0, 0], T[0, 1], T[0, 2], T[1, 1], T[1, 2], T[2, 2]], x[13:]])


def _constrained(R: NDArray[np.float64], c: NDArray[np.float64], prior: NDArray[np.float64],
                 start: NDArray[np.float64], scale: NDArray[np.float64]) -> NDArray[np.float64]:
    """min |R pi - c|^2 + small pull to the prior, pi physically consistent (see the module text)."""
    reg = 1e-6 * np.linalg.norm(R) / np.sqrt(len(prior))

    def residual(x: NDArray[np.float64]) -> NDArray[np.float64]:
        p = _pi_of(x)
        return np.concatenate([R @ p - c, reg * (p - prior) / scale])

    def to_x(p: NDArray[np.float64]) -> NDArray[np.float64]:
        T = np.array([[p[7], p[8], p[9]], [p[8], p[10], p[11]], [p[9], p[11], p[12]]])
        w, V = np.linalg.eigh(T)
        C = np.linalg.cholesky(V @ np.diag(np.maximum(w, 1e-3 * max(w.max(), 1e-12))) @ V.T)
        x = p.copy()
        x[7:13] = [C[0, 0], C[1, 0], C[2, 0], C[1, 1], C[2, 1], C[2, 2]]
        x[:7] = np.maximum(x[:7], 2 * _MIN_MASS)
        x[13:] = np.maximum(x[13:], 0.0)
        return x

    floor = np.sqrt(1e-9 * max(float(np.max(prior[7:13])), 1e-12))
    lo = np.full(len(prior), -np.inf)
    lo[:7] = _MIN_MASS
    lo[[7, 10, 12]] = floor
    lo[13:] = 0.0
    x0 = np.maximum(to_x(start), lo + 1e-15)
    sol = scipy.optimize.least_squares(residual, x0, bounds=(lo, np.inf), x_scale=np.sqrt(np.abs(x0)) + 1e-6,
                                       xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=2000)
    return _pi_of(sol.x)


def _with_forces(m: Mechanism, data: list[Measurement], drives: Drives | None) -> list[Measurement]:
    """Measurements with motor torques get the forces they stand for (needs ``drives``, whose ``Jm`` it takes)."""
    out = []
    for d in data:
        if d.tm is not None:
            if drives is None:
                raise InputError(f"{d.source}: motor torques need the drives (drives=, --drives FILE)")
            acc = actuator_accelerations(m, d.q, qd=d.qd, qdd=d.qdd)
            d = dataclasses.replace(d, F=torque_forces(drives, d.tm, acc))
        out.append(d)
    return out


def _without_rotors(drives: Drives) -> Drives:
    """``drives`` with every rotor inertia 0: torques then give ``F + (reflected inertia) d''`` for the fit."""
    return Drives([dataclasses.replace(d, rotor_inertia=0.0) for d in drives.drives])


def _inertia_columns(m: Mechanism, data: list[Measurement]) -> NDArray[np.float64]:
    """D, shape (N, 4, 4): the actuator forces of unit reflected rotor inertias, ``F = D rho`` (``d_i''`` on the
    diagonal at the samples with motor torques, 0 at those with measured forces)."""
    D = np.zeros((sum(len(d) for d in data), 4, 4))
    k = 0
    for d in data:
        if d.tm is not None:
            acc = actuator_accelerations(m, d.q, qd=d.qd, qdd=d.qdd)
            D[k:k + len(d), np.arange(4), np.arange(4)] = acc
        k += len(d)
    return D


def _noise(meas: list[Measurement], sigma: ArrayLike | None) -> NDArray[np.float64]:
    if sigma is None:
        return _pooled_noise(meas)
    sig = np.asarray(sigma, dtype=float).reshape(-1)
    if sig.shape != (4,) or not np.all(np.isfinite(sig)) or np.any(sig < 0):
        raise InputError(f"sigma must be 4 finite values >= 0, got {sigma!r}")
    return sig


def _wls(A: NDArray[np.float64], b: NDArray[np.float64],
         base: BaseParameters) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """beta, its covariance ``s^2 (A_b^T A_b)^-1`` and the residual variance s^2 of the whitened base equations."""
    Ab = A[:, list(base.independent)]
    Q, R = np.linalg.qr(Ab)
    beta = scipy.linalg.solve_triangular(R, Q.T @ b)
    s2 = float(np.sum((b - Ab @ beta) ** 2) / max(len(b) - base.count, 1))
    Rinv = scipy.linalg.solve_triangular(R, np.eye(base.count))
    return beta, s2 * (Rinv @ Rinv.T), s2


def identify(mech: MechanismLike, data: DataLike, *, params: Parameters | None = None,
             validate: DataLike | None = None, sigma: ArrayLike | None = None, friction: bool = False,
             drives: Drives | None = None, fit: str = "all", tol: float = RANK_TOLERANCE,
             compiled: bool | None = False) -> Identification:
    """Fit the masses and inertias (and with ``friction`` the joint friction) to measured motions.

    Parameters
    ----------
    mech : Mechanism or str
        The mode the data were measured in, and the prior parameters (geometry, g and the values
        of what the data cannot identify); a mode name builds one with ``params=``.
    data : Measurement, file name, or a sequence of them
        Measured motions (:func:`~.data.measurement`, :func:`~.data.read_measurement`), all in
        the mechanism's mode.
    validate : the same, optional
        Held-out motions: :attr:`Identification.validation` gives the fitted model's residuals on them.
    sigma : array, shape (4,), optional
        The force noise per actuator [N, N, N, N m]; default estimated from the data
        (:func:`noise_estimate`).
    friction : bool
        Also fit viscous and Coulomb friction at each actuator, on the joint side:
        ``F_i = (rigid-body force) + viscous_i d_i' + coulomb_i sign(d_i')``
        (:data:`FRICTION_NAMES`; kept >= 0), reported in :attr:`Identification.friction`.
    drives : Drives, optional
        The drives (docs/drives.md): measurements with motor torques (:attr:`Measurement.tm`) are
        turned into forces by :func:`~.data.torque_forces`, the friction is fitted (``friction``
        implied) and also given motor side (:attr:`Identification.motor_friction`); with motor
        torques the rotor inertias ``Jm_i`` too (:attr:`Identification.rotor_inertia`), and
        :attr:`Identification.fitted_drives` is ``drives`` with the fitted values. Measured forces
        (``f1..f4``, at the joints) do not see the rotors: ``Jm`` is then kept.
    fit : ``"all"`` or ``"drives"``
        ``"all"``: the masses and inertias with the friction and rotor inertias. A rotor's reflected
        inertia ``r_i^2 eta_i Jm_i`` moves exactly like slider i's mass (``I_rotor`` for drive 4), so
        the data give only their sum; the fit splits it nearest the prior (``params`` and
        ``drives``), and ``Jm_i`` gets no standard deviation. ``"drives"``: with motor torques only,
        the mechanism's masses and inertias held at the prior (from CAD, or a fit of measured
        forces) and only ``Jm``, ``b``, ``c`` fitted, each identifiable with its standard deviation.
    tol : float
        Rank tolerance of the base-parameter QR (:func:`~.base.base_parameters`).
    compiled : bool or None
        The backend of the force predictions (see :class:`~rpm_casadi.Mechanism`). Default False
        (the SX virtual machine): the fitted parameters are a new set, and compiling a core for
        them takes longer than the predictions.

    Returns
    -------
    Identification
    """
    m = as_mechanism(mech, params=params, compiled=compiled)
    mode = m.mode.name
    prior = m.params
    raw = _measurements(data, mode, prior)
    rotors = drives is not None and any(d.tm is not None for d in raw)  # fit Jm: torques see the rotors
    meas = _with_forces(m, raw, None if drives is None else _without_rotors(drives) if rotors else drives)
    friction = friction or drives is not None
    Y, J, y, F, q, qd, _ = _stack(prior, meas)
    labels = INERTIAL_NAMES
    if friction:  # the extra columns J^T C of J^T F = Y pi + J^T C theta
        Y = np.concatenate([Y, np.einsum("kin,kij->knj", J, _friction_columns(J, qd))], axis=2)
        labels = INERTIAL_NAMES + FRICTION_NAMES
    if rotors:  # and J^T D rho, rho the reflected rotor inertias r^2 eta Jm
        Y = np.concatenate([Y, np.einsum("kin,kij->knj", J, _inertia_columns(m, meas))], axis=2)
        labels = labels + INERTIA_NAMES
    if fit not in ("all", "drives"):
        raise InputError(f"fit must be 'all' or 'drives', got {fit!r}")
    if fit == "drives":
        if not rotors:
            raise InputError("fit='drives' needs drives= and measured motor torques (tm1..tm4 or i1..i4): forces "
                             "measured at the joints do not see the drives")
        assert drives is not None
        return _fit_drives(m, raw, meas, drives, (Y, J, y), sigma=sigma, validate=validate, tol=tol)
    N, n = y.shape
    if N * n < len(labels):
        raise InputError(f"{N} samples give {N * n} equations, fewer than the {len(labels)} parameters")
    sig = _noise(meas, sigma)
    # A noise-free column would make J^T diag(sigma^2) J singular: floor at a share of the largest.
    floor = max(float(sig.max()), 1e-12 * max(float(np.abs(F).max()), 1.0)) * 1e-3
    Wh = _whiten(J, np.maximum(sig, floor))
    A = np.einsum("knm,kmp->knp", Wh, Y).reshape(N * n, -1)
    b = np.einsum("knm,km->kn", Wh, y).reshape(-1)
    base = base_parameters(A, tol=tol, labels=labels)
    beta, cov, s2 = _wls(A, b, base)
    # The full set nearest the prior (relative change; friction from 0 on a scale of 1; the rotor inertias from
    # the drives file's) with these base parameters.
    ni = len(INERTIAL_NAMES)
    pi0 = np.concatenate([inertial_vector(prior), np.zeros(len(labels) - ni)])
    scale = np.concatenate([np.abs(pi0[:ni]) + 1e-9, np.ones(len(labels) - ni)])
    if rotors:
        assert drives is not None
        pi0[-4:] = drives.Jm * drives.r**2 * drives.eta
        scale[-4:] = np.abs(pi0[-4:]) + 1e-9
    B = base.map
    M = scale[:, None] * np.linalg.pinv(B * scale)  # pi = pi0 + M (beta - B pi0)
    pi = pi0 + M @ (beta - B @ pi0)
    fitted = _consistent(prior, pi)
    constrained = fitted is None
    if fitted is None:
        LOGGER.info("the least-squares parameters are not physically consistent: constrained fit")
        Qf, Rf = np.linalg.qr(A)
        pi = _constrained(Rf, Qf.T @ b, pi0, pi, scale)
        fitted = with_inertial(prior, pi[:ni])
    # The std of each entry alone, where it is identifiable alone (no unidentifiable direction moves it).
    alone = np.all(np.abs(base.nullspace) < 1e-12, axis=1)
    pi_std = np.where(alone, np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", M, cov, M), 0.0)), np.nan)
    theta = pi[ni:ni + 8] if friction else None
    drive_fit = _drive_fit(drives, pi[ni:], pi_std[ni:], rotors) if drives is not None else None
    fitted_drives = None if drive_fit is None else drive_fit[0]
    if rotors:  # the forces of the torques with the fitted Jm, for the residuals
        meas = _with_forces(m, raw, fitted_drives)
    check = _check(fitted, meas, m.compiled, theta, fitted_drives)
    val = (_check(fitted, _with_forces(m, _measurements(validate, mode, prior), fitted_drives or drives), m.compiled,
                  theta, fitted_drives) if validate is not None else None)
    return Identification(params=fitted, prior=prior, base=base, beta=beta, beta_std=np.sqrt(np.diag(cov)),
                          pi=pi[:ni], friction=theta, motor_friction=None if drive_fit is None else drive_fit[1],
                          sigma=sig, fit=check, validation=val, constrained=constrained, scale=float(np.sqrt(s2)),
                          mode=mode, drives=drives, fitted_drives=fitted_drives,
                          motor_friction_std=None if drive_fit is None else drive_fit[2],
                          rotor_inertia=None if drive_fit is None else drive_fit[3],
                          rotor_inertia_std=None if drive_fit is None else drive_fit[4])


def _drive_fit(drives: Drives, extra: NDArray[np.float64], extra_std: NDArray[np.float64], rotors: bool) -> tuple[
        Drives, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64] | None, NDArray[np.float64] | None]:
    """The fitted drives, motor friction (2, 4) and its std, rotor inertias (4,) and their std (or None).

    ``extra``: the joint-side friction (8,) and, with ``rotors``, reflected rotor inertias (4,) after it.
    Motor side: ``b = viscous / (r^2 eta)``, ``c = coulomb / (r eta)``, ``Jm = rho / (r^2 eta)``.
    """
    r2e, re = drives.r**2 * drives.eta, drives.load_scale
    motor = np.vstack([extra[:4] / r2e, extra[4:8] / re])
    motor_std = np.vstack([extra_std[:4] / r2e, extra_std[4:8] / re])
    Jm = extra[8:12] / r2e if rotors else None
    Jm_std = extra_std[8:12] / r2e if rotors else None
    new = [dataclasses.replace(d, viscous=float(max(motor[0, i], 0.0)), coulomb=float(max(motor[1, i], 0.0)),
                               rotor_inertia=d.rotor_inertia if Jm is None else float(max(Jm[i], 0.0)))
           for i, d in enumerate(drives.drives)]
    return Drives(new), motor, motor_std, Jm, Jm_std


def _fit_drives(m: Mechanism, raw: list[Measurement], meas: list[Measurement], drives: Drives,
                stacked: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]], *,
                sigma: ArrayLike | None, validate: DataLike | None, tol: float) -> Identification:
    """``identify(fit="drives")``: the mechanism's inertial parameters held at the prior, the drive terms
    (the joint-side friction and reflected rotor inertias, columns 17.. of ``Y``) by weighted least squares,
    kept >= 0 (a bounded least squares where the plain one gives a negative value)."""
    Y, J, y = stacked
    prior, ni = m.params, len(INERTIAL_NAMES)
    pi_prior = inertial_vector(prior)
    rhs = y - Y[:, :, :ni] @ pi_prior
    N, n = y.shape
    sig = _noise(meas, sigma)
    Wh = _whiten(J, np.maximum(sig, max(float(sig.max()), 1e-12) * 1e-3))
    A = np.einsum("knm,kmp->knp", Wh, Y[:, :, ni:]).reshape(N * n, -1)
    b = np.einsum("knm,km->kn", Wh, rhs).reshape(-1)
    base = base_parameters(A, tol=tol, labels=FRICTION_NAMES + INERTIA_NAMES)
    beta, cov, s2 = _wls(A, b, base)
    x0 = np.concatenate([np.zeros(8), drives.Jm * drives.r**2 * drives.eta])
    scale = np.concatenate([np.ones(8), np.abs(x0[8:]) + 1e-9])
    B = base.map
    M = scale[:, None] * np.linalg.pinv(B * scale)
    x = x0 + M @ (beta - B @ x0)
    constrained = bool(np.any(x < 0))
    if constrained:
        LOGGER.info("a drive coefficient came out negative: bounded least squares")
        x = scipy.optimize.lsq_linear(A, b, bounds=(0.0, np.inf)).x
    alone = np.all(np.abs(base.nullspace) < 1e-12, axis=1)
    x_std = np.where(alone, np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", M, cov, M), 0.0)), np.nan)
    fitted_drives, motor, motor_std, Jm, Jm_std = _drive_fit(drives, x, x_std, True)
    theta = x[:8]
    check = _check(prior, _with_forces(m, raw, fitted_drives), m.compiled, theta, fitted_drives)
    val = (_check(prior, _with_forces(m, _measurements(validate, m.mode.name, prior), fitted_drives), m.compiled, theta,
                  fitted_drives) if validate is not None else None)
    return Identification(params=prior, prior=prior, base=base, beta=beta, beta_std=np.sqrt(np.diag(cov)),
                          pi=pi_prior, friction=theta, motor_friction=motor, sigma=sig, fit=check, validation=val,
                          constrained=constrained, scale=float(np.sqrt(s2)), mode=m.mode.name, drives=drives,
                          fitted_drives=fitted_drives, motor_friction_std=motor_std, rotor_inertia=Jm,
                          rotor_inertia_std=Jm_std, scope="drives")
