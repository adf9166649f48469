"""One call for every distribution method: :func:`distribute`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..model.batch import as_batch
from .closed_form import DEFAULT_COND_MAX, check_weights, pinv_forces

__all__ = ["METHODS", "ForceDistribution", "distribute"]

#: Names of the available methods.
METHODS = ("pinv",)


@dataclass(frozen=True)
class ForceDistribution:
    """Result of :func:`distribute`.

    Attributes
    ----------
    F : array, shape (4,) or (N, 4) [N, N, N, N m]
        Actuator forces, positive along increasing d_i.
    method : str
        The method's name.
    weights : array, shape (4,)
        Diagonal of W used.
    condition_number : array, shape () or (N,)
        Condition number of ``J^T W^-1 J``.
    """

    F: np.ndarray
    method: str
    weights: np.ndarray
    condition_number: np.ndarray


def distribute(J, tau, *, method: str = "pinv", weights=None, cond_max: float = DEFAULT_COND_MAX) -> ForceDistribution:
    """Split generalised forces ``tau`` over the four actuators, ``J^T F = tau``.

    Parameters
    ----------
    J : array, shape (4, n) or (N, 4, n)
        Actuator Jacobian dd/dq.
    tau : array, shape (n,) or (N, n)
        Generalised forces in the mode's coordinates.
    method : str
        ``"pinv"``: the weighted minimum-norm split of Eq. (35).
    weights : array, shape (4,), optional
        Diagonal of W, positive; default identity.
    cond_max : float
        Largest accepted condition number of ``J^T W^-1 J``.
    """
    J = np.asarray(J, dtype=float)
    single = J.ndim == 2
    Jb = J[None] if single else J
    if Jb.ndim != 3 or Jb.shape[1] != 4:
        raise InputError(f"J must have shape (4, n) or (N, 4, n), got {J.shape}")
    tau_b, _ = as_batch(tau, Jb.shape[2], "tau")
    if not np.all(np.isfinite(Jb)):
        raise InputError("J has non-finite entries")
    if tau_b.shape[0] != Jb.shape[0]:
        raise InputError(f"J has {Jb.shape[0]} samples, tau has {tau_b.shape[0]}")
    w = check_weights(weights)
    if method != "pinv":
        raise InputError(f"unknown distribution method {method!r}; valid methods are {', '.join(METHODS)}")
    F, cond = pinv_forces(Jb, tau_b, w, cond_max=cond_max)
    if single:
        F, cond = F[0], cond[0]
    return ForceDistribution(F=F, method=method, weights=w, condition_number=np.asarray(cond))
