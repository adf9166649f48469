"""The model terms the capability needs at a batch of poses, in one CasADi call, and the payload.

At rest (``qd = 0``) the generalised forces are ``tau = M(q) qdd + G(q)``, and
``tau = J^T F``. One cached Function per (parameters, mode) returns, per pose, the
reach quantities (for the workspace mask), J, M, G and ``Jv``, the rows 3-5 of the
twist map K (the velocity of the platform centre o' is ``Jv qd``).

A point payload of mass ``m_p`` at o' adds ``m_p g z_o'`` to U and ``m_p/2 |Jv qd|^2``
to T, hence (exactly, for a point mass: it has no rotational inertia)

    G_p = G + m_p g Jv[2, :]^T,     M_p = M + m_p Jv^T Jv,

since ``d z_o'/dq`` is the z row of Jv.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..backend import MIN_PROJECTION
from ..description.modes import get_mode
from ..description.parameters import Parameters
from ..description.workspace import within_limits
from ..errors import InputError
from ..model.batch import evaluate
from ..model.dynamics import model_functions, symbolic_model

__all__ = ["RestTerms", "check_payload", "rest_function", "rest_terms"]


@dataclass(frozen=True)
class RestTerms:
    """The model at rest at N poses, payload included.

    Attributes
    ----------
    reachable : array, shape (N,) bool   every radicand of Eq. (6) >= 0, d4 defined, the terms finite,
                                         the mechanism's limits kept
    J : array, shape (N, 4, n)           actuator Jacobian dd/dq
    M : array, shape (N, n, n)           mass matrix [kg, kg m, kg m^2]
    G : array, shape (N, n)              gravity term dU/dq [N m for angles, N for lengths]
    Jv : array, shape (N, 3, n)          velocity of the platform centre o' per qd

    Unreachable poses hold NaN in J, M, G and Jv.
    """

    reachable: NDArray
    J: NDArray
    M: NDArray
    G: NDArray
    Jv: NDArray


@functools.lru_cache(maxsize=32)
def rest_function(params: Parameters, mode: str) -> ca.Function:
    """CasADi Function ``q (n,) -> radicands (3,), reach (3,), J (4, n), M (n, n), G (n,), Jv (3, n)``."""
    s = symbolic_model(params, get_mode(mode).name)
    outs = [s.radicands, s.reach, s.J, s.M, s.G, s.K[3:6, :]]
    names = ["radicands", "reach", "J", "M", "G", "Jv"]
    return ca.Function(f"rest_{s.mode.slug}", [s.q], ca.cse([ca.densify(o) for o in outs]), ["q"], names)


def check_payload(payload: float) -> float:
    """A payload mass [kg]: finite and >= 0."""
    if isinstance(payload, bool) or not isinstance(payload, (int, float, np.integer, np.floating)):
        raise InputError(f"payload must be a mass in kg (a number >= 0), got {payload!r}")
    p = float(payload)
    if not (np.isfinite(p) and p >= 0):
        raise InputError(f"payload must be a finite mass in kg, >= 0, got {p}")
    return p


def rest_terms(params: Parameters, mode: str, q: NDArray, payload: float = 0.0) -> RestTerms:
    """J, M, G (payload included) and the reach mask at poses q (N, n) [rad, m]; no error for unreachable poses."""
    m = get_mode(mode)
    q = np.asarray(q, dtype=float)
    n = len(q)
    fn = rest_function(params, m.name)
    rad, reach, J, M, G, Jv = (o.reshape(n, *fn.size_out(i)) for i, o in enumerate(evaluate(fn, n, q)))
    G, rad, reach = G[:, :, 0], rad[:, :, 0], reach[:, :, 0]
    with np.errstate(invalid="ignore"):
        ok = np.all(rad >= 0, axis=1) & (reach[:, 2] >= MIN_PROJECTION)
    ok &= (np.isfinite(J).all(axis=(1, 2)) & np.isfinite(M).all(axis=(1, 2)) & np.isfinite(G).all(axis=1)
           & np.isfinite(Jv).all(axis=(1, 2)))
    ok &= within_limits(params, evaluate(model_functions(params, m.name)["limits"], n, q)[0])
    mp = check_payload(payload)
    if mp > 0:
        M = M + mp * np.einsum("nki,nkj->nij", Jv, Jv)
        G = G + mp * params.g * Jv[:, 2, :]
    bad = ~ok
    if bad.any():
        J, M, G, Jv = (np.where(bad.reshape((-1,) + (1,) * (a.ndim - 1)), np.nan, a) for a in (J, M, G, Jv))
    return RestTerms(reachable=ok, J=J, M=M, G=G, Jv=Jv)
