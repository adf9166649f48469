"""The dynamics as a linear function of the inertial parameters: ``tau = Y(q, qd, qdd) pi``.

The inertial parameter vector ``pi`` (17 entries, SI, :data:`INERTIAL_NAMES`) holds the body
masses and inertias of :class:`~rpm_casadi.description.Parameters`: ``m_platform``,
``m_links[1..3]``, ``m_sliders[1..3]``, the six distinct entries of the symmetric ``I_platform``
(``xx, xy, xz, yy, yz, zz`` in the platform frame), ``I_links[1..3]`` and ``I_rotor``. The
geometry (``a``, ``L``) and ``g`` are fixed. The model places every centre of mass where
docs/model.md says (platform at o', links at mid-length), so it has no first-moment parameters.

``Y`` is the Jacobian of the parametric model's ``tau`` (:func:`~rpm_casadi.model.parametric_model`)
with respect to those symbols, by CasADi's AD; the kinetic and potential energies are linear in
masses and inertias, hence ``tau`` is exactly ``Y pi`` (tested at random ``pi``). In actuator space
the measured forces give ``J^T F = Y pi``.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.modes import get_mode
from ..description.parameters import Parameters
from ..errors import InputError
from ..model.parametric import parameter_layout, parameter_vector, parametric_model

__all__ = ["INERTIAL_NAMES", "INERTIAL_UNITS", "inertial_vector", "regressor", "regressor_function",
           "with_inertial"]

#: The entries of the inertial parameter vector ``pi``, in order.
INERTIAL_NAMES: tuple[str, ...] = (
    "m_platform", "m_links[1]", "m_links[2]", "m_links[3]", "m_sliders[1]", "m_sliders[2]", "m_sliders[3]",
    "I_platform[xx]", "I_platform[xy]", "I_platform[xz]", "I_platform[yy]", "I_platform[yz]", "I_platform[zz]",
    "I_links[1]", "I_links[2]", "I_links[3]", "I_rotor",
)
#: The SI unit of each entry of ``pi``.
INERTIAL_UNITS: tuple[str, ...] = ("kg",) * 7 + ("kg m^2",) * 10

#: The (row, column) of I_platform of each of its six distinct entries, in the order of ``pi``.
_TENSOR = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def _selection() -> NDArray[np.float64]:
    """S, shape (np, 17): the parametric vector's inertial entries as functions of ``pi``
    (both off-diagonal symbols of I_platform take the one entry of ``pi``)."""
    layout = parameter_layout()
    S = np.zeros((len(layout), len(INERTIAL_NAMES)))
    for e in layout:
        if e.field == "I_platform":
            S[e.index, 7 + _TENSOR.index(tuple(sorted(e.element)))] = 1.0
        elif e.field in ("m_platform", "I_rotor"):
            S[e.index, INERTIAL_NAMES.index(e.field)] = 1.0
        elif e.field in ("m_links", "m_sliders", "I_links"):
            S[e.index, INERTIAL_NAMES.index(f"{e.field}[{e.element[0] + 1}]")] = 1.0
    return S


def inertial_vector(params: Parameters) -> NDArray[np.float64]:
    """``pi`` of ``params``, shape (17,) [kg, kg m^2], the order of :data:`INERTIAL_NAMES`."""
    if not isinstance(params, Parameters):
        raise InputError(f"params must be a Parameters object, got {type(params).__name__}")
    Ip = params.I_platform
    assert Ip is not None and params.I_links is not None
    return np.array([params.m_platform, *params.m_links, *params.m_sliders,
                     *(Ip[i][j] for i, j in _TENSOR), *params.I_links, params.I_rotor], dtype=float)


def with_inertial(params: Parameters, pi: ArrayLike) -> Parameters:
    """``params`` with the masses and inertias of ``pi`` (17,) [kg, kg m^2]; geometry, g and limits kept.

    Raises :class:`~rpm_casadi.errors.ParameterError` for values :class:`Parameters` refuses
    (a mass not positive, an inertia tensor not positive definite, ...).
    """
    v = np.asarray(pi, dtype=float).reshape(-1)
    if v.shape != (len(INERTIAL_NAMES),):
        raise InputError(f"pi must have {len(INERTIAL_NAMES)} entries, got shape {np.shape(pi)}")
    T = np.zeros((3, 3))
    for k, (i, j) in enumerate(_TENSOR):
        T[i, j] = T[j, i] = v[7 + k]
    return params.replace(m_platform=float(v[0]), m_links=tuple(map(float, v[1:4])),
                          m_sliders=tuple(map(float, v[4:7])), I_platform=tuple(map(tuple, T.tolist())),
                          I_links=tuple(map(float, v[13:16])), I_rotor=float(v[16]))


@functools.lru_cache(maxsize=8)
def _jacobian_function(mode: str) -> ca.Function:
    """(q, qd, qdd, p) -> d tau / d p, shape (n, np): the parametric model's tau differentiated in p."""
    s = parametric_model(mode)
    return ca.Function("regressor", [s.q, s.qd, s.qdd, s.p], [ca.densify(ca.jacobian(s.tau, s.p))],
                       ["q", "qd", "qdd", "p"], ["Y"])


@functools.lru_cache(maxsize=16)
def regressor_function(mode: str, params: Parameters) -> ca.Function:
    """The regressor of ``mode`` with the geometry and gravity of ``params``: (q, qd, qdd) -> Y, shape (n, 17).

    ``Y`` does not depend on the inertial values of ``params`` (``tau`` is linear in them).
    """
    name = get_mode(mode).name
    f = _jacobian_function(name)
    n = get_mode(name).dof
    q, qd, qdd = (ca.SX.sym(k, n) for k in ("q", "qd", "qdd"))
    Y = ca.mtimes(f(q, qd, qdd, ca.DM(parameter_vector(params))), ca.DM(_selection()))
    return ca.Function("Y", [q, qd, qdd], [ca.densify(Y)], ["q", "qd", "qdd"], ["Y"])


@functools.lru_cache(maxsize=16)
def _mapped(mode: str, params: Parameters, N: int) -> ca.Function:
    """The regressor Function mapped over N samples (built once per size: an optimiser calls it often)."""
    return regressor_function(mode, params).map(N)


def regressor(mode: str, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, *,
              params: Parameters) -> NDArray[np.float64]:
    """The regressor at every sample.

    Parameters
    ----------
    mode : str
        ``1R2T``, ``2R1T`` or ``4DOF``.
    q, qd, qdd : array, shape (N, n)
        Poses [rad, m], velocities [rad/s, m/s], accelerations [rad/s^2, m/s^2].
    params : Parameters
        Geometry (``a``, ``L``) and ``g``; the inertial values are not used.

    Returns
    -------
    Y : array, shape (N, n, 17)
        ``tau_k = Y[k] @ pi`` [N m for angles, N for lengths].
    """
    n = get_mode(mode).dof
    Q, Qd, Qdd = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (q, qd, qdd))
    if not (Q.shape == Qd.shape == Qdd.shape and Q.shape[1:] == (n,)):
        raise InputError(f"q, qd, qdd must have the same shape (N, {n}), got {Q.shape}, {Qd.shape}, {Qdd.shape}")
    if not (np.isfinite(Q).all() and np.isfinite(Qd).all() and np.isfinite(Qdd).all()):
        raise InputError("q, qd and qdd must be finite")
    N = len(Q)
    out = np.asarray(_mapped(get_mode(mode).name, params, N)(Q.T, Qd.T, Qdd.T))  # (n, 17 N): blocks side by side
    return out.reshape(n, N, len(INERTIAL_NAMES)).transpose(1, 0, 2).copy()
