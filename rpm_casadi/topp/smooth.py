"""Smooth time-optimal motion: the TOPP law with bounded force rates and actuator jerks.

The bang-bang law of :func:`~rpm_casadi.topp.time_optimal` switches the forces between their
bounds in one grid interval; a real drive has a torque-rate (current-slew) limit and a jerk
limit. :func:`smooth_time_optimal` adds third-order bounds on top of every second-order
condition of ``time_optimal``:

- ``|dF_i/dt| <= force_rate_i`` [N/s for f1-f3, N m/s for f4], for a split F of the forces
  within the bounds that the motion carries (:meth:`SmoothTimeOptimalMotion.forces`);
- ``|d_i'''| <= jerk_i`` [m/s^3 for d1-d3, rad/s^3 for d4];
- zero acceleration at both ends (``sddot = 0``, so ``qdd = 0`` at rest).

**Method.** A nonlinear program over the gridpoints s_k (k = 0..K), solved by IPOPT through
CasADi: at each gridpoint the path speed ``v_k = sdot``, the path acceleration ``a_k = sddot``
and the null-space coordinate ``sigma_k`` of the split, on each interval its duration ``h_k``.
Between gridpoints the path jerk is constant, ``(a_{k+1} - a_k) / h_k``, so ``s(t)`` is a
C2 piecewise cubic in time and the two collocation equations

    v_{k+1} = v_k + h_k (a_k + a_{k+1}) / 2,    s_{k+1} - s_k = v_k h_k + h_k^2 (2 a_k + a_{k+1}) / 6

are exact. The objective is the duration ``sum h_k``. The second-order rows at each gridpoint
are those of ``time_optimal``, at ``(u, x) = (a_k, v_k^2)``: the dynamics along the path
(:func:`~rpm_casadi.topp.path_dynamics`, ``tau = a u + b x + c``) with the split written out,
``F_k = P_k tau_k + sigma_k n_k`` (P_k a right inverse of J_k^T, n_k its unit null vector) and
``fmin <= F_k <= fmax`` (the exact redundancy-aware condition: the zonotope of ``split``), and
every constraint object's rows ``a u + b x <= c`` (also at the middle of every interval in time,
with the rows of its ends averaged: a constant jerk lets sdot bulge between gridpoints, which a
speed bound would otherwise miss). The third-order conditions are finite
differences along the interval: ``|F_{k+1} - F_k| <= force_rate h_k``, and the actuator jerk
``d''' = d_s' j + 3 d_s'' sdot sddot + d_s''' sdot^3`` at both ends of every interval (``d_s'``,
``d_s''`` exact, ``d_s'''`` by differences of ``d_s''`` along s). The gridpoints are uniform in
the time of the TOPP-RA law (:func:`time_grid`), which, slowed by :data:`WARM_SCALE`, is the start.

**Drives.** With ``split.drives`` (docs/drives.md) the rows of the drive model join the
second-order ones at every gridpoint and interval middle: the motor torque of the split's own
forces, ``tm_i = F_i / (r_i eta_i) + Jm_i a_i + b_i w_i + c_i sign(w_i)`` (``w_i = r_i d'_i v``,
``a_i = r_i (d'_i u + d''_i v^2)``, ``sign(w_i) = sign(d'_i)`` while moving, and at the ends also
without the Coulomb term) within the envelope (the peak and the falling line, each side linear
in tm), and ``|w_i| <= w_max_i``; infinite fmin/fmax stand as a box of
:data:`~rpm_casadi.topp.drive_limits.UNBOUNDED_FORCE`, and the start is
:func:`~rpm_casadi.topp.drive_time_optimal`'s law. The verification computes tm and the
envelope with :func:`rpm_casadi.drives.drive_outputs` and :meth:`Drives.envelope`.

**Verification.** The result is resampled at :data:`VERIFY_RATE` (20 kHz): the forces
``F(t) = P(t) tau(t) + sigma(t) n(t)`` (sigma linear in time between gridpoints) within the
bounds, every constraint, the force rates and the actuator jerks by differences of the
samples. Where a bound is exceeded between gridpoints, the second-order bounds (force ranges
about their centres, the constraints' c) or the third-order bounds are tightened and the
problem solved again, as :func:`time_optimal` and ``optimize`` do.

**Optimality.** The program is non-convex (the duration is not convex in v); IPOPT finds a
local optimum of the discretised problem (a KKT point) started from the global optimum of the
second-order problem. Verified, it keeps every bound of that problem, so it is never faster
than the bang-bang law (to the latter's grid convergence); as the third-order bounds grow its
duration converges to the bang-bang one, up to about 1.8 / K of it with K intervals (the
acceleration ramps over one interval at each end and at each switch; docs/time_optimal.md).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..distribution.force_split import ForceSplit, SplitLike, as_split, check_reserve
from ..drives.model import Drives, drive_outputs
from ..errors import InputError, SolverError
from ..logs import progress_bar
from ..mechanism import Mechanism
from ..mechanism.drive_bounds import actuator_accelerations
from ..trajectories.laws import TimeLaw, _times
from ..trajectories.motion import Motion
from ..trajectories.paths import Path
from .constraints import Constraint, PathSamples, Rows
from .drive_limits import UNBOUNDED_FORCE, DriveLimits, drive_time_optimal
from .dynamics import PathDynamics, path_dynamics, path_mechanism
from .solve import (
    DEFAULT_GRID,
    TimeOptimalMotion,
    _check_options,
    _constraints,
    _finite_split,
    check_grid,
    time_optimal,
)

__all__ = ["DEFAULT_SMOOTH_GRID", "MAX_SMOOTH_GRID", "VERIFY_RATE", "JerkLaw", "SmoothBounds", "SmoothCheck",
           "SmoothTimeOptimalMotion", "right_inverse", "smooth_time_optimal", "time_grid"]

LOG = logging.getLogger(__name__)

#: Default number of gridpoints of the smooth law (coarser than TOPP-RA's: the program is an NLP).
DEFAULT_SMOOTH_GRID = 150
#: Most gridpoints accepted by :func:`smooth_time_optimal`.
MAX_SMOOTH_GRID = 2000
#: Sample rate of the verification [Hz].
VERIFY_RATE = 20_000.0
#: Excess over a bound (relative to it) the verification accepts.
SMOOTH_TOL = 1e-6
#: IPOPT's options (quiet; tight feasibility: the law is built from the solution as it is).
IPOPT_OPTIONS: dict[str, Any] = {"print_level": 0, "sb": "yes", "tol": 1e-9, "constr_viol_tol": 1e-10, "max_iter": 1000,
                 "mu_strategy": "adaptive"}
#: The TOPP-RA start is slowed by this factor (sdot scaled, strictly inside the bounds).
WARM_SCALE = 0.95


def _rates(value: ArrayLike | None, what: str, unit: str) -> NDArray | None:
    """None, or the bound as an array (4,) of positive numbers (inf leaves an actuator free)."""
    if value is None:
        return None
    try:
        v = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be one positive number or four ({unit}), got {value!r}") from None
    if v.size == 1:
        v = np.full(4, v[0])
    if v.shape != (4,) or np.any(np.isnan(v)) or np.any(v <= 0):
        raise InputError(f"{what} must be one positive number or four ({unit}), got {value!r}")
    return v


class JerkLaw(TimeLaw):
    """The law with constant path jerk between gridpoints: ``s(t)`` a C2 piecewise cubic in time.

    Parameters
    ----------
    gridpoints : array, shape (K + 1,)      s_k, increasing from 0 to 1
    sdot, sddot : array, shape (K + 1,)     sdot [1/s] and sddot [1/s^2] at the gridpoints
    h : array, shape (K,) [s]               duration of each interval, > 0

    On interval k, at ``tau = t - t_k``: ``sddot = a_k + j_k tau`` with
    ``j_k = (a_{k+1} - a_k) / h_k``, ``sdot = v_k + a_k tau + j_k tau^2 / 2``,
    ``s = s_k + v_k tau + a_k tau^2 / 2 + j_k tau^3 / 6`` (held within ``[s_k, s_{k+1}]``
    against rounding). Outside ``[0, T]`` it holds its ends.

    Attributes
    ----------
    gridpoints, sdot_grid, sddot_grid, h, times (K + 1,) [s], jerk_grid (K,) [1/s^3], duration [s]
    """

    def __init__(self, gridpoints: ArrayLike, *, sdot: ArrayLike, sddot: ArrayLike, h: ArrayLike) -> None:
        s = np.asarray(gridpoints, dtype=float).reshape(-1)
        v, a = (np.asarray(z, dtype=float).reshape(-1) for z in (sdot, sddot))
        hh = np.asarray(h, dtype=float).reshape(-1)
        if s.size < 2 or v.shape != s.shape or a.shape != s.shape or hh.size != s.size - 1:
            raise InputError("gridpoints, sdot and sddot need K + 1 values and h K")
        if not all(np.all(np.isfinite(z)) for z in (s, v, a, hh)) or np.any(hh <= 0) or np.any(np.diff(s) <= 0):
            raise InputError("a JerkLaw needs finite values, increasing gridpoints and positive interval durations")
        self.gridpoints, self.sdot_grid, self.sddot_grid, self.h = s, v, a, hh
        self.jerk_grid = np.diff(a) / hh
        self.times = np.concatenate([[0.0], np.cumsum(hh)])
        self.duration = float(self.times[-1])

    def __repr__(self) -> str:
        return f"JerkLaw({self.gridpoints.size} gridpoints, duration={self.duration:.6g} s)"

    def _at(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray, NDArray, bool]:
        tt, single = _times(t)
        T, ts = self.duration, self.times
        k = np.clip(np.searchsorted(ts, tt, side="right") - 1, 0, len(self.h) - 1)
        tau = np.clip(tt, 0.0, T) - ts[k]
        v, a, j = self.sdot_grid[k], self.sddot_grid[k], self.jerk_grid[k]
        s = self.gridpoints[k] + tau * (v + tau * (a / 2 + tau * j / 6))
        s = np.clip(s, self.gridpoints[k], self.gridpoints[k + 1])
        s = np.where(tt >= T, 1.0, np.where(tt <= 0, 0.0, s))
        sd = np.where((tt < 0) | (tt > T), np.where(tt > T, self.sdot_grid[-1], self.sdot_grid[0]),
                      v + tau * (a + tau * j / 2))
        inside = (tt >= 0) & (tt <= T)
        sdd = np.where(inside, np.where(tt == T, self.sddot_grid[-1], a + j * tau), 0.0)
        jerk = np.where(inside, j, 0.0)
        return s, sd, sdd, jerk, single

    def evaluate(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        s, sd, sdd, _, single = self._at(t)
        return (s[0], sd[0], sdd[0]) if single else (s, sd, sdd)

    def jerk(self, t: ArrayLike) -> NDArray:
        """d^3 s / dt^3 [1/s^3] at times t (that of the interval that starts there at a gridpoint)."""
        _, _, _, j, single = self._at(t)
        return j[0] if single else j


def right_inverse(J: NDArray) -> tuple[NDArray, NDArray]:
    """A right inverse P of J^T and the unit null vector n of J^T at N poses.

    J : array, shape (N, 4, 3). Returns P (N, 4, 3) (``J^T P = I``: ``F = P tau`` gives tau) and n
    (N, 4), the cofactor vector normalised (continuous in J: its sign does not flip along a path).
    """
    Jt = np.swapaxes(J, 1, 2)
    P = J @ np.linalg.inv(Jt @ J)
    rows = [np.delete(J, i, axis=1) for i in range(4)]
    n = np.stack([(-1) ** i * np.linalg.det(r) for i, r in enumerate(rows)], axis=1)
    return P, n / np.linalg.norm(n, axis=1, keepdims=True)


@dataclass(frozen=True)
class SmoothBounds:
    """The third-order bounds of a smooth law: None where not bounded.

    force_rate : array, shape (4,) or None   [N/s for f1-f3, N m/s for f4]
    jerk : array, shape (4,) or None         [m/s^3 for d1-d3, rad/s^3 for d4]
    """

    force_rate: NDArray | None
    jerk: NDArray | None


@dataclass(frozen=True)
class SmoothCheck:
    """The verification of a smooth law on its resampling at :data:`VERIFY_RATE`.

    Excesses relative to each bound (<= 0 where met); the largest values found.

    force, constraints, force_rate, jerk : float   excesses (0 where the bound is not set)
    max_force_rate : array, shape (4,)              largest |dF_i/dt| [N/s, N m/s for f4]
    max_jerk : array, shape (4,)                    largest |d_i'''| [m/s^3, rad/s^3 for d4]
    samples : int
    drive : float                                   with drives: the largest excess of a motor torque
                                                    over the envelope (relative to the peak torque) or
                                                    of a motor speed over w_max (relative to it); else 0
    max_torque : array, shape (4,) or None          with drives: largest |tm_i| [N m]
    """

    force: float
    constraints: float
    force_rate: float
    jerk: float
    max_force_rate: NDArray
    max_jerk: NDArray
    samples: int
    drive: float = 0.0
    max_torque: NDArray | None = None

    @property
    def second_order(self) -> float:
        return max(self.force, self.constraints, self.drive)

    @property
    def third_order(self) -> float:
        return max(self.force_rate, self.jerk)


class SmoothTimeOptimalMotion(Motion):
    """The fastest rest-to-rest motion along a path with bounded force rates and jerks.

    A :class:`~rpm_casadi.trajectories.Motion` (it satisfies
    :class:`~rpm_casadi.trajectories.MotionLike`) whose law is a :class:`JerkLaw`, plus its split
    of the forces and the solution's data.

    Attributes
    ----------
    mechanism : Mechanism
    split : ForceSplit                  its bounds are the force condition (with the reserve taken off;
                                        with drives, infinite fmin/fmax stand as +-UNBOUNDED_FORCE and
                                        ``split.drives`` are the drives with their peaks derated)
    constraints : tuple of Constraint
    bounds : SmoothBounds               the third-order bounds kept (those asked for, less the reserve)
    bang_bang : TimeOptimalMotion       the TOPP-RA law (the start; with drives, drive_time_optimal's law)
    gridpoints : array, shape (K + 1,)
    sdot_grid, sddot_grid : array, shape (K + 1,) [1/s, 1/s^2]
    times : array, shape (K + 1,) [s]   from t0
    sigma : array, shape (K + 1,) [N]   null-space coordinate of the split at the gridpoints
    shrink : float                      fraction the force ranges (and the constraints' c, the drives'
                                        envelopes and speed limits) were tightened by
    rate_shrink : float                 fraction the third-order bounds were tightened by
    check : SmoothCheck                 the verification at 20 kHz
    iterations : int                    NLP solves
    timings : dict [s]                  ``bang_bang``, ``nlp`` (all solves), ``verification``
    """

    def __init__(self, path: Path, law: JerkLaw, mech: Mechanism, *, t0: float, split: ForceSplit,
                 constraints: tuple[Constraint, ...], bounds: SmoothBounds, bang_bang: TimeOptimalMotion,
                 sigma: NDArray, shrink: float, rate_shrink: float, check: SmoothCheck, iterations: int,
                 timings: dict[str, float]) -> None:
        super().__init__(path, law, t0=t0, mode=mech.mode.name)
        self.law: JerkLaw = law
        self.mechanism, self.split, self.constraints, self.bounds = mech, split, constraints, bounds
        self.bang_bang, self.sigma = bang_bang, sigma
        self.shrink, self.rate_shrink, self.check = shrink, rate_shrink, check
        self.iterations, self.timings = iterations, timings

    @property
    def fmin(self) -> NDArray:
        return self.split.lower

    @property
    def fmax(self) -> NDArray:
        return self.split.upper

    @property
    def gridpoints(self) -> NDArray:
        return self.law.gridpoints

    @property
    def sdot_grid(self) -> NDArray:
        return self.law.sdot_grid

    @property
    def sddot_grid(self) -> NDArray:
        return self.law.sddot_grid

    @property
    def times(self) -> NDArray:
        return self.law.times

    def jerk(self, t: ArrayLike) -> NDArray:
        """Path jerk d^3 s / dt^3 [1/s^3] at times t [s]."""
        return self.law.jerk(np.asarray(t, dtype=float) - self.t0)

    def forces(self, t: ArrayLike) -> NDArray:
        """The motion's split of the forces at times t (N,): F (N, 4) [N, N, N, N m].

        ``F = P tau + sigma n`` with ``J^T F = tau`` exactly (tau the inverse dynamics of the
        motion at t), sigma linear in time between gridpoints: the split whose rate the
        bounds hold for.
        """
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        return _split_forces(self, tt)[0]


def _split_forces(m: SmoothTimeOptimalMotion, t: NDArray) -> tuple[NDArray, Any, NDArray, NDArray, NDArray]:
    """F (N, 4), the kinematic state, and q, qd, qdd of the motion at times t (N,)."""
    q, qd, qdd = m.evaluate(t)
    st = m.mechanism.state(q, qd, qdd, base=False)
    P, n = right_inverse(st.J)
    sigma = np.interp(t - m.t0, m.times, m.sigma)
    F = np.einsum("nij,nj->ni", P, st.tau) + sigma[:, None] * n
    return F, st, q, qd, qdd


def _relative(value: NDArray, bound: NDArray | None) -> tuple[float, NDArray]:
    """Largest (|value| - bound) / bound over the finite bounds, and the largest |value| per column."""
    peak = np.max(np.abs(value), axis=0) if value.size else np.zeros(value.shape[1])
    if bound is None:
        return 0.0, peak
    fin = np.isfinite(bound)
    if not fin.any():
        return 0.0, peak
    return float(np.max((peak[fin] - bound[fin]) / bound[fin])), peak


def _verify(m: SmoothTimeOptimalMotion) -> SmoothCheck:
    """Resample the motion at :data:`VERIFY_RATE` and measure every bound (see :class:`SmoothCheck`)."""
    n = max(int(math.ceil(m.duration * VERIFY_RATE)), 8) + 1
    t = m.t0 + np.linspace(0.0, m.duration, n)
    F, st, q, qd, qdd = _split_forces(m, t)
    lo, hi = m.split.lower, m.split.upper
    force = float(np.max(np.maximum(F - hi, lo - F) / (hi - lo)))
    s, sd, sdd = m.law.evaluate(t - m.t0)
    if m.constraints:
        _, dq, ddq = m.path.derivatives(s)
        smp = PathSamples(s=s, q=q, dq=dq, ddq=ddq, x=sd * sd, u=sdd, qd=qd, qdd=qdd, J=st.J, mechanism=m.mechanism)
        cons = max(c.excess(smp) for c in m.constraints)
    else:
        cons = 0.0
    rate, max_rate = _relative(np.gradient(F, t, axis=0), m.bounds.force_rate)
    acc = actuator_accelerations(m.mechanism, q, qd=qd, qdd=qdd)
    jerk, max_jerk = _relative(np.gradient(acc, t, axis=0), m.bounds.jerk)
    drive, max_tm = 0.0, None
    dr = m.split.drives
    if dr is not None:  # the drive model's own numpy functions, not the NLP's rows
        out = drive_outputs(dr, np.einsum("nij,nj->ni", st.J, qd), acc, F=F)
        E = dr.envelope(out.w)
        max_tm = np.max(np.abs(out.tm), axis=0)
        drive = float(max(np.max((np.abs(out.tm) - E) / dr.peak), np.max((np.abs(out.w) - dr.w_max) / dr.w_max)))
    return SmoothCheck(force=force, constraints=float(cons), force_rate=rate, jerk=jerk, max_force_rate=max_rate,
                       max_jerk=max_jerk, samples=n, drive=drive, max_torque=max_tm)


class _Program:
    """The NLP of one smooth law on one grid; :meth:`solve` at given tightenings."""

    def __init__(self, dyn: PathDynamics, mech: Mechanism, split: ForceSplit, general: list[Rows],
                 bounds: SmoothBounds) -> None:
        self.dyn, self.split, self.bounds = dyn, split, bounds
        s = dyn.s
        self.ds = np.diff(s)
        self.P, self.n = right_inverse(dyn.J)
        self.fa, self.fb, self.fc = (np.einsum("nij,nj->ni", self.P, v) for v in (dyn.a, dyn.b, dyn.c))
        self.general = general
        d1 = np.einsum("nij,nj->ni", dyn.J, dyn.dq)
        d2 = actuator_accelerations(mech, dyn.q, qd=dyn.dq, qdd=dyn.ddq)
        self.d = (d1, d2, np.gradient(d2, s, axis=0, edge_order=2))
        self.drives: Drives | None = split.drives
        rest = split.at_rest()  # the forces the drives admit at rest bound the box (for scales, the start)
        lo, hi = rest.lower, rest.upper
        #: centre and half-width of the forces' range (the box, within the drives' static forces)
        self.centre, self.half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        #: sigma fixed at gridpoints (the ends), by index: forces given at rest there.
        self.fixed: dict[int, float] = {}

    def fix_forces(self, k: int, f: ArrayLike, what: str) -> None:
        """Make the split at gridpoint k (an end, at rest) the forces f (4,) [N, N, N, N m].

        f must hold the mechanism at rest there (``J^T f`` the static load) within the bounds.
        """
        try:
            ff = np.asarray(f, dtype=float).reshape(4)
        except (TypeError, ValueError):
            raise InputError(f"{what} must be four forces [N, N, N, N m], got {f!r}") from None
        lo, hi = self.centre - self.half, self.centre + self.half  # with drives: within their forces at rest
        if not np.all(np.isfinite(ff)) or np.any(ff < lo - 1e-9 * (hi - lo)) or np.any(ff > hi + 1e-9 * (hi - lo)):
            raise InputError(f"{what} {ff.tolist()} must be finite and within the bounds {lo.tolist()} .. "
                             f"{hi.tolist()}")
        d = ff - self.fc[k]  # at rest tau = c: F = P c + sigma n
        sigma = float(d @ self.n[k])
        off = float(np.linalg.norm(d - sigma * self.n[k]))
        if off > 1e-6 * (1.0 + float(np.linalg.norm(ff))):
            raise InputError(f"{what} {ff.tolist()} does not hold the mechanism at rest at s = {self.dyn.s[k]:g}: "
                             f"J^T f differs from the static load (a force {off:.3g} out of the null space)")
        self.fixed[k] = sigma

    def _second_order(self, law: tuple[ca.SX, ca.SX, ca.SX, ca.SX], shrink: float, scale: tuple[float, float],
                      rows: _RowList) -> list[ca.SX]:
        """The split's forces F_i (N,) at the gridpoints; appends their box rows and every constraint's rows.

        ``law`` is (v, a, sigma, h). The constraints' rows hold at the gridpoints and at the middle
        (in time) of every interval, with the rows of its ends averaged: a constant jerk lets
        sdot bulge between gridpoints, and a bound on x alone (a speed) would be exceeded there.
        """
        v, a, g, h = law
        N = len(self.dyn.s)
        x = v * v
        lo, hi = self.split.lower, self.split.upper
        centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        F = []
        for i in range(4):
            Fi = (ca.DM(self.fa[:, i]) * a + ca.DM(self.fb[:, i]) * x + ca.DM(self.fc[:, i])
                  + ca.DM(self.n[:, i]) * g)
            F.append(Fi)
            box = np.full(N, 1.0 - shrink)
            box[list(self.fixed)] = 1.0  # given forces: within the bounds as they are
            rows.add((Fi - centre[i]) / half[i], -box, box)
        as_, vs = scale
        v_mid = v[:-1] + h * (3 * a[:-1] + a[1:]) / 8
        at = ((a, x, slice(None)), ((a[:-1] + a[1:]) / 2, v_mid * v_mid, None))
        for r in self.general:
            for j in range(r.a.shape[1]):
                for uu, xx, where in at:
                    ra, rb, rc = ((z[:, j] if where is not None else (z[:-1, j] + z[1:, j]) / 2)
                                  for z in (r.a, r.b, r.c))
                    sc = np.abs(rc) + np.abs(ra) * as_ + np.abs(rb) * vs * vs + 1e-300
                    rows.add((ca.DM(ra) * uu + ca.DM(rb) * xx) / ca.DM(sc), np.full(len(sc), -np.inf),
                             (1.0 - shrink) * rc / sc)
        return F

    def _drive_rows(self, law: tuple[ca.SX, ca.SX, ca.SX, ca.SX], shrink: float, rows: _RowList) -> None:
        """Appends the drives' rows (docs/drives.md) at the gridpoints and the middle of every interval.

        ``tm_i = F_i / (r_i eta_i) + Jm_i a_i + b_i w_i + c_i sign(w_i)`` with ``w_i = r_i d'_i v``,
        ``a_i = r_i (d'_i u + d''_i v^2)`` and ``sign(w_i) = sign(d'_i)`` while moving;
        ``|tm_i| <= E_i(|w_i|) - shrink peak_i`` as the rows ``|tm_i| <= (1 - shrink) peak_i`` and, above
        a corner speed below w_max, ``|tm_i| + slope_i |w_i| <= lambda_i - shrink peak_i`` (the falling
        line; a margin of the peak, not a fraction of E, which vanishes at w_max); ``|w_i| <= (1 - shrink)
        w_max_i``. At the ends (at rest) also without the Coulomb term (sign(0) = 0). In the middle of
        an interval (in time) the coefficients of its ends are averaged, as for the constraints' rows.
        """
        dr = self.drives
        assert dr is not None
        v, a, g, h = law
        d1, d2, _ = self.d
        N = len(self.dyn.s)
        keep = 1.0 - shrink
        v_mid = v[:-1] + h * (3 * a[:-1] + a[1:]) / 8

        def avg(z: Any) -> Any:
            return 0.5 * (z[:-1] + z[1:])

        coef = (self.fa, self.fb, self.fc, self.n, d1, d2)
        # The gridpoints, the middles, and the ends again at rest (without Coulomb).
        at: list[tuple[tuple[NDArray, ...], Any, Any, Any, NDArray]] = [
            (coef, a, v, g, np.ones(N)),
            (tuple(avg(z) for z in coef), avg(a), v_mid, avg(g), np.ones(N - 1)),
            (tuple(z[[0, -1]] for z in coef), a[[0, N - 1]], v[[0, N - 1]], g[[0, N - 1]], np.zeros(2))]
        span = dr.w_max - dr.w_corner
        for i in range(4):
            rho, r = float(dr.load_scale[i]), float(dr.r[i])
            pk, wm = float(dr.peak[i]), float(dr.w_max[i])
            for (fa, fb, fc, nn, e1, e2), u, sd, gg, coul in at:
                w = ca.DM(r * e1[:, i]) * sd
                tm = ((ca.DM(fa[:, i]) * u + ca.DM(fb[:, i]) * sd * sd + ca.DM(fc[:, i]) + ca.DM(nn[:, i]) * gg) / rho
                      + ca.DM(dr.Jm[i] * r * e1[:, i]) * u + ca.DM(dr.Jm[i] * r * e2[:, i]) * sd * sd
                      + dr.b[i] * w + ca.DM(dr.c[i] * np.sign(e1[:, i]) * coul))
                m = tm.shape[0]
                rows.add(tm / pk, np.full(m, -keep), np.full(m, keep))
                aw = ca.DM(r * np.abs(e1[:, i])) * sd  # |w_i| (v >= 0)
                if span[i] > 0:
                    slope, lam = pk / span[i], pk * wm / span[i]
                    for sign in (1.0, -1.0):
                        rows.upper((sign * tm + slope * aw - lam + shrink * pk) / pk, m)
                rows.upper(aw / wm - keep, m)

    def _third_order(self, F: list[ca.SX], v: ca.SX, a: ca.SX, h: ca.SX, rate_shrink: float, hs: float,
                     rows: _RowList) -> None:
        """Appends the force-rate rows of every interval and the jerk rows at both its ends."""
        N, K = len(self.dyn.s), len(self.ds)
        R = self.bounds.force_rate if self.bounds.force_rate is not None else np.full(4, np.inf)
        Jm = self.bounds.jerk if self.bounds.jerk is not None else np.full(4, np.inf)
        for i in np.flatnonzero(np.isfinite(R)):
            dF = F[i][1:] - F[i][:-1]
            for sign in (1.0, -1.0):
                rows.upper((sign * dF - (1.0 - rate_shrink) * R[i] * h) / (R[i] * hs), K)
        d1, d2, d3 = self.d
        for i in np.flatnonzero(np.isfinite(Jm)):
            da = a[1:] - a[:-1]
            for e in (slice(0, K), slice(1, N)):  # both ends of every interval
                jerk_h = ca.DM(d1[e, i]) * da + h * (3 * ca.DM(d2[e, i]) * v[e] * a[e] + ca.DM(d3[e, i]) * v[e] ** 3)
                for sign in (1.0, -1.0):
                    rows.upper((sign * jerk_h - (1.0 - rate_shrink) * Jm[i] * h) / (Jm[i] * hs), K)

    def solve(self, start: tuple[NDArray, NDArray, NDArray, NDArray], shrink: float, rate_shrink: float,
              ) -> tuple[NDArray, NDArray, NDArray, NDArray, str]:
        """(v, a, sigma, h) and IPOPT's status, from the start (v, a, sigma, h)."""
        v0, a0, g0, h0 = start
        N, K = len(self.dyn.s), len(self.ds)
        vs = max(float(v0.max()), 1e-12)
        as_ = max(float(np.abs(a0).max()), vs * vs)
        hs = float(h0.mean())
        gs = float(self.half.max())
        zv, za, zg, zh = (ca.SX.sym(nm, m) for nm, m in (("v", N), ("a", N), ("g", N), ("h", K)))
        v, a, g, h = vs * zv, as_ * za, gs * zg, hs * zh
        rows = _RowList()
        ds = ca.DM(self.ds)
        # Collocation: exact for a constant jerk on each interval.
        rows.add((v[1:] - v[:-1] - h * (a[:-1] + a[1:]) / 2) / vs, np.zeros(K), np.zeros(K))
        rows.add((v[:-1] * h + h * h * (2 * a[:-1] + a[1:]) / 6 - ds) / ds, np.zeros(K), np.zeros(K))
        F = self._second_order((v, a, g, h), shrink, (as_, vs), rows)
        if self.drives is not None:
            self._drive_rows((v, a, g, h), shrink, rows)
        self._third_order(F, v, a, h, rate_shrink, hs, rows)
        lbz = np.concatenate([np.zeros(N), np.full(2 * N, -np.inf), np.full(K, 1e-6)])
        ubz = np.full(3 * N + K, np.inf)
        for idx in (0, N - 1, N, 2 * N - 1):  # at rest at both ends, zero acceleration
            lbz[idx] = ubz[idx] = 0.0
        g0 = g0.copy()
        for k, sigma in self.fixed.items():
            lbz[2 * N + k] = ubz[2 * N + k] = sigma / gs
            g0[k] = sigma
        solver = ca.nlpsol("smooth_topp", "ipopt",
                           {"x": ca.vertcat(zv, za, zg, zh), "f": ca.sum1(zh) / K, "g": ca.vertcat(*rows.g)},
                           {"print_time": False, "ipopt": dict(IPOPT_OPTIONS)})
        sol = solver(x0=np.concatenate([v0 / vs, a0 / as_, g0 / gs, h0 / hs]), lbx=lbz, ubx=ubz,
                     lbg=np.concatenate(rows.lo), ubg=np.concatenate(rows.hi))
        zz = np.asarray(sol["x"], dtype=float).reshape(-1)
        v_, a_, g_, h_ = zz[:N] * vs, zz[N:2 * N] * as_, zz[2 * N:3 * N] * gs, zz[3 * N:] * hs
        return np.maximum(v_, 0.0), a_, g_, h_, str(solver.stats()["return_status"])


class _RowList:
    """Constraint rows of the NLP with their bounds, collected in order."""

    def __init__(self) -> None:
        self.g: list[ca.SX] = []
        self.lo: list[NDArray] = []
        self.hi: list[NDArray] = []

    def add(self, expr: ca.SX, lo: NDArray, hi: NDArray) -> None:
        self.g.append(expr)
        self.lo.append(np.asarray(lo, dtype=float))
        self.hi.append(np.asarray(hi, dtype=float))

    def upper(self, expr: ca.SX, n: int) -> None:
        """``expr <= 0``, n rows."""
        self.add(expr, np.full(n, -np.inf), np.zeros(n))


def time_grid(bb: TimeOptimalMotion, n: int) -> NDArray:
    """n gridpoints uniform in the time of the law ``bb``: dense where the motion is slow (at the ends).

    A grid uniform in s leaves the first and last intervals so long that the jerk-limited start
    from rest (``s ~ t^3`` instead of ``t^2``) costs time of the order of sqrt(1 / K).
    """
    s = np.asarray(bb.s(bb.t0 + np.linspace(0.0, bb.duration, n)), dtype=float)
    s[0], s[-1] = 0.0, 1.0
    if np.any(np.diff(s) <= 0):  # a standstill inside the path: fall back to points between
        s = np.maximum.accumulate(s)
        s = 0.5 * (s + np.linspace(0.0, 1.0, n))
    return s


def _start(bb: TimeOptimalMotion, dyn: PathDynamics, P: NDArray, n: NDArray, centre: NDArray,
           ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """The TOPP-RA law slowed by :data:`WARM_SCALE` as (v, a, sigma, h) at the gridpoints of ``dyn``;
    sigma gives the split nearest ``centre`` (4,) [N, N, N, N m]."""
    lam = WARM_SCALE
    s = dyn.s
    x, u = bb.law.at_s(s)
    v = lam * np.sqrt(np.maximum(x, 0.0))
    v[0] = v[-1] = 0.0
    a = lam * lam * np.asarray(u, dtype=float)
    a[0] = a[-1] = 0.0
    ds = np.diff(s)
    h = 2 * ds / np.maximum(v[:-1] + v[1:], 1e-9 * max(float(v.max()), 1e-12))
    tau = dyn.a * a[:, None] + dyn.b * (v * v)[:, None] + dyn.c
    F0 = np.einsum("nij,nj->ni", P, tau)
    sigma = np.einsum("ni,ni->n", centre[None, :] - F0, n)  # the split nearest the bounds' centre
    return v, a, sigma, h


def smooth_time_optimal(path: Path, mech: Mechanism | str, *, split: SplitLike,
                        constraints: Iterable[Constraint] = (), force_rate: ArrayLike | None = None,
                        jerk: ArrayLike | None = None, grid: int | ArrayLike = DEFAULT_SMOOTH_GRID,
                        bang_bang_grid: int = DEFAULT_GRID, progress: bool = False, max_iterations: int = 6,
                        end_forces: tuple[ArrayLike | None, ArrayLike | None] = (None, None), reserve: float = 0.0,
                        t0: float = 0.0, params: Any = None, compiled: bool | None = None) -> SmoothTimeOptimalMotion:
    """The fastest rest-to-rest motion along ``path`` with bounded force rates and actuator jerks.

    Every condition of :func:`time_optimal` (some split F within the bounds of ``split``, every
    constraint object) plus ``|dF_i/dt| <= force_rate_i`` for the motion's own split of the
    forces, ``|d_i'''| <= jerk_i``, and ``sddot = 0`` at both ends. The method (an IPOPT
    program over the gridpoints, started from TOPP-RA) and its optimality are in the module
    docstring of :mod:`rpm_casadi.topp.smooth`.

    Parameters
    ----------
    path, mech, constraints, t0, params, compiled :
        As for :func:`time_optimal`.
    split : ForceSplit or method name
        As for :func:`time_optimal`; with ``drives=`` the motor torques of the motion's split stay
        within the drives' torque-speed envelopes and the motor speeds within their maxima (see
        the module docstring); fmin/fmax may then be infinite, and the start is
        :func:`~rpm_casadi.topp.drive_time_optimal`'s law (``.bang_bang``).
    force_rate : float or array, shape (4,), optional
        Bounds on ``|dF_i/dt|`` [N/s for f1-f3, N m/s for f4]; positive, inf leaves one free.
    jerk : float or array, shape (4,), optional
        Bounds on the actuators' third derivatives ``|d_i'''|`` [m/s^3 for d1-d3, rad/s^3 for d4].
    grid : int or array
        Gridpoints (default :data:`DEFAULT_SMOOTH_GRID`, 3 to :data:`MAX_SMOOTH_GRID`), or the points.
    progress : bool
        Draw a progress bar of the solves (on a terminal only).
    max_iterations : int
        Most NLP solves (each further one with the bounds tightened after the verification).
    end_forces : (f_start, f_end), each None or array, shape (4,) [N, N, N, N m]
        The split of the static load at rest at the start and at the end (default free): e.g.
        the zero-reaction split at the switch configuration, which holds the mechanism in both
        modes, so that the forces run on without a step from one phase into the next. Each must
        be within the bounds and give ``J^T f`` = the static load there (else InputError).
    reserve : float
        Fraction in [0, 1) of every bound kept free for feedback (:meth:`ForceSplit.reserved`:
        the force box shrinks about its centre, the drives' peak torques are derated by as much);
        the force-rate and jerk bounds are scaled by ``1 - reserve`` as well.

    Returns
    -------
    SmoothTimeOptimalMotion
        ``.duration``, ``.forces(t)``, ``.check`` (the 20 kHz verification), ``.bang_bang``.

    Raises
    ------
    InfeasibleError
        As :func:`time_optimal` (the second-order problem has no motion).
    SolverError
        IPOPT finds no solution, or the bounds are still exceeded between gridpoints after
        ``max_iterations`` solves (more gridpoints help).
    InputError
        Bad bounds or grid, as :func:`time_optimal`.
    """
    _check_options(path, "interpolation", 8, max_iterations, 1e12)
    fs = _smooth_split(split).reserved(reserve)
    cons = _constraints(constraints)
    keep = 1.0 - check_reserve(reserve)
    rate, jrk = (_rates(force_rate, "force_rate", "N/s for f1-f3, N m/s for f4"),
                 _rates(jerk, "jerk", "m/s^3 for d1-d3, rad/s^3 for d4"))
    bounds = SmoothBounds(None if rate is None else keep * rate, None if jrk is None else keep * jrk)
    if not (isinstance(end_forces, tuple) and len(end_forces) == 2):
        raise InputError(f"end_forces must be a pair (f_start, f_end), each None or four forces, got {end_forces!r}")
    _check_smooth_grid(grid)
    mech = path_mechanism(mech, path, params=params, compiled=compiled)
    tb = time.perf_counter()
    if fs.drives is None:
        bb = time_optimal(path, mech, split=fs, constraints=cons, grid=bang_bang_grid, t0=t0)
    else:  # the bang-bang law within the drives' limits (fs is reserved already)
        bb = drive_time_optimal(path, mech, fs.drives, split=fs, constraints=cons, grid=bang_bang_grid,
                                t0=t0).motion
    t_bb = time.perf_counter() - tb
    s = time_grid(bb, int(grid)) if isinstance(grid, (int, np.integer)) else _check_smooth_grid(check_grid(grid))
    dyn = path_dynamics(path, mech, s)
    prog = _Program(dyn, mech, fs, [c.rows(dyn, mech) for c in cons], bounds)
    for k, f, what in ((0, end_forces[0], "the start forces"), (len(s) - 1, end_forces[1], "the end forces")):
        if f is not None:
            prog.fix_forces(k, f, what)

    def build(sol: tuple[NDArray, NDArray, NDArray, NDArray], shrink: tuple[float, float],
              iterations: int) -> SmoothTimeOptimalMotion:
        v, a, sigma, h = sol
        return SmoothTimeOptimalMotion(
            path, JerkLaw(s, sdot=v, sddot=a, h=h), mech, t0=t0, split=fs, constraints=cons, bounds=bounds,
            bang_bang=bb, sigma=sigma, shrink=shrink[0], rate_shrink=shrink[1], check=_empty_check(),
            iterations=iterations, timings={"bang_bang": t_bb})

    with progress_bar(max_iterations, desc="smooth time-optimal", progress=progress, unit="solve") as bar:
        return _solve_verified(prog, _start(bb, dyn, prog.P, prog.n, prog.centre), build, max_iterations, bar)


def _smooth_split(split: SplitLike) -> ForceSplit:
    """The split checked as :func:`time_optimal` checks it; with drives, infinite fmin/fmax stand as
    +-:data:`~rpm_casadi.topp.drive_limits.UNBOUNDED_FORCE` (the drives bound the motion)."""
    fs = as_split(split)
    drives = fs.drives
    if drives is None:
        return _finite_split(fs)
    big = UNBOUNDED_FORCE
    fs = fs.replace(fmin=np.clip(fs.lower, -big, big), fmax=np.clip(fs.upper, -big, big))
    return _finite_split(fs, (DriveLimits(drives),))  # the drives are bounded here


def _check_smooth_grid(grid: Any) -> Any:
    """InputError for more than :data:`MAX_SMOOTH_GRID` gridpoints (a count, checked before any work, or points)."""
    if isinstance(grid, (int, np.integer)) and not isinstance(grid, bool):
        check_grid(grid)
        n = int(grid)
    else:
        n = len(np.atleast_1d(grid))
    if n > MAX_SMOOTH_GRID:
        raise InputError(f"the smooth law takes at most {MAX_SMOOTH_GRID} gridpoints (an NLP over them), got {n}")
    return grid


def _solve_verified(prog: _Program, start: tuple[NDArray, NDArray, NDArray, NDArray],
                    build: Callable[..., SmoothTimeOptimalMotion], max_iterations: int,
                    bar: Any) -> SmoothTimeOptimalMotion:
    """Solve, verify at 20 kHz, tighten what is exceeded and solve again (see the module docstring)."""
    shrink = rate_shrink = 0.0
    t_nlp = t_ver = 0.0
    iterations = 0
    while True:
        iterations += 1
        t1 = time.perf_counter()
        *sol, status = prog.solve(start, shrink, rate_shrink)
        t2 = time.perf_counter()
        t_nlp += t2 - t1
        if status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            raise SolverError(f"the smooth time-optimal program found no solution (IPOPT: {status}) after "
                              f"{iterations} solves; loosen the force-rate or jerk bounds or change the grid")
        motion = build(tuple(sol), (shrink, rate_shrink), iterations)
        motion.check = check = _verify(motion)
        t_ver += time.perf_counter() - t2
        bar.update(1)
        second, third = check.second_order, check.third_order
        if second <= SMOOTH_TOL and third <= SMOOTH_TOL:
            motion.timings.update(nlp=t_nlp, verification=t_ver)
            return motion
        if iterations >= max_iterations:
            raise SolverError(f"the smooth law still exceeds its bounds between gridpoints after {iterations} "
                              f"solves (second order by {second:.3g}, third order by {third:.3g} of the bound); "
                              "use more gridpoints (grid=)")
        if second > SMOOTH_TOL:
            shrink = min(shrink + 2.0 * second + 1e-9, 0.5)
        if third > SMOOTH_TOL:
            rate_shrink = min(1.0 - (1.0 - rate_shrink) / (1.0 + 1.2 * third) + 1e-9, 0.9)
        LOG.info("smooth time-optimal: bounds exceeded between gridpoints (second order %.3g, third order %.3g);"
                 " solving again tightened by %.3g and %.3g", second, third, shrink, rate_shrink)
        start = (sol[0], sol[1], sol[2], sol[3])


def _empty_check() -> SmoothCheck:
    z = np.zeros(4)
    return SmoothCheck(force=0.0, constraints=0.0, force_rate=0.0, jerk=0.0, max_force_rate=z, max_jerk=z, samples=0)
