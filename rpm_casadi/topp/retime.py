"""Re-timing on the fly: :func:`retime`, the fastest continuation of a time-optimal motion from a new state.

A controller that meets a disturbance is at some path position ``s`` with a path speed ``sd``
that is not the plan's. The fastest way on is the time-optimal law on the rest of the path,
``s .. 1``, from ``sd`` to the plan's end speed. Everything of that problem but the start is
already in the plan (:attr:`~rpm_casadi.topp.TimeOptimalMotion.retime_data`): the rows of every
stage, their stage bounds, and the controllable sets, computed backwards from the end speed, which
do not depend on the start. So :func:`retime` only

1. evaluates the path, the model and the constraints' rows at ``s`` itself (one point: the first
   stage runs from ``s`` to the next gridpoint), and one backward step there, which gives the
   controllable set at ``s``: the largest ``sd`` from which the end speed can still be met. The
   model runs through the mechanism's one-sample calls (:func:`~.dynamics.point_dynamics`), the
   force rows through one SX call (:func:`point_force_rows`), no batch machinery;
2. runs the forward pass on the remaining stages: on the plan's forward-pass lines
   (:func:`~.reachability.forward_lines`, made on its first re-timing and kept), in the compiled
   reachability kernel where there is one (:func:`~.kernel.forward_from`), to the last bit the
   numpy pass.

**No verification** runs at re-timing. What holds: the continuation meets every bound (the force
rows of the planned split, every constraint's rows) at ``s`` and at every later gridpoint with the
acceleration of the interval on either side, with the plan's internal shrink (which made the
plan's law feasible between gridpoints at the planning's verification). Between gridpoints a
continuation that differs from the plan is not checked; its excess there is of the order of the
plan's before the shrink (second order in the grid spacing), and the shrink covers it as it
covered the plan's.
"""

from __future__ import annotations

import functools
import math
import weakref

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..backend.bound import BoundFunction
from ..distribution.zonotope import EPS_PARALLEL, PAIRS
from ..errors import InfeasibleError, InputError
from ..trajectories.laws import PhasePlaneLaw
from ..trajectories.motion import Motion
from ..trajectories.paths import Path
from .constraints import ForceConstraint, ForceRows
from .dynamics import PathDynamics, point_dynamics
from .kernel import forward_from
from .reachability import EPS_ALPHA, ForwardLines, StageRows, backward_pass, forward_lines, forward_pass
from .solve import END_TOL, X_ZERO, EndSpeedError, TimeOptimalMotion, _pose, check_speed, largest_end

__all__ = ["RetimedMotion", "SNAP", "retime"]

#: A path position within this fraction of a grid interval of a gridpoint counts as on it.
SNAP = 1e-9


class _SubPath(Path):
    """The piece ``s0 .. 1`` of a path, re-parametrised over [0, 1]: ``q(s0 + (1 - s0) sigma)``."""

    def __init__(self, path: Path, s0: float) -> None:
        self.path, self.s0, self.length = path, float(s0), 1.0 - float(s0)
        self.dof, self.mode = path.dof, path.mode

    def __repr__(self) -> str:
        return f"_SubPath({self.path!r}, s0={self.s0!r})"

    def derivative(self, s: ArrayLike, order: int = 0) -> NDArray:
        ss, single = self._s(s)
        out = self.path.derivative(np.minimum(self.s0 + self.length * ss, 1.0), order) * self.length**order
        return out[0] if single else out


class RetimedMotion(Motion):
    """The continuation :func:`retime` returns: a :class:`~rpm_casadi.trajectories.Motion` from ``t0 = t_now``.

    It satisfies :class:`~rpm_casadi.trajectories.MotionLike`. Its path is the rest of the plan's
    path; :meth:`s`, :meth:`sdot`, :meth:`sddot` and the arrays below are in the plan's path
    parameter s (from ``s_start`` to 1), so that they compare with the plan's.

    Attributes
    ----------
    parent : TimeOptimalMotion    the plan it continues (``retime`` of this motion continues the plan)
    s_start : float               the path position it starts from
    sd_start, sd_end : float [1/s]
    gridpoints : array, shape (M + 1,)   s_start, then the plan's gridpoints after it
    x : array, shape (M + 1,) [1/s^2]    sdot^2 there
    u : array, shape (M,) [1/s^2]        sddot on each interval
    times : array, shape (M + 1,) [s]    time of each gridpoint from t0
    mechanism, split, planned_split, reserve, constraints : the plan's (:class:`TimeOptimalMotion`),
        so the continuation is split and checked as the plan is
    """

    def __init__(self, parent: TimeOptimalMotion, gridpoints: NDArray, x: NDArray, *, t0: float) -> None:
        s0 = float(gridpoints[0])
        length = 1.0 - s0
        law = PhasePlaneLaw((gridpoints - s0) / length, x / length**2)
        super().__init__(_SubPath(parent.path, s0), law, t0=t0, mode=parent.mode)
        self.law: PhasePlaneLaw = law
        self.parent, self.s_start, self._length = parent, s0, length
        self.gridpoints, self.x = gridpoints, x
        self.u = np.diff(x) / (2 * np.diff(gridpoints))
        self.times = law.times
        self.mechanism, self.split, self.planned_split = parent.mechanism, parent.split, parent.planned_split
        self.reserve, self.constraints = parent.reserve, parent.constraints

    @property
    def sd_start(self) -> float:
        return float(math.sqrt(self.x[0]))

    @property
    def sd_end(self) -> float:
        return float(math.sqrt(self.x[-1]))

    def s(self, t: ArrayLike) -> NDArray:
        """Path position (the plan's parameter) at times t [s]."""
        return self.s_start + self._length * super().s(t)

    def sdot(self, t: ArrayLike) -> NDArray:
        """ds/dt at times t [1/s]."""
        return self._length * super().sdot(t)

    def sddot(self, t: ArrayLike) -> NDArray:
        """d^2 s / dt^2 at times t [1/s^2]."""
        return self._length * super().sddot(t)


def _tail(st: StageRows, k: int) -> StageRows:
    """Stages k.. of ``st`` (views, no copy)."""
    return StageRows(st.aU[k:], st.bU[k:], st.gU[k:], st.iU[k:], st.aL[k:], st.bL[k:], st.gL[k:], st.iL[k:])


_NO_BOUND, _NO_ROWS = np.full(1, np.inf), np.zeros((1, 0))
#: The forward pass's lines of each plan's stages (made on its first re-timing).
_LINES: weakref.WeakKeyDictionary[TimeOptimalMotion, ForwardLines] = weakref.WeakKeyDictionary()


def _lines(base: TimeOptimalMotion) -> ForwardLines:
    lines = _LINES.get(base)
    if lines is None:
        data = base.retime_data
        assert data is not None
        lines = _LINES[base] = forward_lines(data.stages, data.problem.ds, base.controllable)
    return lines


@functools.lru_cache(maxsize=16)
def _rows_function(fmin: tuple[float, ...], fmax: tuple[float, ...]) -> BoundFunction:
    """The force rows at one point as one SX Function on bound buffers, for the bounds ``fmin .. fmax`` (4,).

    Inputs J (12, row by row), a, b, c (3 each); outputs alpha, beta, centre, half_width, static (12 each),
    A (36, row by row) and a flag (1.0: the zonotope is full-dimensional and no generator pair is parallel,
    so the rows are the generic ones; else 0.0). The operations are :func:`facet_normals` and
    :meth:`ForceConstraint.rows` written out on one sample.
    """
    Jv, av, bv, cv = ca.SX.sym("J", 12), ca.SX.sym("a", 3), ca.SX.sym("b", 3), ca.SX.sym("c", 3)
    rng = [hi - lo for lo, hi in zip(fmin, fmax, strict=True)]
    mid = [0.5 * (lo + hi) for lo, hi in zip(fmin, fmax, strict=True)]
    G = [[rng[i] * Jv[3 * i + j] for j in range(3)] for i in range(4)]
    cz = [sum((Jv[3 * i + j] * mid[i] for i in range(1, 4)), Jv[j] * mid[0]) for j in range(3)]
    cols = [[av[j] for j in range(3)], [bv[j] for j in range(3)], [cv[j] for j in range(3)], cz, *G]

    def norm(v: list[ca.SX]) -> ca.SX:
        return ca.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])

    gn = [norm(g) for g in G]
    X, ok = [], ca.SX(1.0)
    for i, k in PAIRS:
        a, b = G[i], G[k]
        x = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
        X.append(x)
        ok = ok * (norm(x) > EPS_PARALLEL * gn[i] * gn[k])
    full = ca.SX(0.0)
    for p, g, (r1, r2, r3) in ((0, 2, (0, 1, 2)), (0, 3, (0, 1, 3)), (1, 3, (0, 2, 3)), (3, 3, (1, 2, 3))):
        tri = X[p][0] * G[g][0] + X[p][1] * G[g][1] + X[p][2] * G[g][2]
        full = ca.fmax(full, ca.fabs(tri) > 1e-10 * (gn[r1] * gn[r2] * gn[r3]))
    nrm = [[v / norm(x) for v in x] for x in X]
    P = [[n[0] * col[0] + n[1] * col[1] + n[2] * col[2] for col in cols] for n in nrm]
    h = [0.5 * ca.sum1(ca.fabs(ca.vertcat(*row[4:]))) for row in P]

    def both(v: list[ca.SX]) -> ca.SX:
        return ca.vertcat(*v, *[-e for e in v])

    A = ca.vertcat(*[e for n in nrm for e in n], *[-e for n in nrm for e in n])
    fn = ca.Function("rpm_point_force_rows", [Jv, av, bv, cv],
                     [both([r[0] for r in P]), both([r[1] for r in P]), both([r[3] for r in P]),
                      ca.vertcat(*h, *h), both([r[2] for r in P]), A, ok * full])
    return BoundFunction(fn)


def point_force_rows(force: ForceConstraint, dyn: PathDynamics) -> ForceRows:
    """``force.rows(dyn)`` at one path position (``dyn`` of size 1), without the batched code; (1, 12) each.

    One SX call (:func:`_rows_function`) of the same operations on the one Jacobian; a degenerate
    zonotope (a parallel generator pair, less than full rank) takes the generic rows.
    """
    fn = _rows_function(tuple(force.fmin.tolist()), tuple(force.fmax.tolist()))
    with fn.lock:
        ins, outs = fn.inputs, fn.outputs
        ins[0][:] = dyn.J[0].reshape(-1)
        ins[1][:], ins[2][:], ins[3][:] = dyn.a[0], dyn.b[0], dyn.c[0]
        fn.run()
        if outs[6][0] != 1.0:
            return force.rows(dyn)
        alpha, beta, centre, half, static, A = (o.copy() for o in outs[:6])
    return ForceRows(A=A.reshape(1, 12, 3), alpha=alpha[None], beta=beta[None], centre=centre[None],
                     half_width=half[None], static=static[None])


def _start(motion: object, t_now: object, s: object, sd: object) -> tuple[TimeOptimalMotion, float, float, float]:
    """The plan, t_now, s and sd checked."""
    base = motion.parent if isinstance(motion, RetimedMotion) else motion
    if not isinstance(base, TimeOptimalMotion) or base.retime_data is None:
        raise InputError(f"retime continues a TimeOptimalMotion (rc.time_optimal), got {type(motion).__name__}")
    if isinstance(t_now, bool) or not isinstance(t_now, (int, float, np.integer, np.floating)) \
            or not math.isfinite(t_now):
        raise InputError(f"t_now must be a finite time [s], got {t_now!r}")
    if isinstance(s, bool) or not isinstance(s, (int, float, np.integer, np.floating)) \
            or not (0.0 <= float(s) < 1.0):
        raise InputError(f"s must be a path position in [0, 1) (at s = 1 nothing is left to retime), got {s!r}")
    return base, float(t_now), float(s), check_speed("sd", sd)


def _too_fast(base: TimeOptimalMotion, s0: float, v: float, hi_s: float) -> EndSpeedError:
    top = math.sqrt(hi_s)
    q = base.path(s0)
    return EndSpeedError(
        f"sd = {v:.6g} 1/s at s = {s0:.6g} ({_pose(base.mechanism, q)}) is too fast: from it the motion can no longer "
        f"slow down to its end speed {base.sd_end:.6g} 1/s within the bounds; the largest feasible sd there is "
        f"{top:.6g} 1/s ({v - top:.3g} 1/s less)", s=s0, pose=q, index=None, end="start", given=v, largest=top)


def _first_stage(base: TimeOptimalMotion, k: int, s0: float, v: float) -> float:
    """x = sdot^2 at gridpoint k + 1 after the partial stage s0 .. s_{k+1} from sd = v: the largest u there.

    The rows at s0 (the model evaluated there) and at gridpoint k + 1 (precomputed) are rows in u
    alone at the given x; when they leave no u (x above the controllable set at s0, or at its
    boundary within rounding) the exact one-stage backward step decides. At s0 the bounds hold as
    asked (no shrink: the state there is measured, not planned; the plan's own state between its
    gridpoints meets them, not always the shrunk ones); at the gridpoints with the plan's shrink.
    """
    data = base.retime_data
    assert data is not None
    pb, sh, mech = data.problem, data.shrink, base.mechanism
    x0, j = v * v, k + 1
    d2 = 2.0 * (float(base.gridpoints[j]) - s0)
    dyn = point_dynamics(base.path, mech, s0)
    f = point_force_rows(data.force, dyn)
    general = [c.rows(dyn, mech) for c in data.constraints]
    if general:
        xb, (ga, gb, gc) = pb.point_rows(general)
    else:  # the split alone: no rows on x alone, no general rows (what point_rows gives, without the numpy calls)
        xb, ga = _NO_BOUND, _NO_ROWS
        gb = gc = ga
    hi_next = float(base.controllable[j])
    A = [f.alpha[0], ga[0]]
    B = [np.maximum(f.gamma()[0], 0.0) - f.beta[0] * x0, gc[0] - gb[0] * x0]
    if pb.scheme == "interpolation":
        F, (na, nb, nc) = pb.force, pb.general
        g1 = np.maximum(F.centre[j] + (1.0 - sh) * F.half_width[j] - F.static[j], 0.0)
        A += [F.alpha[j] + d2 * F.beta[j], na[j] + d2 * nb[j]]
        B += [g1 - F.beta[j] * x0, (1.0 - sh) * nc[j] - nb[j] * x0]
    a, b = np.concatenate(A), np.concatenate(B)
    eps = EPS_ALPHA * float(np.abs(a).max(initial=0.0))
    up, lo = a > eps, a < -eps
    u_hi = min(float(np.min(b[up] / a[up], initial=np.inf)), (hi_next - x0) / d2)
    u_lo = max(float(np.max(b[lo] / a[lo], initial=-np.inf)), -x0 / d2)
    if u_lo <= u_hi and x0 <= float(xb[0]) and bool(np.all(b[~(up | lo)] >= 0.0)):
        return max(x0 + d2 * u_hi, 0.0)
    one = pb.point(f, general, j, unshrink=sh)
    # At or above the controllable set's boundary: its exact upper end at s0, one backward step.
    one.ds = np.array([d2 / 2.0])
    st1, S1 = one.stages(sh)
    hi1 = backward_pass(st1, one.ds, S1, x_end=hi_next)
    if x0 > hi1[0] * (1 + END_TOL):
        raise _too_fast(base, s0, v, float(hi1[0]))
    return float(forward_pass(st1, one.ds, hi1, x_start=min(x0, float(hi1[0])))[1])


def retime(motion: TimeOptimalMotion | RetimedMotion, t_now: float, *, s: float, sd: float) -> RetimedMotion:
    """The fastest continuation of a time-optimal motion from path position ``s`` and path speed ``sd``.

    The time-optimal law on the rest of the path, ``s .. 1``, from ``sd`` to the motion's end
    speed, within the motion's bounds (its planned split and constraints, with its reserve and
    shrink), starting at time ``t_now``. For a control loop: the path dynamics and the rows of
    every stage, and the controllable sets, come precomputed with the motion; this evaluates the
    model at ``s`` once and runs one forward pass over the remaining stages, no verification
    (see the module docstring for what is guaranteed).

    Parameters
    ----------
    motion : TimeOptimalMotion (or a RetimedMotion: its plan is continued)
    t_now : float [s]      the time the continuation starts at (its ``t0``)
    s : float              the path position, in [0, 1) (the plan's path parameter)
    sd : float [1/s]       the path speed ds/dt there, >= 0

    Returns
    -------
    RetimedMotion

    Raises
    ------
    EndSpeedError (an InfeasibleError)
        ``sd`` is above the controllable set at ``s`` (``end == "start"``: the motion can no
        longer slow down to its end speed within the bounds; ``largest`` is the largest
        feasible sd), or the end speed can no longer be reached (``end == "end"``).
    InfeasibleError
        From ``sd`` the motion comes to a stop for good (at rest where the path cannot be left).
    InputError
        Not a time-optimal motion, ``s`` outside [0, 1), a negative or non-finite ``sd`` or ``t_now``.
    """
    base, t0, s0, v = _start(motion, t_now, s, sd)
    data = base.retime_data
    assert data is not None
    grid, hi, ds = base.gridpoints, base.controllable, data.problem.ds
    K = len(ds)
    k = min(int(np.searchsorted(grid, s0, side="right")) - 1, K - 1)
    if s0 - grid[k] <= SNAP * ds[k]:
        s0 = float(grid[k])
    elif grid[k + 1] - s0 <= SNAP * ds[k]:
        k, s0 = k + 1, float(grid[k + 1])
        if k == K:
            raise InputError(f"s = {s!r} is at the path's end: nothing is left to retime")
    x0 = v * v
    if s0 == grid[k]:
        if x0 > hi[k] * (1 + END_TOL):
            raise _too_fast(base, s0, v, float(hi[k]))
        j, xj = k, min(x0, float(hi[k]))
        pts = grid[k:]
    else:
        j, xj = k + 1, _first_stage(base, k, s0, v)
        pts = np.concatenate([[s0], grid[j:]])
    x = forward_from(_lines(base), x_start=xj, start=j, compiled=data.problem.compiled)
    if j > k:
        x = np.concatenate([[x0], x])
    x_end = base.sd_end**2
    if x[-1] < x_end * (1 - END_TOL):
        top = math.sqrt(min(x_end, largest_end(_tail(data.stages, j), ds[j:], data.S[j:], xj, data.problem.x_cap)))
        raise EndSpeedError(
            f"from sd = {v:.6g} 1/s at s = {s0:.6g} the motion can no longer reach its end speed {base.sd_end:.6g} "
            f"1/s: the fastest it can arrive is {top:.6g} 1/s ({base.sd_end - top:.3g} 1/s short)",
            s=1.0, pose=base.path(1.0), index=K, end="end", given=base.sd_end, largest=top)
    x[0], x[-1] = x0, x_end
    zero = x <= X_ZERO
    if np.any(zero[:-1] & zero[1:]):
        q = base.path(s0)
        raise InfeasibleError(f"from sd = {v:.6g} 1/s at s = {s0:.6g} ({_pose(base.mechanism, q)}) the motion comes to "
                              "a stop for good: the bounds leave no acceleration along the path", s=s0, pose=q,
                              index=None)
    return RetimedMotion(base, pts, x, t0=t0)
