"""Forward kinematics: actuator values d -> pose q of a mode, by Gauss-Newton on the CasADi graph.

The residual ``r(q) = d(q) - d`` (the angle entry wrapped to (-pi, pi]) and its
Jacobian ``dr/dq = J`` come from the same SX graph as :meth:`Mechanism.ik`. In the
3-DOF modes there are four equations for three unknowns (the actuation is
redundant), so each step is the least-squares (Gauss-Newton) step
``dq = -pinv(J) r``; for actuator values that some pose of the mode produces the
residual at the solution is zero and the iteration converges quadratically, like
Newton's method. A step is halved until it stays inside every limb's reach and
lowers ``|r|`` (or raises it by no more than rounding), so the iterate never leaves the "+" assembly mode of Eq. (6)
(the IK graph only has that branch: every square root stays real).

All N samples iterate together (one batched CasADi evaluation per iteration,
numpy for the 4x3 least-squares steps); a sample stops when its step is below
``step_tol``. A square CasADi ``rootfinder`` does not apply to the redundant
4-equation system, and the vectorised loop lets every sample report its own
failure.

After convergence each sample is checked:

- ``|r|`` below ``tol``, else ``d`` is no pose of the mode (:class:`InputError`:
  e.g. four actuator values that break the mode's constraint), or out of reach
  (:class:`WorkspaceError` when the iterate ends on a limb's reach boundary);
- every square root of Eq. (6) stays clearly real: on a limb's reach boundary the
  two assembly modes meet and the pose is ambiguous (:class:`WorkspaceError`);
- the pose is of the paper's assembly: platform above the base (``z > 0``) and
  not flipped (``|theta|, |phi| < pi/2``); otherwise :class:`ConvergenceError`
  (Newton went to another solution of the same ``d``: give a closer guess);
- ``J`` has full column rank (:class:`SingularityError` otherwise).
"""

from __future__ import annotations

import functools
from typing import Protocol

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.modes import Mode, get_mode
from ..description.parameters import Parameters
from ..description.workspace import check_limits
from ..errors import ConvergenceError, InputError, SingularityError, WorkspaceError
from .batch import as_batch, evaluate
from .dynamics import model_functions, symbolic_model

__all__ = ["DEFAULT_FK_TOL", "DEFAULT_FK_ITER", "MIN_PROJECTION", "forward_kinematics", "fk_guess_function",
           "fk_reach_ok", "fk_residual_function", "fk_start_function", "wrapped_residual"]

#: Largest accepted residual |d(q) - d| at the solution [m or rad].
DEFAULT_FK_TOL = 1e-9
#: Default largest number of Gauss-Newton iterations.
DEFAULT_FK_ITER = 50
#: The iteration stops when the step max |dq| is below this [m or rad].
STEP_TOL = 1e-12
#: Shortest projection of link 3 on the x-z plane [m] at which a pose counts as within reach (d4 is undefined at 0);
#: the iteration's reach test and the fast path's screens use it.
MIN_PROJECTION = 1e-12
#: Relative rounding of |d(q) - d| a step may raise it by and still count as not uphill.
ROUNDING = 16 * float(np.finfo(float).eps)
#: Condition number of J above which the solution counts as singular.
COND_MAX = 1e10
#: Slider-axis component sqrt(radicand) of a link below which the assembly mode is ambiguous [m].
BRANCH_TOL = 1e-9
#: The switch configuration (theta = phi = x = 0, z = 230 mm), fallback start of the iteration.
SWITCH_Z = 0.23


class _HasModel(Protocol):
    mode: Mode
    params: Parameters


def wrapped_residual(d_q: ca.SX, d: ca.SX) -> ca.SX:
    """``d(q) - d`` (4,) [m, m, m, rad] of the actuator values ``d_q`` of a pose and the measured ``d``, with the
    angle d4's difference wrapped to (-pi, pi] (d is 2 pi periodic in it)."""
    e = d_q - d
    return ca.vertcat(e[0], e[1], e[2], ca.atan2(ca.sin(e[3]), ca.cos(e[3])))


@functools.lru_cache(maxsize=32)
def fk_residual_function(params: Parameters, mode: str) -> ca.Function:
    """``(q (n,), d (4,)) -> (r (4,), J (4, n), radicands (3,), reach (3,))``, cached per (params, mode).

    ``r = d(q) - d`` with ``r[3]`` wrapped to (-pi, pi]; ``J = dd/dq``.
    """
    s = symbolic_model(params, get_mode(mode).name)
    d = ca.SX.sym("d", 4)
    outs = [ca.densify(o) for o in ca.cse([wrapped_residual(s.d, d), s.J, s.radicands, s.reach])]
    return ca.Function("fk_residual", [s.q, d], outs, ["q", "d"], ["r", "J", "radicands", "reach"])


def _switch(mode: Mode, n: int) -> NDArray:
    q = np.zeros((n, mode.dof))
    q[:, mode.coordinates.index("z")] = SWITCH_Z
    return q


def fk_reach_ok(r: ca.SX, rad: ca.SX, projection: ca.SX) -> ca.SX:
    """The iteration's reach test in SX at a pose: 1 where every radicand ``rad`` of Eq. (6) is positive,
    link 3's projection on the x-z plane is above :data:`MIN_PROJECTION` and the residual ``r`` is finite, else 0."""
    ok = (projection > MIN_PROJECTION) * (ca.fabs(ca.sum1(r)) < np.inf)
    for i in range(rad.numel()):
        ok = ok * (rad[i] > 0)
    return ok


@functools.lru_cache(maxsize=32)
def fk_guess_function(params: Parameters, mode: str) -> ca.Function:
    """``d (4,) -> guess (n,) [rad, m]``: a closed-form starting pose, an SX Function cached per (params, mode).

    1R2T: link 3 spans ``(x, z)`` with ``x^2 + z^2 = L^2 - (d3 - a)^2`` at angle d4,
    theta from ``d1 - d2`` linearised in theta. 2R1T: ``theta = d4``, z from d3 with
    phi = 0. Where that fails (or for 4DOF) the switch configuration.
    """
    m = get_mode(mode)
    d = ca.SX.sym("d", 4)
    switch = ca.DM(_switch(m, 1)[0])
    a, L = params.a, params.L
    rho = ca.sqrt(L * L - (d[2] - a) ** 2)
    if m.name == "1R2T":
        x, z = rho * ca.sin(d[3]), rho * ca.cos(d[3])
        s = -(d[0] - d[1] + 2 * x) * ca.sqrt(L * L - z * z) / (2 * z * a)
        s = ca.if_else(ca.fabs(s) <= np.inf, s, 0.0)  # NaN -> 0 as numpy's nan_to_num; +-inf is clipped below
        est = ca.vertcat(ca.asin(ca.fmin(ca.fmax(s, -0.8), 0.8)), x, z)
    elif m.name == "2R1T":
        est = ca.vertcat(d[3], 0.0, ca.cos(d[3]) * rho)
    else:
        est = ca.SX(switch)
    ok = (ca.fabs(ca.sum1(est)) < np.inf) * (est[-1] > 0)
    return ca.Function(f"fk_guess_{m.slug}", [d], [ca.densify(ca.if_else(ok, est, switch))], ["d"], ["guess"])


@functools.lru_cache(maxsize=32)
def fk_start_function(params: Parameters, mode: str) -> ca.Function:
    """``d (4,) -> start (n,)``: where the iteration starts without a guess, an SX Function cached per
    (params, mode): :func:`fk_guess_function` where that is within reach (every radicand of Eq. (6)
    positive, link 3 not along y), else the switch configuration."""
    m = get_mode(mode)
    d = ca.SX.sym("d", 4)
    guess = fk_guess_function(params, m.name)(d)
    r, _, rad, reach = fk_residual_function(params, m.name)(guess, d)
    start = ca.if_else(fk_reach_ok(r, rad, reach[2]), guess, ca.DM(_switch(m, 1)[0]))
    return ca.Function(f"fk_start_{m.slug}", [d], [ca.densify(start)], ["d"], ["start"])


def _in_reach(rad: NDArray, reach: NDArray, r: NDArray) -> NDArray:
    return np.all(rad > 0, axis=1) & (reach[:, 2] > MIN_PROJECTION) & np.all(np.isfinite(r), axis=1)


def _lstsq_steps(J: NDArray, r: NDArray) -> NDArray:
    """Minimum-norm least-squares solutions of J dq = r for a batch: J (N, 4, n), r (N, 4) -> (N, n)."""
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    keep = s > s[:, :1] * 1e-14
    inv = np.where(keep, 1.0 / np.where(keep, s, 1.0), 0.0)
    c = np.einsum("njk,nj->nk", U, r) * inv
    return np.einsum("nk,nkm->nm", c, Vt)


def forward_kinematics(mechanism: _HasModel, d: ArrayLike, guess: ArrayLike | None = None, *,
                       tol: float = DEFAULT_FK_TOL, max_iter: int = DEFAULT_FK_ITER) -> NDArray:
    """The pose q of ``mechanism``'s mode whose actuator values are ``d``.

    Parameters
    ----------
    mechanism : Mechanism
        Gives the mode and the parameters (anything with ``mode`` and ``params``).
    d : array, shape (4,) or (N, 4) [m, m, m, rad]
        Actuator values (d1, d2, d3, d4), as :meth:`Mechanism.ik` returns them.
    guess : array, shape (n,) or (N, n), optional
        Starting pose(s) [rad, m]; default a closed-form estimate from ``d`` (see
        :func:`fk_start_function`). The iteration finds the solution nearest the guess; the
        guess must be within reach.
    tol : float
        Largest accepted residual ``max |d(q) - d|`` at the solution [m or rad].
    max_iter : int
        Largest number of Gauss-Newton iterations.

    Returns
    -------
    q : array, shape (n,) or (N, n) [rad, m]

    Raises
    ------
    InputError
        Bad ``d`` or ``guess``, or ``d`` is not produced by any pose of the mode (the
        message gives the residual of the best pose).
    WorkspaceError
        ``d`` is out of reach, the solution lies where two assembly modes meet, or it breaks one
        of the mechanism's range limits (``limit`` names it; see :mod:`rpm_casadi.description.workspace`).
    ConvergenceError
        No convergence in ``max_iter`` iterations, or convergence to another assembly
        mode (platform below the base or flipped).
    SingularityError
        J is rank deficient at the solution.
    """
    if not (isinstance(max_iter, (int, np.integer)) and not isinstance(max_iter, bool) and max_iter >= 1):
        raise InputError(f"max_iter must be a positive integer, got {max_iter!r}")
    if not (isinstance(tol, (int, float)) and np.isfinite(tol) and tol > 0):
        raise InputError(f"tol must be a positive number, got {tol!r}")
    D, single = as_batch(d, 4, "d")
    it = _Iteration(mechanism, D, guess)
    it.run(max_iter)
    it.check(tol, max_iter, single)
    it.check_branch(single)
    try:  # the mechanism's range limits, as at every entry point
        values = evaluate(model_functions(mechanism.params, it.mode.name)["limits"], len(it.Q), it.Q)[0]
        check_limits(mechanism.params, values, it.Q, it.mode.coordinates, single=single)
    except WorkspaceError as exc:
        raise exc.reworded(f"forward kinematics of d = {D[exc.index or 0].tolist()}: the solution {exc}",
                           index=exc.index) from None
    return it.Q[0] if single else it.Q


class _Iteration:
    """Gauss-Newton state of N samples: poses Q, residuals r, Jacobians J, radicands, reach."""

    def __init__(self, mechanism: _HasModel, D: NDArray, guess: ArrayLike | None):
        self.mode, self.params, self.D = mechanism.mode, mechanism.params, D
        N, n = len(D), self.mode.dof
        # The rounding of d(q) - d per sample: where d is no exact pose, |r| is flat at its least-squares minimum to
        # within it, and a step that only rounding makes look uphill is taken (else the iteration crawls there by
        # accident and may run out of iterations).
        self.rounding = ROUNDING * (1.0 + np.max(np.abs(D), axis=1))
        self.fn = fk_residual_function(self.params, self.mode.name)
        if guess is None:  # the closed-form estimate, or the switch where it is out of reach
            Q = evaluate(fk_start_function(self.params, self.mode.name), N, D)[0]
        else:
            G, _ = as_batch(guess, n, "guess")
            if len(G) not in (1, N):
                raise InputError(f"guess has {len(G)} samples, d has {N}")
            Q = np.repeat(G, N, axis=0) if len(G) == 1 < N else G.copy()
        self.Q = Q
        self.r, self.J, self.rad, self.reach = evaluate(self.fn, N, Q, D)
        bad = ~_in_reach(self.rad, self.reach, self.r)
        if bad.any():
            i = int(np.argmax(bad))
            if hasattr(mechanism, "check_reach"):
                try:
                    mechanism.check_reach(Q[i])
                except WorkspaceError as exc:  # name the limb, and say it is the start
                    raise exc.reworded(f"the starting pose of forward kinematics: {exc}; give a guess within "
                                       "the workspace", index=None if N == 1 else i) from None
            raise InputError(f"the starting pose {Q[i].tolist()} is out of reach; give a guess within the workspace")
        self.active = np.ones(N, dtype=bool)
        self.iterations = np.zeros(N, dtype=int)
        self.blocked = np.zeros(N, dtype=int)  # limb (1-3) whose reach stopped the last full step, 0 if none

    def run(self, max_iter: int) -> None:
        for _ in range(max_iter):
            idx = np.flatnonzero(self.active)
            if idx.size == 0:
                return
            self._step(idx)

    def _step(self, idx: NDArray) -> None:
        """One Gauss-Newton step with step halving at the samples ``idx``."""
        step = _lstsq_steps(self.J[idx], self.r[idx])
        self.iterations[idx] += 1
        norm0 = np.linalg.norm(self.r[idx], axis=1) + self.rounding[idx]  # |r| before the step, plus its rounding
        small = np.max(np.abs(step), axis=1) <= STEP_TOL
        alpha = np.ones(idx.size)
        pending = np.ones(idx.size, dtype=bool)
        for halving in range(40):
            p = np.flatnonzero(pending)
            if p.size == 0:
                break
            trial = self.Q[idx[p]] - alpha[p, None] * step[p]
            rr, JJ, rd, rc = evaluate(self.fn, p.size, trial, self.D[idx[p]])
            inside = _in_reach(rd, rc, rr)
            if halving == 0:
                limb = np.where(np.any(rd <= 0, axis=1), np.argmin(rd, axis=1) + 1, 3)
                self.blocked[idx] = np.where(inside, 0, limb)
            good = inside & ((np.linalg.norm(rr, axis=1) < norm0[p]) | small[p])
            g = idx[p[good]]
            self.Q[g], self.r[g], self.J[g], self.rad[g], self.reach[g] = (
                trial[good], rr[good], JJ[good], rd[good], rc[good])
            pending[p[good]] = False
            alpha[p[~good]] *= 0.5
        done = ~pending & (np.max(np.abs(alpha[:, None] * step), axis=1) <= STEP_TOL)
        # Where no step lowers |r| the iterate is a least-squares minimum (or on a boundary): stop.
        self.active[idx[done | pending]] = False

    def _pose(self, i: int) -> str:
        return ", ".join(f"{c}={v:.6g}" for c, v in zip(self.mode.coordinates, self.Q[i], strict=True))

    def check(self, tol: float, max_iter: int, single: bool) -> None:
        """Raise the error that fits the first failing sample (see the module docstring)."""
        mode, D, Q = self.mode, self.D, self.Q
        res = np.max(np.abs(self.r), axis=1)

        def where(i: int) -> str:
            return "" if single else f" (sample {i})"

        def index(i: int) -> int | None:
            return None if single else i

        # Stopped (not merely out of iterations) against a limb's reach, short of d: out of reach.
        out = (res > tol) & (self.blocked > 0) & ~self.active
        if out.any():
            i = int(np.argmax(out))
            # The limb nearest its limit at the last pose: smallest slider-axis part of links 1-3,
            # or of link 3's projection on the x-z plane.
            root = np.sqrt(np.maximum(self.rad[i], 0.0))
            limb = int(np.argmin([root[0], root[1], min(root[2], self.reach[i, 2])])) + 1
            raise WorkspaceError(
                f"actuator values d = {D[i].tolist()}{where(i)} are out of reach in {mode.name}, or on the "
                f"edge of its workspace (where the two assembly modes of Eq. (6) meet): the iteration stops there, "
                f"limb {limb} at its limit, at the pose ({self._pose(i)}), with a residual max |d(q) - d| = "
                f"{res[i]:.3g} (tol {tol:g})",
                limb=limb, shortfall=float(res[i]), index=index(i),
            )
        if self.active.any():
            i = int(np.argmax(self.active))
            edge = (f" (the last full step crossed the reach of limb {self.blocked[i]})"
                    if self.blocked[i] else "")
            raise ConvergenceError(
                f"forward kinematics in {mode.name} did not converge in {max_iter} iterations for d = "
                f"{D[i].tolist()}{where(i)}: residual max |d(q) - d| = {res[i]:.3g}, last pose {Q[i].tolist()}"
                f"{edge}; raise max_iter or give a guess nearer the pose (a d out of reach also ends here)",
                residual=float(res[i]), iterations=int(self.iterations[i]), index=index(i),
            )
        if np.any(res > tol):
            i = int(np.argmax(res > tol))
            raise InputError(
                f"actuator values d = {D[i].tolist()}{where(i)} are not those of any {mode.name} pose: the closest "
                f"pose ({self._pose(i)}) leaves a residual max |d(q) - d| = {res[i]:.3g} (tol {tol:g}). In a 3-DOF "
                "mode the four actuator values are tied by one constraint: d must be ik of a pose of the mode, "
                "within reach"
            )

    def check_branch(self, single: bool) -> None:
        """At converged poses: one assembly mode, the paper's one, and a full-rank J."""
        mode, D, Q = self.mode, self.D, self.Q
        res = np.max(np.abs(self.r), axis=1)

        def where(i: int) -> str:
            return "" if single else f" (sample {i})"

        def index(i: int) -> int | None:
            return None if single else i

        amb = np.sqrt(np.maximum(self.rad, 0.0)) < BRANCH_TOL
        if amb.any():
            i = int(np.argmax(amb.any(axis=1)))
            limb = int(np.argmax(amb[i])) + 1
            raise WorkspaceError(
                f"the pose {Q[i].tolist()}{where(i)} for d = {D[i].tolist()} has link {limb} normal to its slider "
                "axis, where the two assembly modes of Eq. (6) meet: the assembly mode is ambiguous",
                limb=limb, shortfall=0.0, index=index(i),
            )
        c = mode.coordinates
        flipped = Q[:, c.index("z")] <= 0
        for name in ("theta", "phi"):
            if name in c:
                flipped |= np.abs(Q[:, c.index(name)]) >= np.pi / 2
        if flipped.any():
            i = int(np.argmax(flipped))
            raise ConvergenceError(
                f"forward kinematics in {mode.name} converged to the pose {Q[i].tolist()}{where(i)} of another "
                "assembly mode (platform below the base or flipped over); give a guess near the expected pose",
                residual=float(res[i]), iterations=int(self.iterations[i]), index=index(i),
            )
        s = np.linalg.svd(self.J, compute_uv=False)
        with np.errstate(divide="ignore"):
            cond = s[:, 0] / s[:, -1]
        if np.any(~(cond <= COND_MAX)):
            i = int(np.argmax(~(cond <= COND_MAX)))
            raise SingularityError(
                f"the pose {Q[i].tolist()}{where(i)} for d = {D[i].tolist()} is singular: dd/dq has condition "
                f"number {cond[i]:.3g}, so nearby actuator values do not fix the pose",
                condition_number=float(cond[i]), index=index(i),
            )
