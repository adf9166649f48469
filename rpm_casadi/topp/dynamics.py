"""The dynamics along a path, affine in ``u = sddot`` and ``x = sdot^2``.

On a path q(s) with ``qd = q' sdot`` and ``qdd = q' sddot + q'' sdot^2``,

    tau = M qdd + C(q, qd) qd + G = a(s) u + b(s) x + c(s),
    a = M q',   b = M q'' + C(q, q') q',   c = G,

since ``C(q, qd) qd`` is quadratic in qd. The three come from one batched model call
over 3 (K + 1) samples: tau(q, 0, 0) = c, tau(q, 0, q') = a + c, tau(q, q', q'') = b + c.
:func:`point_dynamics` does the same at one path position through the mechanism's one-sample
calls (no batch machinery), falling back to :func:`path_dynamics` wherever those leave the
decision to the generic path.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.parameters import Parameters
from ..errors import InputError, WorkspaceError
from ..mechanism import Mechanism
from ..mechanism.resolve import MechanismLike
from ..mechanism.resolve import as_mechanism as resolve_mechanism
from ..trajectories.paths import Path

__all__ = ["PathDynamics", "path_dynamics", "path_mechanism", "point_dynamics"]


@dataclass(frozen=True)
class PathDynamics:
    """Path and dynamics at gridpoints s_k, k = 0..K.

    Attributes
    ----------
    s : array, shape (K + 1,)
    q, dq, ddq : array, shape (K + 1, n)     q(s), q'(s), q''(s) [rad, m]
    a, b, c : array, shape (K + 1, n)        tau = a u + b x + c [N m for angles, N for lengths]
    J : array, shape (K + 1, 4, n)           actuator Jacobian dd/dq
    eval_time : float [s]                    wall time of the path and model evaluation
    """

    s: NDArray
    q: NDArray
    dq: NDArray
    ddq: NDArray
    a: NDArray
    b: NDArray
    c: NDArray
    J: NDArray
    eval_time: float

    def __len__(self) -> int:
        return len(self.s)


def path_mechanism(mode_or_mechanism: MechanismLike, path: Path | None = None, *, params: Parameters | None = None,
                   compiled: bool | None = None) -> Mechanism:
    """A Mechanism from a mode name, a Mode or a Mechanism (see :func:`rpm_casadi.mechanism.as_mechanism`);
    checks that it has 3 DOF and the path's mode and size."""
    mech = resolve_mechanism(mode_or_mechanism, params=params, compiled=compiled)
    if mech.dof != 3:
        raise InputError(f"the time-optimal parametrisation needs a 3-DOF operation mode (1R2T or 2R1T), "
                         f"not {mech.mode.name}")
    if path is not None:
        if path.dof != mech.dof:
            raise InputError(f"the path has {path.dof} coordinates, mode {mech.mode.name} has {mech.dof}")
        if path.mode is not None and path.mode != mech.mode.name:
            raise InputError(f"the path is written in mode {path.mode}, the mechanism is in {mech.mode.name}")
    return mech


def path_dynamics(path: Path, mechanism: Mechanism, s: ArrayLike) -> PathDynamics:
    """Evaluate the path and the coefficients a, b, c and J at the gridpoints s (K + 1,)."""
    t0 = time.perf_counter()
    s = np.asarray(s, dtype=float)
    q, dq, ddq = path.derivatives(s)
    n = len(s)
    zero = np.zeros_like(q)
    Q = np.concatenate([q, q, q])
    try:
        st = mechanism.state(Q, np.concatenate([zero, zero, dq]), np.concatenate([zero, dq, ddq]), base=False)
    except WorkspaceError as exc:
        k = exc.index % n if exc.index is not None else 0
        raise exc.reworded(f"path position s = {s[k]:.6g}: {exc}", index=k) from exc
    tau = st.tau
    c = tau[:n]
    return PathDynamics(s=s, q=q, dq=dq, ddq=ddq, a=tau[n:2 * n] - c, b=tau[2 * n:] - c, c=c, J=st.J[:n],
                        eval_time=time.perf_counter() - t0)


def point_dynamics(path: Path, mechanism: Mechanism, s: float) -> PathDynamics:
    """:func:`path_dynamics` at the one path position ``s`` (fields of leading size 1).

    Through the mechanism's one-sample fast path (four one-sample model calls, a few microseconds
    each on the compiled core); where that path leaves the decision to the generic one (a pose out
    of reach or limits, a non-finite result, no fast path), :func:`path_dynamics` decides, with the
    same result or error. The two agree to rounding (the one-sample and the batched Functions are
    the same graph).
    """
    t0 = time.perf_counter()
    fast = getattr(mechanism, "_fast", None)
    if fast is not None:
        q, dq, ddq = (np.asarray(v, dtype=float).reshape(-1) for v in path.derivatives(float(s)))
        zero = np.zeros(len(q))
        c = fast.inverse_dynamics(q, zero, zero)
        ac = fast.inverse_dynamics(q, zero, dq) if c is not None else None
        bc = fast.inverse_dynamics(q, dq, ddq) if ac is not None else None
        J = fast.jacobian(q) if bc is not None else None
        if J is not None:
            assert c is not None and ac is not None and bc is not None
            return PathDynamics(s=np.array([float(s)]), q=q[None], dq=dq[None], ddq=ddq[None], a=(ac - c)[None],
                                b=(bc - c)[None], c=c[None], J=J[None], eval_time=time.perf_counter() - t0)
    return path_dynamics(path, mechanism, np.array([float(s)]))
