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
from ..drives import Drives
from ..errors import InputError, ParameterError
from ..mechanism.drive_bounds import actuator_accelerations
from ..mechanism.mechanism import Mechanism
from ..mechanism.resolve import MechanismLike, as_mechanism
from ..model.dynamics import model_functions
from .base import RANK_TOLERANCE, BaseParameters, base_parameters
from .data import Measurement, read_measurement, torque_forces
from .regressor import INERTIAL_NAMES, inertial_vector, regressor, with_inertial

__all__ = ["DataLike", "Check", "FRICTION_NAMES", "Identification", "identify", "noise_estimate"]

LOGGER = logging.getLogger(__name__)

#: What ``identify`` takes as data: a Measurement, a file name, or a sequence of either.
DataLike = Measurement | str | Sequence[Measurement | str]

#: The joint-friction coefficients of ``identify(..., friction=True)``, in order; units
#: N s/m and N for actuators 1-3, N m s/rad and N m for actuator 4.
FRICTION_NAMES: tuple[str, ...] = tuple(f"viscous[{i}]" for i in range(1, 5)) + tuple(
    f"coulomb[{i}]" for i in range(1, 5))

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
    """

    residual_rms: NDArray[np.float64]
    tau_rms: NDArray[np.float64]
    noise: NDArray[np.float64]
    samples: int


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
        The drives the fit used (``drives=``), to turn motor torques of further data into forces.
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

    def summary(self) -> str:
        """A plain-text report: the base parameters with their std, what is not identifiable, residuals."""
        lines = [f"identification, mode {self.mode}, {self.fit.samples} samples, "
                 f"{self.base.count} of {len(INERTIAL_NAMES)} combinations identifiable"
                 + (" (constrained fit: the plain one was not physically consistent)" if self.constrained else "")]
        lines.append("base parameters [kg, kg m^2]: least-squares estimate +- std"
                     + ("  (the consistent fit's value)" if self.constrained else ""))
        full = np.concatenate([self.pi, self.friction if self.friction is not None else []])
        consistent = self.base.beta(full)
        for name, b, s, c in zip(self.base.names(), self.beta, self.beta_std, consistent, strict=True):
            lines.append(f"  {name} = {b:.6g} +- {s:.2g}" + (f"  ({c:.6g})" if self.constrained else ""))
        if self.base.unidentifiable():
            lines.append("not identifiable from these data (kept at the prior):")
            lines += [f"  {u}" for u in self.base.unidentifiable()]
        if self.friction is not None:
            lines.append("joint friction (viscous [N s/m, N m s/rad], Coulomb [N, N m]):")
            lines += [f"  {k} = {v:.6g}" for k, v in zip(FRICTION_NAMES, self.friction, strict=True)]
        if self.motor_friction is not None:
            lines.append("motor side, for the drives file (viscous [N m s/rad], coulomb [N m]):")
            lines += [f"  drive.{i + 1}: viscous = {self.motor_friction[0, i]:.6g}, coulomb = "
                      f"{self.motor_friction[1, i]:.6g}" for i in range(4)]
        lines += _check_lines("fit", self.fit)
        if self.validation is not None:
            lines += _check_lines("held-out", self.validation)
        return "\n".join(lines)

    def predictions(self, data: DataLike) -> list[tuple[Measurement, NDArray[np.float64]]]:
        """Each measurement with the forces the fitted parameters predict for it (N, 4), default pinv split."""
        return [(d, _predict(self.params, [d], False, self.friction)) for d in self._data(data)]

    def _data(self, data: DataLike) -> list[Measurement]:
        mech = Mechanism(self.mode, params=self.params, compiled=False)
        return _with_forces(mech, _measurements(data, self.mode), self.drives)

    def check(self, data: DataLike) -> Check:
        """Residuals of the fitted parameters on other measurements (of the same mode)."""
        return _check(self.params, self._data(data), False, self.friction)


def _check_lines(what: str, c: Check) -> list[str]:
    out = [f"{what}: residual RMS per actuator against the noise estimate ({c.samples} samples)"]
    for i in range(4):
        unit = "N m" if i == 3 else "N"
        out.append(f"  f{i + 1}: {c.residual_rms[i]:.4g} {unit}  (noise {c.noise[i]:.4g} {unit})")
    return out


def _measurements(data: DataLike, mode: str) -> list[Measurement]:
    items = [data] if isinstance(data, (Measurement, str)) else list(data)
    if not items:
        raise InputError("identify needs at least one measurement")
    out = [d if isinstance(d, Measurement) else read_measurement(d, mode=mode) for d in items]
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
           friction: NDArray[np.float64] | None = None) -> Check:
    _, J, y, F, *_ = _stack(params, data)
    pred = _predict(params, data, compiled, friction)
    tau = np.einsum("kin,ki->kn", J, pred)
    return Check(residual_rms=np.sqrt(np.mean((F - pred) ** 2, axis=0)),
                 tau_rms=np.sqrt(np.mean((y - tau) ** 2, axis=0)), noise=_pooled_noise(data), samples=len(F))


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
    """Measurements with motor torques get the forces they stand for (needs ``drives``)."""
    out = []
    for d in data:
        if d.tm is not None:
            if drives is None:
                raise InputError(f"{d.source}: motor torques need the drives (drives=, --drives FILE)")
            acc = actuator_accelerations(m, d.q, qd=d.qd, qdd=d.qdd)
            d = dataclasses.replace(d, F=torque_forces(drives, d.tm, acc))
        out.append(d)
    return out


def _noise(meas: list[Measurement], sigma: ArrayLike | None) -> NDArray[np.float64]:
    if sigma is None:
        return _pooled_noise(meas)
    sig = np.asarray(sigma, dtype=float).reshape(-1)
    if sig.shape != (4,) or not np.all(np.isfinite(sig)) or np.any(sig < 0):
        raise InputError(f"sigma must be 4 finite values >= 0, got {sigma!r}")
    return sig


def _wls(A: NDArray[np.float64], b: NDArray[np.float64],
         base: BaseParameters) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """beta, its standard deviations and the residual variance s^2 of the whitened base equations."""
    Ab = A[:, list(base.independent)]
    Q, R = np.linalg.qr(Ab)
    beta = scipy.linalg.solve_triangular(R, Q.T @ b)
    s2 = float(np.sum((b - Ab @ beta) ** 2) / max(len(b) - base.count, 1))
    Rinv = scipy.linalg.solve_triangular(R, np.eye(base.count))
    return beta, np.sqrt(s2 * np.sum(Rinv**2, axis=1)), s2


def identify(mech: MechanismLike, data: DataLike, *, params: Parameters | None = None,
             validate: DataLike | None = None, sigma: ArrayLike | None = None, friction: bool = False,
             drives: Drives | None = None, tol: float = RANK_TOLERANCE,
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
        implied) and also given motor side (:attr:`Identification.motor_friction`).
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
    meas = _with_forces(m, _measurements(data, mode), drives)
    friction = friction or drives is not None
    Y, J, y, F, q, qd, _ = _stack(prior, meas)
    labels = INERTIAL_NAMES
    if friction:  # the extra columns J^T C of J^T F = Y pi + J^T C theta
        Y = np.concatenate([Y, np.einsum("kin,kij->knj", J, _friction_columns(J, qd))], axis=2)
        labels = INERTIAL_NAMES + FRICTION_NAMES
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
    beta, std, s2 = _wls(A, b, base)
    # The full set nearest the prior (relative change; friction from 0 on a scale of 1) with these base parameters.
    pi0 = np.concatenate([inertial_vector(prior), np.zeros(len(labels) - len(INERTIAL_NAMES))])
    scale = np.concatenate([np.abs(pi0[:len(INERTIAL_NAMES)]) + 1e-9, np.ones(len(labels) - len(INERTIAL_NAMES))])
    B = base.map
    pi = pi0 + scale * (np.linalg.pinv(B * scale) @ (beta - B @ pi0))
    fitted = _consistent(prior, pi)
    constrained = fitted is None
    if fitted is None:
        LOGGER.info("the least-squares parameters are not physically consistent: constrained fit")
        Qf, Rf = np.linalg.qr(A)
        pi = _constrained(Rf, Qf.T @ b, pi0, pi, scale)
        fitted = with_inertial(prior, pi[:len(INERTIAL_NAMES)])
    theta = pi[len(INERTIAL_NAMES):] if friction else None
    fit = _check(fitted, meas, m.compiled, theta)
    val = (_check(fitted, _with_forces(m, _measurements(validate, mode), drives), m.compiled, theta)
           if validate is not None else None)
    motor = None
    if drives is not None and theta is not None:
        motor = np.vstack([theta[:4] / (drives.r**2 * drives.eta), theta[4:] / (drives.r * drives.eta)])
    return Identification(params=fitted, prior=prior, base=base, beta=beta, beta_std=std,
                          pi=pi[:len(INERTIAL_NAMES)], friction=theta, motor_friction=motor, sigma=sig, fit=fit,
                          validation=val,
                          constrained=constrained, scale=float(np.sqrt(s2)), mode=mode, drives=drives)
