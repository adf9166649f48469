"""A computed-torque tracking controller on the compiled core, one sample a call.

The law, at the measured state (q, qd) and the reference (q_ref, qd_ref, qdd_ref)::

    e = q_ref - q,   ed = qd_ref - qd
    qdd_cmd = qdd_ref + a (Kd ed + Kp e + Ki int e dt)
    tau = M(q) qdd_cmd + C(q, qd) qd + G(q)
    F = split(tau)                                   (the controller's ForceSplit)

with the diagonal gains Kp [1/s^2], Kd [1/s], Ki [1/s^3] per coordinate and the feedback scale
a in [0, 1]. ``tau`` is the model's inverse dynamics at (q, qd, qdd_cmd), so one call of the
compiled split (:class:`~rpm_casadi.control.ForceController` with ``qdd = qdd_cmd``) gives F.

Saturation (a bounded split whose bounds cannot be met with a = 1): the feedforward keeps
priority. The feedback scale a is bisected on [0, 1] (:data:`BISECTIONS` halvings) for the
largest value whose split is feasible; the set of feasible a is an interval containing 0 when
a = 0 is feasible (tau is affine in a and the feasible forces form a convex set), so bisection
finds its end. If even a = 0 is infeasible, a = 0 and the split's least-violation forces are
taken. The applied forces are clipped to the bounds in both cases (what a saturated drive
delivers), the sample is flagged :attr:`TrackingController.saturated`, and the integral of the
error is not advanced (conditional integration: no wind-up).

Gains: ``kp``, ``kd`` per coordinate, or natural frequency ``wn`` [rad/s] and damping ratio
``zeta`` per coordinate (``kp = wn^2``, ``kd = 2 zeta wn``: the error dynamics of an exact model
are ``e'' + kd e' + kp e = 0``). Defaults :data:`DEFAULT_WN` and :data:`DEFAULT_ZETA`
(critically damped); ``ki`` defaults to 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..codegen.track import BISECTIONS, DEFAULT_WN, DEFAULT_ZETA
from ..distribution.force_split import SplitLike
from ..errors import InputError
from ..mechanism import Mechanism, MechanismLike
from .controller import ForceController

__all__ = ["BISECTIONS", "DEFAULT_WN", "DEFAULT_ZETA", "TrackingController"]



def _gains(value: ArrayLike | None, name: str, n: int) -> list[float] | None:
    if value is None:
        return None
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (n,))
    except (TypeError, ValueError):
        raise InputError(f"{name} must be one number or {n}, got {value!r}") from None
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InputError(f"{name} must be finite and non-negative, got {np.asarray(value).tolist()}")
    return [float(v) for v in arr]


def _pd_gains(kp: ArrayLike | None, kd: ArrayLike | None, wn: ArrayLike | None,
              zeta: ArrayLike | None) -> tuple[list[float], list[float]]:
    """``(kp, kd)`` per coordinate from the gains given, or ``wn``/``zeta`` (see :class:`TrackingController`)."""
    if wn is not None and (kp is not None or kd is not None):
        raise InputError("give the gains as kp/kd or as wn/zeta, not both: wn sets kp = wn^2 and kd = 2 zeta wn")
    if zeta is not None and kp is not None and kd is not None:
        raise InputError("zeta does not go with both kp and kd (they set the damping themselves)")
    zeta_ = _gains(DEFAULT_ZETA if zeta is None else zeta, "zeta", 3)
    kp_, kd_ = _gains(kp, "kp", 3), _gains(kd, "kd", 3)
    assert zeta_ is not None
    if kp_ is None and kd_ is None:
        wn_ = _gains(DEFAULT_WN if wn is None else wn, "wn", 3)
        assert wn_ is not None
        return [w * w for w in wn_], [2 * z * w for z, w in zip(zeta_, wn_, strict=True)]
    if kd_ is None:
        assert kp_ is not None
        return kp_, [2 * z * math.sqrt(k) for z, k in zip(zeta_, kp_, strict=True)]
    if kp_ is None:
        if any(z == 0 for z in zeta_):
            raise InputError("kd alone needs zeta > 0 (kp = (kd / (2 zeta))^2); give kp as well")
        return [(d / (2 * z)) ** 2 for z, d in zip(zeta_, kd_, strict=True)], kd_
    return kp_, kd_


class TrackingController:
    """Computed-torque tracking with the split of a :class:`~rpm_casadi.ForceSplit`.

    Parameters
    ----------
    mech : Mechanism or str
        The controller's model (a mode name: the paper's parameters).
    split : ForceSplit or str, optional
        A closed-form split (``pinv`` default; ``exact`` with ``fmin``/``fmax`` for bounds).
    kp : float or array, shape (3,) [1/s^2]; kd : [1/s]
        Proportional and derivative gains per coordinate. Either may be given alone; the other
        then follows from ``zeta`` (``kd = 2 zeta sqrt(kp)``, ``kp = (kd / (2 zeta))^2``), so the
        error dynamics ``e'' + kd e' + kp e = 0`` keep the damping ratio ``zeta``.
    ki : float or array, shape (3,) [1/s^3]
        Integral gain (default 0).
    wn : float or array, shape (3,) [rad/s]; zeta : float or array, shape (3,)
        Natural frequency and damping ratio per coordinate (defaults :data:`DEFAULT_WN`,
        :data:`DEFAULT_ZETA`): ``kp = wn^2``, ``kd = 2 zeta wn``. ``wn`` does not go with ``kp``
        or ``kd``, nor ``zeta`` with both (each would contradict the other; an InputError).
    dt : float [s]
        Sample period: the step of the error integral (only used with ``ki``).

    Attributes
    ----------
    q, qd : array, shape (3,)            measured state buffers [rad, m; rad/s, m/s]
    q_ref, qd_ref, qdd_ref : array, (3,) reference buffers (write into them, then :meth:`step`)
    f : array, shape (4,) [N, N, N, N m] the forces of the last step (overwritten)
    qdd_cmd : array, shape (3,)          the commanded acceleration of the last step
    integral : array, shape (3,)         int e dt [rad s, m s]
    saturated : bool                     the last step scaled the feedback down or clipped
    scale : float                        the feedback scale a of the last step

    Examples
    --------
    >>> ctrl = TrackingController("1R2T", ForceSplit("exact", fmin=-3000, fmax=3000))
    >>> F = ctrl(([0.1, 0.0, 0.25], [0, 0, 0]), ([0.1, 0.001, 0.25], [0, 0, 0], [0, 0, 0]))
    """

    def __init__(self, mech: MechanismLike = "1R2T", split: SplitLike = None, *,
                 kp: ArrayLike | None = None, kd: ArrayLike | None = None, ki: ArrayLike = 0.0,
                 wn: ArrayLike | None = None, zeta: ArrayLike | None = None, dt: float = 1e-3) -> None:
        self._ctrl = ForceController(mech, split)
        self.split = self._ctrl.split
        self.kp, self.kd = _pd_gains(kp, kd, wn, zeta)
        ki_ = _gains(ki, "ki", 3)
        assert ki_ is not None
        self.ki = ki_
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise InputError(f"dt must be a positive number of seconds, got {dt!r}")
        self.dt = float(dt)
        self._integrating = any(k != 0.0 for k in self.ki)
        c = self._ctrl
        self.q, self.qd, self.qdd_cmd, self.f = c.q, c.qd, c.qdd, c.f
        self.q_ref, self.qd_ref, self.qdd_ref = np.zeros(3), np.zeros(3), np.zeros(3)
        self.integral = np.zeros(3)
        self._fb = np.zeros(3)
        self._bounded = self.split.bounded
        self._flag = c._fn.size1_out(1) == 1  # the bounded methods report feasibility; else compare
        self._lo, self._hi = self.split.lower, self.split.upper
        self._lov, self._hiv = self._lo.tolist(), self._hi.tolist()
        self.saturated = False
        self.scale = 1.0
        self._views: tuple[Any, ...] = tuple(a.data for a in (self.q, self.qd, self.q_ref, self.qd_ref, self.qdd_ref,
                                              self.qdd_cmd, self.integral, self._fb))
        self._run = c._run
        self._aux = c._aux.data
        self._fview = self.f.data

    @property
    def mechanism(self) -> Mechanism:
        """The controller's model."""
        return self._ctrl.mechanism

    @property
    def backend(self) -> str:
        """``"compiled C"`` or ``"SX virtual machine"``."""
        return self._ctrl.backend

    def __repr__(self) -> str:
        return (f"TrackingController(mode={self._ctrl.mode.name!r}, split={str(self.split)!r}, "
                f"kp={self.kp}, kd={self.kd}, ki={self.ki})")

    def reset(self) -> None:
        """Clear the error integral and the saturation flag."""
        self.integral[:] = 0.0
        self.saturated, self.scale = False, 1.0

    def __call__(self, state: tuple[ArrayLike, ArrayLike],
                 reference: tuple[ArrayLike, ArrayLike, ArrayLike]) -> NDArray[np.float64]:
        """Forces (4,) [N, N, N, N m] for ``state = (q, qd)`` and ``reference = (q_ref, qd_ref, qdd_ref)``.

        Each of the five is 3 finite numbers in the mode's coordinates; returns a view of :attr:`f`.
        """
        items: Sequence[Any] = (*state, *reference)
        if len(items) != 5:
            raise InputError("state must be (q, qd) and reference (q_ref, qd_ref, qdd_ref)")
        for name, buf, v in zip(("q", "qd", "q_ref", "qd_ref", "qdd_ref"),
                                (self.q, self.qd, self.q_ref, self.qd_ref, self.qdd_ref), items, strict=True):
            arr = np.asarray(v, dtype=float)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)):
                raise InputError(f"{name} must be 3 finite numbers, got {v!r}")
            buf[...] = arr
        return self.step()

    def step(self) -> NDArray[np.float64]:
        """Forces from the current contents of the state and reference buffers (no copies)."""
        q, qd, qr, qdr, qddr, cmd, integ, fb = self._views
        e0, e1, e2 = qr[0] - q[0], qr[1] - q[1], qr[2] - q[2]
        kp, kd = self.kp, self.kd
        f0 = kp[0] * e0 + kd[0] * (qdr[0] - qd[0])
        f1 = kp[1] * e1 + kd[1] * (qdr[1] - qd[1])
        f2 = kp[2] * e2 + kd[2] * (qdr[2] - qd[2])
        if self._integrating:
            ki = self.ki
            f0, f1, f2 = f0 + ki[0] * integ[0], f1 + ki[1] * integ[1], f2 + ki[2] * integ[2]
        fb[0], fb[1], fb[2] = f0, f1, f2
        cmd[0], cmd[1], cmd[2] = qddr[0] + f0, qddr[1] + f1, qddr[2] + f2
        self._run()
        v = self._fview
        if v[0] - v[0] != 0.0 or v[3] - v[3] != 0.0:  # NaN or inf: out of reach or singular
            self._ctrl._diagnose()
        if self._bounded and not self._feasible():
            self._saturate()
            return self.f
        self.saturated, self.scale = False, 1.0
        if self._integrating:
            dt = self.dt
            integ[0], integ[1], integ[2] = integ[0] + e0 * dt, integ[1] + e1 * dt, integ[2] + e2 * dt
        return self.f

    def _with_scale(self, a: float) -> bool:
        """Split with feedback scale ``a``; whether it met the bounds."""
        _, _, _, _, qddr, cmd, _, fb = self._views
        cmd[0], cmd[1], cmd[2] = qddr[0] + a * fb[0], qddr[1] + a * fb[1], qddr[2] + a * fb[2]
        self._run()
        return self._feasible()

    def _feasible(self) -> bool:
        if self._flag:
            return bool(self._aux[0] > 0.5)
        f, lo, hi = self._fview, self._lov, self._hiv
        return all(lo[i] <= f[i] <= hi[i] for i in (0, 1, 2, 3))

    def _saturate(self) -> None:
        """The feedback scaled down by bisection (feedforward first), forces clipped, no integration."""
        self.saturated = True
        if not self._with_scale(0.0):
            self.scale = 0.0
        else:
            lo, hi = 0.0, 1.0
            for _ in range(BISECTIONS):
                mid = 0.5 * (lo + hi)
                if self._with_scale(mid):
                    lo = mid
                else:
                    hi = mid
            self.scale = lo
            self._with_scale(lo)
        np.clip(self.f, self._lo, self._hi, out=self.f)
