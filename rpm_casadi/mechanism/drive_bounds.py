"""Actuator accelerations and the per-sample force bounds of a split with drives.

With :attr:`ForceSplit.drives <rpm_casadi.ForceSplit>` the bounded methods bound the motor
torques: at each sample the drive envelope at that sample's actuator speeds ``d_dot = J qd`` and
accelerations ``d_ddot = J qdd + (dJ/dt) qd`` gives a force box
(:meth:`ForceSplit.bounds_at <rpm_casadi.ForceSplit.bounds_at>`), within fmin..fmax.
"""

from __future__ import annotations

import weakref
from typing import Protocol

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..distribution.force_split import ForceSplit
from ..model.dynamics import Symbolic
from .distribute import distribute_within
from .result import ForceDistribution
from .state import KinematicState


class Mechanism(Protocol):
    """What these functions need of a :class:`~rpm_casadi.Mechanism` (typed without importing it: no cycle)."""

    @property
    def symbolic(self) -> Symbolic: ...


__all__ = ["actuator_accelerations", "actuator_rates", "distribute_with_drives", "drive_bounds"]

Array = NDArray[np.float64]

_ACC_CACHE: weakref.WeakKeyDictionary[Mechanism, ca.Function] = weakref.WeakKeyDictionary()


def actuator_accelerations(mechanism: Mechanism, q: ArrayLike, *, qd: ArrayLike, qdd: ArrayLike) -> Array:
    """Actuator accelerations ``d_ddot = J qdd + (dJ/dt) qd`` [m/s^2, rad/s^2 for d4], shape (N, 4).

    q, qd, qdd : arrays, shape (N, n). Exact (CasADi's directional derivative of ``J qd``).
    With ``qd = q'(s)``, ``qdd = q''(s)`` it is ``d^2 d / ds^2``, the actuators' second path derivative.
    """
    f = _ACC_CACHE.get(mechanism)
    if f is None:
        sym = mechanism.symbolic
        jv = ca.mtimes(sym.J, sym.qd)
        acc = ca.mtimes(sym.J, sym.qdd) + ca.jtimes(jv, sym.q, sym.qd)
        f = ca.Function("actuator_acc", [sym.q, sym.qd, sym.qdd], [acc])
        _ACC_CACHE[mechanism] = f
    Q, V, A = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (q, qd, qdd))
    out = f.map(len(Q))(Q.T, V.T, A.T)
    return np.asarray(out, dtype=float).T.reshape(len(Q), 4)


def actuator_rates(mechanism: Mechanism, J: ArrayLike, *, q: ArrayLike, qd: ArrayLike,
                   qdd: ArrayLike) -> tuple[Array, Array]:
    """Actuator rates ``d_dot = J qd`` and accelerations (:func:`actuator_accelerations`), (N, 4) each.

    J : array, shape (N, 4, n); q, qd, qdd : arrays, shape (N, n) [rad, m; /s; /s^2].
    """
    Jb = np.asarray(J, dtype=float)
    V = np.atleast_2d(np.asarray(qd, dtype=float))
    return np.einsum("nij,nj->ni", Jb, V), actuator_accelerations(mechanism, q, qd=qd, qdd=qdd)


def drive_bounds(mechanism: Mechanism, split: ForceSplit, J: ArrayLike, *, qd: ArrayLike, qdd: ArrayLike,
                 q: ArrayLike) -> tuple[Array, Array]:
    """The per-sample force bounds lo, hi (N, 4) [N, N, N, N m] of ``split`` (which has drives) at N samples.

    J : array, shape (N, 4, n); q, qd, qdd : arrays, shape (N, n) [rad, m; /s; /s^2].
    """
    return split.bounds_at(*actuator_rates(mechanism, J, q=q, qd=qd, qdd=qdd))


def distribute_with_drives(mechanism: Mechanism, state: KinematicState, split: ForceSplit, *, q: ArrayLike,
                           qd: ArrayLike, qdd: ArrayLike, compiled: bool | None) -> ForceDistribution:
    """The split of ``state`` (N samples) within each sample's drive box, with the motor outputs ``w``, ``tm``
    and ``i`` of :class:`ForceDistribution` filled in (``split`` has drives; q, qd, qdd (N, n) as ``state``'s)."""
    d_dot, d_ddot = actuator_rates(mechanism, state.batched().J, q=q, qd=qd, qdd=qdd)
    lo, hi = split.bounds_at(d_dot, d_ddot)
    return distribute_within(state, lo, hi, split=split, compiled=compiled).with_drive_outputs(d_dot, d_ddot)
