"""The drives' limits along a path: :class:`DriveLimits` and the outer iteration :func:`drive_time_optimal`.

With the drive model of :mod:`rpm_casadi.drives` (``tm_i = F_i / (r_i eta_i) + Jm_i a_i + b_i w_i +
c_i sign(w_i)``, ``|tm_i| <= E_i(|w_i|)``) the forces the drives admit at one instant form a box
``F_i in rho_i [-E_i - m_i, E_i - m_i]`` (``rho = r eta``, ``m = Jm a + b w + c sign(w)``), and some
split of the forces exists exactly when tau lies in the zonotope of that box: the force zonotope
of :mod:`rpm_casadi.distribution.zonotope` with a moving centre. Along a path, with ``d' = J q'``
and ``d''`` the actuators' second path derivative, ``a_i = r_i (d'_i u + d''_i x)``,
``w_i = r_i d'_i sdot`` and ``sign(w_i) = sign(d'_i)`` while moving. Per facet normal n (12):

    n.a u + n.b x + n.c  <=  n.cZ + h,    cZ = -J^T (rho m),   h = sum_i |n.J_i| rho_i E_i

- the inertia term is linear in (u, x) and the Coulomb term constant: exact, as the force law;
- the viscous term ``b_i r_i d'_i sdot`` and the falling envelope ``E_i = min(P_i, lambda_i - mu_i
  sdot)`` (``lambda = P w_max / (w_max - w_corner)``, ``mu = P r |d'| / (w_max - w_corner)``) depend
  on ``sdot = sqrt(x)``. The min is taken apart into one row per choice of pieces (a sum of minima
  is the minimum of the sums: one row per choice for the actuators off the facet's plane, up to 4
  per facet); in each, the terms in sdot have one
  coefficient kappa. Where kappa > 0 (sdot costs torque) sdot is bounded by the tangent of
  ``sqrt`` at a reference ``x0``, ``sdot <= (sqrt(x0) + x / sqrt(x0)) / 2``, valid for every x and
  exact at x0; where kappa <= 0 (the viscous friction helps) the term is dropped (``sdot >= 0``).

So every row is an inner (conservative) approximation of the exact condition, exact at ``x = x0``
apart from the dropped helping friction. :func:`drive_time_optimal` iterates: solve with the
tangents at ``x0``, then again with ``x0`` the solution's ``sdot^2``. Each solution is feasible,
and from the second on each is at least as fast as the one before (the previous one satisfies
the new rows, which are exact on it, and the reachability solution is the largest feasible
profile); the iteration stops when the duration changes by less than ``rtol``. At the limit the
rows are exact on the profile, so the only loss against the true optimum is the dropped helping
viscous term (and that the limit is a fixed point of the linearisation, a local optimum of the
nonconvex exact problem). With ideal drives (``r = eta = 1``, ``Jm = b = c = 0``, no falling
envelope) the rows are the force zonotope of the box ``-P .. P``: today's law.

At the path ends (rest) the rows are also imposed without the Coulomb term (``sign(0) = 0``).
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..distribution.force_split import ForceSplit, SplitLike, as_split, check_reserve
from ..distribution.zonotope import facet_normals
from ..drives.model import Drives, _check_drives, box_at
from ..errors import InputError
from ..mechanism import Mechanism
from ..trajectories.paths import Path
from .constraints import Constraint, PathSamples, Rows, actuator_accelerations
from .dynamics import PathDynamics
from .solve import DEFAULT_GRID, TimeOptimalMotion, time_optimal

__all__ = ["DriveLimits", "DriveTimeOptimal", "UNBOUNDED_FORCE", "drive_time_optimal"]

LOG = logging.getLogger(__name__)

Array = NDArray[np.float64]

#: The force box [N, N m] standing for "no fmin/fmax" when the drives alone bound the motion.
UNBOUNDED_FORCE = 1e9
#: Floor of the tangent point, relative to the largest x0 (sqrt has no tangent at 0).
X0_FLOOR = 1e-6


def _normals(J: Array) -> tuple[Array, Array]:
    """Facet normals (N, 12, 3) of the zonotope of generators J_i (independent of the box's size) and
    ``g = n . J_i`` (N, 12, 4)."""
    nrm, _, _ = facet_normals(J, -np.ones(4), np.ones(4))
    nrm = np.concatenate([nrm, -nrm], axis=1)
    return nrm, np.einsum("nkj,nij->nki", nrm, J)


class DriveLimits(Constraint):
    """The drives' torque-speed envelope and speed limit along the path (see the module docstring).

    Parameters
    ----------
    drives : Drives
    x_ref : (s, x) pair of arrays, optional
        The reference profile ``sdot^2`` [1/s^2] at path positions s (interpolated at the
        gridpoints) where the terms in sdot are linearised; default: at each gridpoint the x at
        which the fastest actuator reaches its corner speed (capped at 1e6).
    """

    name = "drive"

    bounds_drives = True

    def __init__(self, drives: Drives, *, x_ref: tuple[ArrayLike, ArrayLike] | None = None) -> None:
        self.drives = _check_drives(drives)
        if x_ref is not None:
            s, x = (np.asarray(v, dtype=float).reshape(-1) for v in x_ref)
            if s.shape != x.shape or len(s) < 2 or not np.all(np.isfinite(x)) or np.any(x < 0):
                raise InputError("x_ref must be two arrays (s, x) of one length >= 2, x >= 0 finite")
            x_ref = (s, x)
        self.x_ref = x_ref

    def __repr__(self) -> str:
        return f"DriveLimits({self.drives!r}{', x_ref=...' if self.x_ref is not None else ''})"

    def reserved(self, reserve: float) -> DriveLimits:
        """The limits of the drives derated as :meth:`ForceSplit.reserved` derates them (every peak
        torque times ``1 - reserve``; the speed limits stay), with the same reference profile."""
        r = check_reserve(reserve)
        if r == 0.0:
            return self
        derated = ForceSplit(drives=self.drives).reserved(r).drives
        assert derated is not None
        out = DriveLimits(derated)
        out.x_ref = self.x_ref
        return out

    def _x0(self, s: Array, d1: Array) -> Array:
        dr = self.drives
        if self.x_ref is not None:
            x0 = np.interp(s, *self.x_ref)
        else:
            with np.errstate(divide="ignore"):
                x0 = np.min((dr.w_corner / np.maximum(dr.r * np.abs(d1), 1e-300)) ** 2, axis=1)
            x0 = np.minimum(x0, 1e6)
        return np.maximum(x0, X0_FLOOR * max(float(x0.max()), 1e-12))

    def rows(self, dyn: PathDynamics, mechanism: Mechanism) -> Rows:
        dr = self.drives
        J = np.asarray(dyn.J, dtype=float)
        d1 = np.einsum("nij,nj->ni", J, dyn.dq)
        d2 = actuator_accelerations(mechanism, dyn.q, qd=dyn.dq, qdd=dyn.ddq)
        nrm, g = _normals(J)
        rho = dr.load_scale
        ta = np.einsum("nkj,nj->nk", nrm, dyn.a)
        tb = np.einsum("nkj,nj->nk", nrm, dyn.b)
        tc = np.einsum("nkj,nj->nk", nrm, dyn.c)
        cu = ta + np.einsum("nki,ni->nk", g, rho * dr.Jm * dr.r * d1)
        cx = tb + np.einsum("nki,ni->nk", g, rho * dr.Jm * dr.r * d2)
        kv = np.einsum("nki,ni->nk", g, rho * dr.b * dr.r * d1)
        coul = np.einsum("nki,ni->nk", g, rho * dr.c * np.sign(d1))
        ag = np.abs(g) * rho
        falling = [i for i in range(4) if dr.w_corner[i] < dr.w_max[i]]
        span = np.where(dr.w_max > dr.w_corner, dr.w_max - dr.w_corner, 1.0)
        lam = dr.peak * dr.w_max / span
        mu = dr.peak * dr.r * np.abs(d1) / span  # (N, 4)
        sig0 = np.sqrt(self._x0(dyn.s, d1))[:, None]
        A, B, C = [], [], []
        # An actuator whose generator lies in facet k's plane at every gridpoint (|n_k . J_i| = 0: the pair
        # spanning the facet) adds nothing to its rows: choices that differ only in it repeat a row.
        scale = np.abs(g).max(axis=(0, 2))
        for k in range(g.shape[1]):
            live = [i for i in falling if np.abs(g[:, k, i]).max() > 1e-12 * scale[k]]
            for n_lin in range(len(live) + 1):
                for S in itertools.combinations(live, n_lin):
                    on = np.zeros(4, dtype=bool)
                    on[list(S)] = True
                    kappa = kv[:, k] + np.einsum("ni,ni->n", ag[:, k, on], mu[:, on])
                    rhs = -tc[:, k] - coul[:, k] + ag[:, k, ~on] @ dr.peak[~on] + ag[:, k, on] @ lam[on]
                    kp = np.maximum(kappa, 0.0)
                    A.append(cu[:, k:k + 1])
                    B.append((cx[:, k] + kp / (2 * sig0[:, 0]))[:, None])
                    C.append((rhs - kp * sig0[:, 0] / 2)[:, None])
        # At rest (the ends) the Coulomb friction is off: sign(0) = 0; elsewhere these rows are void.
        rest = np.zeros(len(dyn.s), dtype=bool)
        rest[[0, -1]] = True
        big = np.abs(np.concatenate(C, axis=1)).max() * 10 + 1.0
        A.append(np.where(rest[:, None], cu, 0.0))
        B.append(np.zeros_like(cu))
        C.append(np.where(rest[:, None], -tc + ag @ dr.peak, big))
        # The speed limit |r_i d'_i sdot| <= w_max_i.
        wr = (dr.r * d1) ** 2
        A.append(np.zeros_like(wr))
        B.append(wr)
        C.append(np.broadcast_to(dr.w_max**2, wr.shape).copy())
        return Rows(a=np.concatenate(A, axis=1), b=np.concatenate(B, axis=1), c=np.concatenate(C, axis=1))

    def excess(self, samples: PathSamples) -> float:
        """The largest facet excess of tau over the exact drive zonotope at each sample (relative to the
        zonotope's size), or of a motor speed over its maximum (relative to it)."""
        dr = self.drives
        mech = samples.mechanism
        st = mech.state(samples.q, samples.qd, samples.qdd, base=False)
        J = np.asarray(st.J, dtype=float)
        v = np.einsum("nij,nj->ni", J, samples.qd)
        acc = actuator_accelerations(mech, samples.q, qd=samples.qd, qdd=samples.qdd)
        # The torque limit at the speed clipped to w_max: a speed beyond it is the speed limit's excess
        # (measured below), not a torque excess of the whole envelope.
        w = dr.r * v
        lo, hi = box_at(dr, w, dr.r * acc, dr.envelope(np.clip(w, -dr.w_max, dr.w_max)))
        nrm, g = _normals(J)
        cz = np.einsum("nij,ni->nj", J, 0.5 * (lo + hi))
        h = 0.5 * np.einsum("nki,ni->nk", np.abs(g), hi - lo)
        gap = np.einsum("nkj,nj->nk", nrm, np.asarray(st.tau) - cz) - h
        size = np.maximum(h.max(axis=1, keepdims=True), 1e-300)
        force = float(np.max(gap / size)) if gap.size else 0.0
        speed = float(np.max((np.abs(w) - dr.w_max) / dr.w_max)) if v.size else 0.0
        return max(force, speed)


@dataclass(frozen=True)
class DriveTimeOptimal:
    """The result of :func:`drive_time_optimal`.

    motion : TimeOptimalMotion       the last (fastest) solution; every one is feasible
    durations : tuple of float [s]   the duration of each iteration's solution
    converged : bool                 the last change of duration was below ``rtol``
    """

    motion: TimeOptimalMotion
    durations: tuple[float, ...]
    converged: bool


def drive_time_optimal(path: Path, mech: Mechanism | str, drives: Drives, *, split: SplitLike = None,
                       constraints: Iterable[Constraint] = (), grid: int | ArrayLike = DEFAULT_GRID,
                       iterations: int = 12, rtol: float = 1e-4, progress: bool = False, reserve: float = 0.0,
                       sd_start: float = 0.0, sd_end: float = 0.0, **options: Any) -> DriveTimeOptimal:
    """The fastest motion along ``path`` (rest to rest by default) within the drives' limits (and the split's bounds).

    Parameters
    ----------
    path, mech : as :func:`~rpm_casadi.topp.time_optimal`
    drives : Drives
    split : ForceSplit or method name, optional
        Its fmin..fmax hold as well when finite; without bounds the drives alone bound the
        motion (a box of :data:`UNBOUNDED_FORCE` stands in for "unbounded"). Default ``exact``.
    constraints, grid, progress, options : passed to :func:`~rpm_casadi.topp.time_optimal`
    iterations : int       most solves of the outer iteration on the sdot profile
    rtol : float           stop when the duration changes by less than this fraction
    reserve : float
        Fraction in [0, 1) kept free for feedback, as in :func:`~rpm_casadi.topp.time_optimal`:
        the split's box shrinks about its centre and every drive's peak torque is derated to
        ``(1 - reserve) tm_peak`` (:meth:`DriveLimits.reserved`); the speed limits stay.
    sd_start, sd_end : float [1/s]
        The path speeds at the ends, as in :func:`~rpm_casadi.topp.time_optimal`. (The rows
        without Coulomb friction that hold at rest are imposed at the ends all the same: with a
        non-zero end speed they are only conservative.)
    """
    dr = _check_drives(drives)
    fs: ForceSplit = as_split("exact" if split is None else split)
    big = UNBOUNDED_FORCE
    fs = fs.replace(fmin=np.clip(fs.lower, -big, big), fmax=np.clip(fs.upper, -big, big))
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise InputError(f"iterations must be a positive integer, got {iterations!r}")
    if not (isinstance(rtol, (int, float)) and rtol > 0):
        raise InputError(f"rtol must be a positive number, got {rtol!r}")
    extra = tuple([constraints] if isinstance(constraints, Constraint) else constraints)
    limits = DriveLimits(dr)
    durations: list[float] = []
    motion = None
    converged = False
    for k in range(iterations):
        cand = time_optimal(path, mech, split=fs, constraints=(*extra, limits), grid=grid, progress=progress,
                            reserve=reserve, sd_start=sd_start, sd_end=sd_end, **options)
        if motion is None or cand.duration <= motion.duration:
            motion = cand
        durations.append(float(cand.duration))
        LOG.info("drive-aware time-optimal: iteration %d, duration %.9g s", k + 1, cand.duration)
        if k > 0 and abs(durations[-2] - durations[-1]) <= rtol * durations[-1]:
            converged = True
            break
        limits = DriveLimits(dr, x_ref=(cand.gridpoints, cand.x))
    assert motion is not None
    return DriveTimeOptimal(motion=motion, durations=tuple(durations), converged=converged)
