"""The simulated plant's dynamics: the model with its own parameters, optionally behind its drives.

Without drives the plant takes the commanded forces as they are: ``M qdd = J^T F - C qd - G``.
With drives (:class:`~rpm_casadi.drives.Drives`, the model of ``docs/drives.md``) the controller's
force command ``F_cmd`` becomes the motor torque command ``tm_cmd = F_cmd / (r eta)`` (what the
drive would need without friction and rotor inertia, which the controller's model lacks); the
motor delivers ``tm = clip(tm_cmd, -E(|w|), E(|w|))`` (the torque-speed envelope saturates it,
``w = r d'`` the motor speed) and the actuator receives what is left after the drive's own losses,

    F = r eta (tm - Jm r d'' - b w - c sign(w)),    d'' = J qdd + J' qd,

so the rotor inertia adds ``J^T diag(r eta Jm r) J`` to the mass matrix:
``(M + J^T D J) qdd = J^T r eta (tm - b w - c sign w) - J^T D J' qd - C qd - G``.
"""

from __future__ import annotations

import functools

import casadi as ca

from ..description.modes import get_mode
from ..description.parameters import Parameters
from ..drives.model import Drives
from ..model.dynamics import symbolic_model

__all__ = ["drive_plant_function"]


def _envelope(aw: ca.SX, drives: Drives, i: int) -> ca.SX:
    """The largest |tm_i| [N m] at motor speed |w| = aw (:meth:`Drives.envelope`, as an SX expression)."""
    peak, w_max, corner = float(drives.peak[i]), float(drives.w_max[i]), float(drives.w_corner[i])
    span = w_max - corner
    fall = peak * (w_max - aw) / span if span > 0 else ca.SX(peak)
    return ca.fmax(ca.if_else(aw <= corner, peak, ca.if_else(aw <= w_max, fall, 0.0)), 0.0)


@functools.lru_cache(maxsize=8)
def drive_plant_function(params: Parameters, mode: str, drives: Drives) -> ca.Function:
    """``(q (n,), qd (n,), tm_cmd (4,)) -> (qdd (n,), F (4,), tm (4,), w (4,))`` of the plant behind ``drives``.

    Units: q [rad, m], qd [rad/s, m/s], tm_cmd and tm [N m] (motor side), qdd [rad/s^2, m/s^2],
    F [N, N, N, N m] the forces the actuators receive, w [rad/s] the motor speeds.
    """
    s = symbolic_model(params, get_mode(mode).name)
    tm_cmd = ca.SX.sym("tm_cmd", 4)
    dd = ca.mtimes(s.J, s.qd)
    jdqd = ca.jtimes(dd, s.q, s.qd)
    rho = ca.DM(drives.load_scale)
    w = ca.DM(drives.r) * dd
    tm = ca.vertcat(*[ca.fmin(ca.fmax(tm_cmd[i], -_envelope(ca.fabs(w[i]), drives, i)),
                              _envelope(ca.fabs(w[i]), drives, i)) for i in range(4)])
    F0 = rho * (tm - ca.DM(drives.b) * w - ca.DM(drives.c) * ca.sign(w))
    D = ca.diag(rho * ca.DM(drives.Jm) * ca.DM(drives.r))
    lhs = s.M + ca.mtimes([s.J.T, D, s.J])
    rhs = ca.mtimes(s.J.T, F0 - ca.mtimes(D, jdqd)) - s.Cqd - s.G
    qdd = ca.solve(lhs, rhs)
    F = F0 - ca.mtimes(D, ca.mtimes(s.J, qdd) + jdqd)
    outs = [ca.densify(o) for o in ca.cse([qdd, F, tm, w])]
    return ca.Function("drive_plant", [s.q, s.qd, tm_cmd], outs, ["q", "qd", "tm_cmd"], ["qdd", "F", "tm", "w"])
