"""The time-optimal motion along a path: :func:`time_optimal` and :class:`TimeOptimalMotion`.

Three separate things, as in toppra: the path (:mod:`rpm_casadi.trajectories.paths`), the
constraints (:mod:`.constraints`: the force zonotope of ``split``, always in, and any number of
constraint objects) and the algorithm (:mod:`.reachability`). :func:`time_optimal` puts them
together, verifies every constraint between the gridpoints and returns a
:class:`TimeOptimalMotion`.
"""

from __future__ import annotations

import functools
import logging
import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..distribution.force_split import ForceSplit, SplitLike, as_split, check_reserve
from ..errors import InfeasibleError, InputError, SolverError
from ..logs import progress_bar
from ..mechanism import Mechanism
from ..trajectories.laws import PhasePlaneLaw
from ..trajectories.motion import Motion
from ..trajectories.paths import Path
from .constraints import ActuatorSpeed, Constraint, ForceConstraint, ForceRows, PathSamples, Rows
from .dynamics import PathDynamics, path_mechanism
from .kernel import force_excess, solve_force, solve_stages
from .reachability import (
    StageRows,
    backward_pass,
    forward_pass,
    max_velocity_curve,
    stage_rows,
    static_bounds,
)
from .rows import path_rows, path_rows_and_midpoints

__all__ = ["BYTES_PER_GRIDPOINT", "DEFAULT_GRID", "END_TOL", "EndSpeedError", "MAX_GRID", "MIN_GRID", "RetimeData",
           "TimeOptimalMotion", "check_grid", "check_speed", "time_optimal"]

LOG = logging.getLogger(__name__)

#: Default number of gridpoints.
DEFAULT_GRID = 1000
#: Fewest gridpoints: a rest-to-rest motion needs one gridpoint between its two ends (with two, x = 0
#: at both ends of the one interval and the motion cannot move).
MIN_GRID = 3
#: Peak memory per gridpoint [bytes] with the force bounds alone: the growth of a whole ``solve
#: --time-optimal`` process's peak between 10 000 and 70 000 gridpoints (1R2T, about 3.9 kB), rounded up.
BYTES_PER_GRIDPOINT = 5_000
#: Most gridpoints accepted (about 1 GB at :data:`BYTES_PER_GRIDPOINT`): refused before allocating.
MAX_GRID = 200_000
#: Samples verified at once (bounds the verification's memory).
VERIFY_CHUNK = 100_000
#: The static load may be outside Z by this much (relative to the zonotope's size) and count as on its boundary.
STATIC_TOL = 1e-9
#: Excess (relative to each bound) the verification accepts: rounding.
VERIFY_TOL = 1e-9
#: A constraint counts as active (saturated) within this fraction of the zonotope's size, or of vmax^2.
ACTIVE_TOL = 1e-6
#: x = sdot^2 [1/s^2] below this (or below 1e-12 of the largest x) counts as standing still.
X_ZERO = 1e-24
#: Default cap on x = sdot^2 [1/s^2] where no bound limits the speed.
X_CAP = 1e12
#: A start (end) speed counts as feasible within this fraction of x = sdot^2 above the controllable set
#: (below the reachable end): rounding of the passes.
END_TOL = 1e-9


class EndSpeedError(InfeasibleError):
    """A start or end path speed that no motion within the bounds can have.

    Attributes (besides ``s``, ``pose``, ``index`` of :class:`~rpm_casadi.InfeasibleError`)
    ----------
    end : str            ``start`` or ``end``: which speed is at fault
    given : float [1/s]  the speed asked for
    largest : float [1/s]
        The largest feasible value of that speed (the others kept).
    """

    def __init__(self, message: str, *, s: float, pose: Any, index: int | None, end: str, given: float,
                 largest: float) -> None:
        super().__init__(message, s=s, pose=pose, index=index)
        self.end, self.given, self.largest = end, float(given), float(largest)

    @property
    def excess(self) -> float:
        """By how much the speed asked for exceeds the largest feasible one [1/s]."""
        return self.given - self.largest


def check_speed(name: str, value: object) -> float:
    """A path speed sdot [1/s] given as ``name``: a finite number >= 0 (InputError otherwise)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{name} must be a path speed sdot [1/s], a number >= 0, got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise InputError(f"{name} must be a finite path speed sdot >= 0 [1/s], got {v!r}")
    return v


def check_grid(grid: int | ArrayLike) -> NDArray[np.float64]:
    """The gridpoints ``grid`` means, shape (K + 1,): a count (:data:`MIN_GRID` to :data:`MAX_GRID`) or the points.

    Raises InputError before allocating anything for a count out of range.
    """
    if isinstance(grid, (bool, np.bool_)):
        raise InputError(f"grid must be a number of gridpoints or the gridpoints, got {grid!r}")
    if isinstance(grid, (int, np.integer)):
        if grid < MIN_GRID:
            raise InputError(f"grid must be at least {MIN_GRID} gridpoints (a rest-to-rest motion needs one between "
                             f"its ends), got {grid}")
        if grid > MAX_GRID:
            raise InputError(f"grid of {grid} gridpoints would need about {grid * BYTES_PER_GRIDPOINT / 1e9:.3g} GB; "
                             f"at most {MAX_GRID} are accepted (1000 to 10000 converge to 1e-4 and better)")
        return np.linspace(0.0, 1.0, int(grid))
    s = np.asarray(grid, dtype=float).reshape(-1)
    if s.size > MAX_GRID:
        raise InputError(f"{s.size} gridpoints: at most {MAX_GRID} are accepted")
    if s.size < MIN_GRID or not np.all(np.isfinite(s)) or s[0] != 0.0 or s[-1] != 1.0 or np.any(np.diff(s) <= 0):
        raise InputError(f"grid must be a number of gridpoints (>= {MIN_GRID}) or at least {MIN_GRID} gridpoints "
                         "increasing strictly from 0 to 1")
    return s


def _pose(mech: Mechanism, q: NDArray) -> str:
    return ", ".join(f"{c}={v:.6g}" for c, v in zip(mech.mode.coordinates, q, strict=False))


@dataclass(frozen=True)
class RetimeData:
    """What :func:`~rpm_casadi.topp.retime` needs of a solved motion, none of it depending on the state.

    problem : the rows at the gridpoints (force rows of ``split``, the constraints' rows)
    split : ForceSplit          the split the plan keeps to (``split.reserved(reserve)``)
    force : ForceConstraint     its force constraint (for the rows at another path position)
    constraints : tuple         the constraints the plan keeps to (each ``.reserved(reserve)``)
    shrink : float              the plan's internal shrink (see :class:`TimeOptimalMotion`)
    """

    problem: _Problem
    split: ForceSplit
    force: ForceConstraint
    constraints: tuple[Constraint, ...]
    shrink: float

    @functools.cached_property
    def _stages(self) -> tuple[StageRows, NDArray]:
        return self.problem.stages(self.shrink)

    @property
    def stages(self) -> StageRows:
        """The K stages' rows at :attr:`shrink` (made on first use: a plan that is never re-timed never needs them)."""
        return self._stages[0]

    @property
    def S(self) -> NDArray:
        """The stage bounds at :attr:`shrink`, shape (K,)."""
        return self._stages[1]


class TimeOptimalMotion(Motion):
    """The fastest motion along a path within the force bounds and the constraints.

    From ``sd_start`` at s = 0 to ``sd_end`` at s = 1 (rest to rest by default); before ``t0``
    and after ``t_end`` :meth:`evaluate` holds the end pose with the end's speed and no acceleration.

    A :class:`~rpm_casadi.trajectories.Motion` (``mode``, ``t0``, ``duration``, ``t_end``, ``s(t)``,
    ``sdot(t)``, ``sddot(t)``, ``evaluate(t)``, ``sample(rate)``: it satisfies
    :class:`~rpm_casadi.trajectories.MotionLike`) whose law is a
    :class:`~rpm_casadi.trajectories.PhasePlaneLaw`, plus the solution's data.

    Attributes
    ----------
    mechanism : Mechanism
    split : ForceSplit
        The split as given: its bounds (less ``reserve``) are the feasibility condition; its
        method is the one to split the motion's forces with (``exact``, ``min-max``,
        ``max-margin`` and ``qp:*`` keep them within the bounds; ``pinv`` need not).
    reserve : float
        The fraction of every bound kept free for feedback (0 to 1).
    planned_split : ForceSplit
        ``split.reserved(reserve)``: the bounds the motion keeps to (``split`` itself for reserve 0).
    constraints : tuple of Constraint         the constraints besides the forces, as given
    sd_start, sd_end : float [1/s]            the path speeds at s = 0 and s = 1
    gridpoints : array, shape (K + 1,)
    x : array, shape (K + 1,) [1/s^2]         sdot^2 at the gridpoints
    sdot_grid : array, shape (K + 1,) [1/s]
    u : array, shape (K,) [1/s^2]             sddot on each interval
    times : array, shape (K + 1,) [s]         time of each gridpoint (from t0)
    controllable : array, shape (K + 1,)      upper ends of the controllable sets of x
    saturated : array of bool, shape (K + 1, 4)
        Actuators at a force bound at each gridpoint, with the acceleration of the
        interval that starts there or of the one that ends there: on the zonotope facet of
        generator pair (i, j) the other two actuators are at a bound. Within ``ACTIVE_TOL`` of the zonotope's size.
    saturated_intervals : array of bool, shape (K, 4)
        Actuators at a force bound on each interval (at its start or its end).
    speed_saturated : array of bool, shape (K + 1, 4)
        Actuators at their :class:`~rpm_casadi.topp.ActuatorSpeed` bound (all False without one).
    mvc, sdot_mvc : array, shape (K + 1,)
        The maximum-velocity curve (x = sdot^2 and sdot) for the phase-plane figure.
    fmin, fmax : array, shape (4,)            the bounds of ``planned_split`` [N, N, N, N m]
    vmax : array, shape (4,) or None          the first ActuatorSpeed's bounds, if any
    shrink : float
        Fraction by which every force range was shrunk about its centre, and every other
        constraint's right-hand side c scaled down by ``1 - shrink``, so that the motion
        between gridpoints stays within the bounds asked for (0 if none was needed).
    max_excess : float or None
        Largest excess found by the verification, relative to each bound (<= VERIFY_TOL; for the
        forces, the fraction by which the ranges would have to grow about their centres), None
        without verification.
    iterations : int                           solves done (1 + shrink steps)
    scheme : str                               ``interpolation`` or ``collocation``
    timings : dict [s]
        ``dynamics`` (path, model and force rows along the gridpoints, and at the midpoints for the
        verification: one evaluation, see :mod:`~rpm_casadi.topp.rows`), ``constraints`` (the other
        constraints' rows and the problem's set-up), ``reachability`` (all solves), ``verification``.
    dynamics : PathDynamics
    retime_data : RetimeData or None
        The precomputed rows and stage bounds :func:`~rpm_casadi.topp.retime` continues from.
    """

    def __init__(self, path: Path, law: PhasePlaneLaw, mech: Mechanism, *, t0: float, split: ForceSplit,
                 constraints: tuple[Constraint, ...], controllable: NDArray, shrink: float,
                 max_excess: float | None, iterations: int, scheme: str, dynamics: PathDynamics,
                 timings: dict[str, float], rows: ForceRows, general: Sequence[Rows], reserve: float = 0.0,
                 retime_data: RetimeData | None = None) -> None:
        super().__init__(path, law, t0=t0, mode=mech.mode.name)
        self.law: PhasePlaneLaw = law
        self.mechanism = mech
        self.split, self.constraints = split, constraints
        self.reserve = check_reserve(reserve)
        self.planned_split = retime_data.split if retime_data is not None else split.reserved(self.reserve)
        self.fmin, self.fmax = self.planned_split.lower, self.planned_split.upper
        self.retime_data = retime_data
        speeds = [c for c in constraints if isinstance(c, ActuatorSpeed)]
        self.vmax: NDArray | None = speeds[0].vmax if speeds else None
        self.controllable = controllable
        self.shrink, self.max_excess, self.iterations = shrink, max_excess, iterations
        self.scheme, self.dynamics, self.timings = scheme, dynamics, timings
        self._rows, self._general = rows, tuple(general)

    @property
    def gridpoints(self) -> NDArray:
        return self.law.gridpoints

    @property
    def sd_start(self) -> float:
        """The path speed at s = 0 [1/s]."""
        return float(self.law.sdot_grid[0])

    @property
    def sd_end(self) -> float:
        """The path speed at s = 1 [1/s]."""
        return float(self.law.sdot_grid[-1])

    @property
    def x(self) -> NDArray:
        return self.law.x

    @property
    def sdot_grid(self) -> NDArray:
        return self.law.sdot_grid

    @property
    def u(self) -> NDArray:
        return self.law.u

    @property
    def times(self) -> NDArray:
        return self.law.times

    @functools.cached_property
    def saturated(self) -> NDArray:
        """Actuators at a force bound at each gridpoint, (K + 1, 4) bool (see the class docstring)."""
        start, end = self._active_facets
        active = np.zeros((len(self.x), start.shape[1]), dtype=bool)
        active[:-1] |= start
        active[1:] |= end
        return ForceConstraint.saturated_actuators(active)

    @functools.cached_property
    def _active_facets(self) -> tuple[NDArray, NDArray]:
        """Facets active at the start and at the end of each interval with its sddot, two (K, 12) bool."""
        rows: ForceRows = self._rows
        u = self.u[:, None]
        size = np.maximum(rows.half_width.max(axis=1, keepdims=True), 1e-300)
        slack = rows.gamma(self.shrink) - rows.beta * self.x[:, None]
        start = slack[:-1] - rows.alpha[:-1] * u <= ACTIVE_TOL * size[:-1]
        end = slack[1:] - rows.alpha[1:] * u <= ACTIVE_TOL * size[1:]
        return start, end

    @functools.cached_property
    def saturated_intervals(self) -> NDArray:
        """Actuators at a force bound on each grid interval, (K, 4) bool: at its start or its end.

        With the interval's constant sddot the forces run close to the bound all along
        (the verification bounds how far they go past it in between).
        """
        start, end = self._active_facets
        return ForceConstraint.saturated_actuators(start | end)

    def active(self, constraint: Constraint) -> NDArray:
        """Rows of ``constraint`` (one of :attr:`constraints`) active at each gridpoint, (K + 1, m) bool.

        A row is active when ``a u + b x`` is within ``ACTIVE_TOL`` of its (shrunk) c, with the
        sddot of the interval that starts at the gridpoint or of the one that ends there.
        """
        try:
            k = next(i for i, c in enumerate(self.constraints) if c is constraint)
        except StopIteration:
            raise InputError(f"{constraint!r} is not one of this motion's constraints") from None
        r = self._general[k]
        c = (1.0 - self.shrink) * r.c
        tol = ACTIVE_TOL * np.maximum(np.abs(c), 1e-300)
        x = self.x[:, None]
        out = np.zeros(r.a.shape, dtype=bool)
        for u in (np.append(self.u, 0.0), np.insert(self.u, 0, 0.0)):
            out |= r.a * u[:, None] + r.b * x >= c - tol
        return out

    @functools.cached_property
    def speed_saturated(self) -> NDArray:
        """Actuators at their speed bound at each gridpoint, (K + 1, 4) bool."""
        out = np.zeros((len(self.x), 4), dtype=bool)
        for c in self.constraints:
            if isinstance(c, ActuatorSpeed):
                out[:, np.isfinite(c.vmax)] |= self.active(c)
        return out

    @property
    def mvc(self) -> NDArray:
        """The maximum-velocity curve as ``x = sdot^2`` at the gridpoints (K + 1,); inf where unbounded.

        The largest x at which some acceleration satisfies the (possibly shrunk) bounds
        at that gridpoint: the classic limit curve of the phase plane (s, sdot).
        """
        rows: ForceRows = self._rows
        a, b, c = _stack(self._general, len(self.x))
        return max_velocity_curve((rows.alpha, rows.beta, np.maximum(rows.gamma(self.shrink), 0.0)),
                                  np.full(len(self.x), np.inf), general=(a, b, (1.0 - self.shrink) * c))

    @property
    def sdot_mvc(self) -> NDArray:
        """The maximum-velocity curve as sdot [1/s] at the gridpoints."""
        return np.sqrt(self.mvc)

    def saturated_spans(self, *, speed: bool = False) -> list[tuple[int, float, float]]:
        """Time spans where an actuator is saturated: a list of (actuator 0..3, t_start, t_end) [s].

        A span runs over consecutive grid intervals where the actuator is at a force
        bound (:attr:`saturated_intervals`), from the first one's start to the last one's
        end; ``speed``: over consecutive gridpoints at the speed bound. Times from t0.
        """
        sat = self.speed_saturated if speed else self.saturated_intervals
        t = self.t0 + self.times
        last = 0 if speed else 1  # a run of intervals a..b ends at gridpoint b + 1
        out = []
        for i in range(4):
            col = np.concatenate([[False], sat[:, i], [False]]).astype(int)
            d = np.diff(col)
            for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1, strict=False):
                out.append((i, float(t[a]), float(t[b + last])))
        return sorted(out, key=lambda r: (r[1], r[0]))


def _stack(general: Sequence[Rows], n: int) -> tuple[NDArray, NDArray, NDArray]:
    """The rows of every constraint side by side, three arrays (n, m)."""
    if not general:
        z = np.zeros((n, 0))
        return z, z, z
    return (np.concatenate([r.a for r in general], axis=1), np.concatenate([r.b for r in general], axis=1),
            np.concatenate([r.c for r in general], axis=1))


class _Problem:
    """The rows of one time-optimal problem, ready for the reachability passes at any shrink.

    The constraints' columns are split once into rows on x alone (speed bounds, ``pure``: an upper
    bound ``x_bound`` on x, exactly) and rows with u; :meth:`point` splits the rows at another path
    position the same way (for :func:`~rpm_casadi.topp.retime`).
    """

    def __init__(self, force: ForceRows, general: Sequence[Rows], ds: NDArray, *, scheme: str, x_cap: float,
                 compiled: bool | None = None) -> None:
        self.force, self.ds, self.scheme, self.x_cap, self.compiled = force, ds, scheme, x_cap, compiled
        if not general:  # the force rows alone: no bound on x alone, no other rows
            z = np.zeros((len(ds) + 1, 0))
            self.pure, self.x_bound, self.general = np.zeros(0, dtype=bool), np.full(len(ds) + 1, np.inf), (z, z, z)
            return
        a, b, c = _stack(general, len(ds) + 1)
        self.pure = np.all(a == 0, axis=0)
        self.x_bound, self.general = self._split(a, b, c)

    def _split(self, a: NDArray, b: NDArray, c: NDArray) -> tuple[NDArray, tuple[NDArray, NDArray, NDArray]]:
        pure = self.pure
        # Rows on x alone (speed bounds) are an upper bound on x, exactly: b x <= c with c >= 0.
        with np.errstate(divide="ignore", invalid="ignore"):
            xb = np.where(b[:, pure] > 0, c[:, pure] / np.where(b[:, pure] > 0, b[:, pure], 1.0), np.inf)
        x_bound = xb.min(axis=1) if xb.shape[1] else np.full(len(a), np.inf)
        return x_bound, (a[:, ~pure], b[:, ~pure], c[:, ~pure])

    def point_rows(self, general: Sequence[Rows]) -> tuple[NDArray, tuple[NDArray, NDArray, NDArray]]:
        """The constraints' rows at one path position split as the grid's: ``x_bound`` (1,) and ``(a, b, c)``."""
        return self._split(*_stack(general, 1))

    def point(self, force: ForceRows, general: Sequence[Rows], k: int, *, unshrink: float = 0.0) -> _Problem:
        """The one-stage problem from a path position (its rows ``force``, ``general`` at one point) to
        gridpoint ``k``; its ``ds`` is set by the caller. ``unshrink``: the point's rows are scaled so that
        at that shrink they are its rows unshrunk (the bounds as asked hold there)."""
        out = object.__new__(_Problem)
        out.ds, out.scheme, out.x_cap, out.pure = self.ds[:1], self.scheme, self.x_cap, self.pure
        out.compiled = self.compiled
        grow = 1.0 / (1.0 - unshrink)
        # gamma(shrink) = centre + (1 - shrink) h - static: with h grown by 1 / (1 - shrink) it is gamma(0).
        force = ForceRows(A=force.A, alpha=force.alpha, beta=force.beta, centre=force.centre,
                          half_width=grow * force.half_width, static=force.static)
        out.force = ForceRows(*(np.concatenate([getattr(force, f), getattr(self.force, f)[k:k + 1]])
                                for f in ("A", "alpha", "beta", "centre", "half_width", "static")))
        xb, (ga, gb, gc) = self.point_rows(general)
        out.x_bound = np.append(grow * xb, self.x_bound[k])
        out.general = (np.concatenate([ga, self.general[0][k:k + 1]]), np.concatenate([gb, self.general[1][k:k + 1]]),
                       np.concatenate([grow * gc, self.general[2][k:k + 1]]))
        return out

    def stage_rows(self, shrink: float) -> StageRows:
        """The K stages' rows at ``shrink``."""
        gamma = np.maximum(self.force.gamma(shrink), 0.0)
        a, b, c = self.general
        return stage_rows((self.force.alpha, self.force.beta, gamma), self.ds, scheme=self.scheme,
                          general=(a, b, (1.0 - shrink) * c) if a.shape[1] else None)

    def stages(self, shrink: float) -> tuple[StageRows, NDArray]:
        """The stage rows (K stages) and the stage bounds S (K,) at ``shrink`` (numpy)."""
        st = self.stage_rows(shrink)
        return st, static_bounds(st, self.ds, (1.0 - shrink) * self.x_bound[:-1], x_cap=self.x_cap)

    def solve(self, shrink: float, *, x_start: float = 0.0, x_end: float = 0.0) -> tuple[NDArray, NDArray, NDArray]:
        """x at the gridpoints (from x_start), the controllable sets' upper ends (to x_end) and the stage
        bounds S (K,): on the compiled reachability kernel where there is one (the force rows alone: the
        kernel builds the stages itself), else numpy. A start above the controllable set is passed on as
        its top (the caller reports it)."""
        xs = (1.0 - shrink) * self.x_bound[:-1]
        a = self.general[0]
        for _ in range(2):
            if not a.shape[1]:
                gamma = np.maximum(self.force.gamma(shrink), 0.0)
                x, hi, S = solve_force((self.force.alpha, self.force.beta, gamma), self.ds, xs, scheme=self.scheme,
                                       x_cap=self.x_cap, x_start=x_start, x_end=x_end, compiled=self.compiled)
            else:
                x, hi, S = solve_stages(self.stage_rows(shrink), self.ds, xs, x_cap=self.x_cap, x_start=x_start,
                                        x_end=x_end, compiled=self.compiled)
            if x_start <= hi[0]:
                break
            x_start = float(hi[0])
        return x, hi, S

    def mvc_ends(self) -> tuple[float, float]:
        """The maximum-velocity curve (x = sdot^2 [1/s^2]) at the first and the last gridpoint."""
        f, (a, b, c) = self.force, self.general
        ends = [0, -1]
        mvc = max_velocity_curve((f.alpha[ends], f.beta[ends], np.maximum(f.gamma()[ends], 0.0)), self.x_bound[ends],
                                 general=(a[ends], b[ends], c[ends]) if a.shape[1] else None)
        return float(mvc[0]), float(mvc[1])


def _check_rest(problem: _Problem, constraints: tuple[Constraint, ...], general: Sequence[Rows], shrink: float,
                dyn: PathDynamics, mech: Mechanism) -> None:
    """InfeasibleError where rest itself is not admissible: the static load outside the bounds, or c < 0."""
    margin = problem.force.static_margin(shrink)
    bad = margin < -STATIC_TOL
    if bad.any():
        k = int(np.argmax(bad))
        raise InfeasibleError(
            f"the static load alone breaks the force bounds at path position s = {dyn.s[k]:.6g} "
            f"({_pose(mech, dyn.q[k])}): no split of the forces within fmin..fmax holds the mechanism "
            f"(facet margin {margin[k]:.3g} of the feasible-force set's size); widen the bounds or change the path",
            s=dyn.s[k], pose=dyn.q[k], index=k)
    for con, r in zip(constraints, general, strict=True):
        neg = np.any(r.c < 0, axis=1)
        if neg.any():
            k = int(np.argmax(neg))
            raise InfeasibleError(
                f"the {con.name} constraint excludes rest at path position s = {dyn.s[k]:.6g} "
                f"({_pose(mech, dyn.q[k])}): a row has c = {float(r.c[k].min()):.3g} < 0, so the motion cannot "
                "stand still there; the time-optimal motion runs from rest to rest and needs c >= 0 everywhere",
                s=dyn.s[k], pose=dyn.q[k], index=k)


def _stuck(x: NDArray, dyn: PathDynamics, mech: Mechanism) -> tuple[NDArray, InfeasibleError | None]:
    """x with standstills set to 0, and the error if the motion stops for good somewhere."""
    zero = x <= max(1e-12 * float(x.max()), X_ZERO)
    stuck = zero[:-1] & zero[1:]
    if stuck.any():
        k = int(np.argmax(stuck))
        what = "the path cannot be left from rest" if k == 0 else "the motion cannot get past this point"
        return x, InfeasibleError(
            f"{what} at path position s = {dyn.s[k]:.6g} ({_pose(mech, dyn.q[k])}): the bounds leave "
            "no acceleration along the path there; widen the bounds or change the path",
            s=dyn.s[k], pose=dyn.q[k], index=k)
    return np.where(zero, 0.0, x), None


def _samples(path: Path, mech: Mechanism, law: PhasePlaneLaw, check: int, k0: int, k1: int) -> PathSamples:
    """The motion at ``check + 1`` points (both ends) of each grid interval k0..k1 - 1, each with its own sddot."""
    s = law.gridpoints
    j = np.arange(check + 1) / check
    k = np.repeat(np.arange(k0, k1), check + 1)
    lo, hi = s[k0:k1], s[k0 + 1:k1 + 1]
    sf = np.minimum(lo[:, None] + j[None, :] * (hi - lo)[:, None], hi[:, None]).reshape(-1)
    x, u = law.at_s(sf, k)
    q, dq, ddq = path.derivatives(sf)
    sd = np.sqrt(x)
    qd, qdd = dq * sd[:, None], dq * u[:, None] + ddq * x[:, None]
    J = mech.state(q, qd, qdd, base=False).J
    return PathSamples(s=sf, q=q, dq=dq, ddq=ddq, x=x, u=u, qd=qd, qdd=qdd, J=J, mechanism=mech)


def _relative_slack(rows: ForceRows, gamma: NDArray, k: slice, x: NDArray, u: NDArray) -> NDArray:
    """Facet slack of the gridpoint rows k (M of them) with right-hand sides gamma (K + 1, 12) at x, u (M,),
    relative to each facet's half-width: (M, 12)."""
    slack = gamma[k] - rows.alpha[k] * u[:, None] - rows.beta[k] * x[:, None]
    return slack / _facet_size(rows.half_width[k])


def _facet_size(h: NDArray) -> NDArray:
    """The half-widths h (M, 12) with degenerate facets raised to 1e-12 of the zonotope's size."""
    return np.maximum(h, 1e-12 * np.maximum(h.max(axis=1, keepdims=True), 1e-300))


def _quadratic_min(r0: NDArray, rm: NDArray, r1: NDArray) -> NDArray:
    """Smallest value on [0, 1] of the quadratic through (0, r0), (1/2, rm), (1, r1), elementwise."""
    B = 4.0 * rm - 3.0 * r0 - r1
    C = 2.0 * (r0 + r1) - 4.0 * rm
    lo = np.minimum(np.minimum(r0, r1), rm)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -B / (2.0 * C)
        vertex = r0 - B * B / (4.0 * C)
    inside = (C > 0) & (t > 0) & (t < 1)
    return np.where(inside, np.minimum(vertex, lo), lo)


def _midpoint_rows(path: Path, mech: Mechanism, s: NDArray, split: ForceSplit) -> ForceRows:
    """The force rows of ``split`` at the midpoints of the grid intervals of ``s`` (K of them), in one evaluation
    (:func:`~.rows.path_rows`; they depend on the path alone, not on the law)."""
    return path_rows(path, mech, 0.5 * (s[:-1] + s[1:]), force=ForceConstraint.of_split(split))[1]


def _force_excess(path: Path, mech: Mechanism, law: PhasePlaneLaw, rows: ForceRows, split: ForceSplit, *,
                  mid: ForceRows | None = None) -> float:
    """Largest excess of tau over the feasible-force zonotope between the gridpoints, relative to the
    half-width of the zonotope along the facet: the fraction by which the force ranges would have to grow
    about their centres for tau to lie within them.

    On interval k the motion has the constant sddot u_k and ``x(s) = x_k + 2 u_k (s - s_k)``, so each
    facet's slack ``gamma - alpha u - beta x`` is a smooth function of s there (the dynamics and the
    facet normals are smooth along the path; the law switches only at gridpoints). Its values at both
    ends come from the gridpoint rows with the interval's own u (no evaluation: the interpolation scheme
    keeps them >= 0); the rows at the midpoints (``mid``, :func:`_midpoint_rows`, made here if not given)
    with the interval's u and x there give the third value (tau is affine in u and x along the path), and
    the smallest value of the quadratic through the three is the interval's worst slack, exact to third
    order in the interval's length (a midpoint check alone misses a violation next to an end that is active).
    """
    u, x, gamma = law.u, law.x, rows.gamma(0.0)
    s = law.gridpoints
    if mid is None:
        mid = _midpoint_rows(path, mech, s, split)
    xm, um = law.at_s(0.5 * (s[:-1] + s[1:]), np.arange(len(u)))
    fast = force_excess((rows.alpha, rows.beta, gamma, rows.half_width),
                        (mid.alpha, mid.beta, mid.gamma(0.0), mid.half_width), x=x, u=u, xm=xm, um=um,
                        compiled=mech.compiled)
    if fast is not None:
        return fast
    r0 = _relative_slack(rows, gamma, slice(None, -1), x[:-1], u)
    r1 = _relative_slack(rows, gamma, slice(1, None), x[1:], u)
    rm = _relative_slack(mid, mid.gamma(0.0), slice(None), xm, um)
    return float(max(-_quadratic_min(r0, rm, r1).min(), 0.0))


def _verify(path: Path, mech: Mechanism, law: PhasePlaneLaw, split: ForceSplit, constraints: tuple[Constraint, ...],
            check: int, bar: Any, rows: ForceRows, mid: ForceRows) -> tuple[float, str]:
    """Largest excess over every bound between the gridpoints (relative to each bound), and whose it is.

    The force bounds: see :func:`_force_excess` (``mid`` the rows at the K midpoints). The
    constraint objects measure their own excess at ``check + 1`` points of every grid interval (both
    ends included), each with the interval's own acceleration, in chunks of at most
    :data:`VERIFY_CHUNK` samples (sampled only when there are any).
    """
    K = len(law.gridpoints) - 1
    worst, whose = _force_excess(path, mech, law, rows, split, mid=mid), "force"
    if not constraints:
        bar.update(K)
        return worst, whose
    step = max(1, VERIFY_CHUNK // (check + 1))
    for k0 in range(0, K, step):
        k1 = min(K, k0 + step)
        smp = _samples(path, mech, law, check, k0, k1)
        for c in constraints:
            e = c.excess(smp)
            if e > worst:
                worst, whose = e, c.name
        bar.update(k1 - k0)
    return max(worst, 0.0), whose


def _constraints(constraints: Iterable[Constraint]) -> tuple[Constraint, ...]:
    if isinstance(constraints, Constraint):
        constraints = (constraints,)
    out = tuple(constraints)
    for c in out:
        if not isinstance(c, Constraint):
            raise InputError(f"constraints must be Constraint objects (ActuatorSpeed, ActuatorAcceleration, "
                             f"PlatformSpeed, PathConstraint), got {type(c).__name__}; the force bounds go in split=")
    return out


def _finite_split(split: SplitLike, constraints: Sequence[Constraint] = ()) -> ForceSplit:
    fs = as_split(split)
    if not fs.respects_bounds:  # a motion planned for some split within the bounds would leave them
        raise InputError(f"split method {fs.method!r} ignores the force bounds: the motion is planned for some "
                         f"split within them, and {fs.method}'s forces would leave them; use "
                         "ForceSplit('exact', ...) (or max-margin, min-max, qp:<solver>)")
    if fs.drives is not None and not any(c.bounds_drives for c in constraints):
        raise InputError("split has drives=, which this planner does not bound (it bounds fmin..fmax only): "
                         "plan within the drives' torque-speed limits with rpm_casadi.topp.drive_time_optimal(path, "
                         "mech, drives, split=...), or drop drives= from the split")
    if not fs.finite:
        raise InputError(f"the time-optimal parametrisation needs finite force bounds on every actuator in split= "
                         f"(bounds beyond {ForceSplit.INFINITE:g} in magnitude count as infinite), got "
                         f"fmin = {list(fs.fmin)}, fmax = {list(fs.fmax)}: e.g. "
                         "split=ForceSplit('exact', fmin=-3, fmax=3)")
    return fs


def _check_options(path: Path, scheme: str, check: int, max_iterations: int, x_cap: float) -> None:
    if scheme not in ("interpolation", "collocation"):
        raise InputError(f"scheme must be 'interpolation' or 'collocation', got {scheme!r}")
    if not isinstance(path, Path):
        raise InputError(f"path must be a Path (SegmentPath, SplinePath), got {type(path).__name__}")
    for name, v in (("check", check), ("max_iterations", max_iterations)):
        if isinstance(v, bool) or not (isinstance(v, (int, np.integer)) and v >= 1):
            raise InputError(f"{name} must be a positive integer, got {v!r}")
    if not (x_cap > 0 and math.isfinite(x_cap)):
        raise InputError(f"x_cap must be a positive finite number, got {x_cap!r}")


def _check_mvc(problem: _Problem, v0: float, v1: float, dyn: PathDynamics, mech: Mechanism) -> None:
    """EndSpeedError where sd_start or sd_end lies above the maximum-velocity curve at its end."""
    for (end, v, k), mvc in zip((("start", v0, 0), ("end", v1, len(dyn.s) - 1)), problem.mvc_ends(), strict=True):
        if v * v > mvc * (1 + END_TOL):
            top = math.sqrt(mvc)
            raise EndSpeedError(
                f"sd_{end} = {v:.6g} 1/s is above the maximum-velocity curve at the {end} (s = {dyn.s[k]:g}, "
                f"{_pose(mech, dyn.q[k])}): at that speed no acceleration keeps the bounds; at most {top:.6g} 1/s "
                f"({v - top:.3g} 1/s less)", s=dyn.s[k], pose=dyn.q[k], index=k, end=end, given=v, largest=top)


def largest_end(st: StageRows, ds: NDArray, S: NDArray, x_start: float, x_cap: float) -> float:
    """The largest x = sdot^2 [1/s^2] at the last gridpoint reachable from x_start: the forward pass with a free end."""
    free = backward_pass(st, ds, S, x_end=x_cap)
    return float(forward_pass(st, ds, free, x_start=min(x_start, float(free[0])))[-1])


def _meet_ends(x: NDArray, hi: NDArray, x_start: float, x_end: float, problem: _Problem, shrink: float,
               dyn: PathDynamics, mech: Mechanism) -> NDArray:
    """x with its ends set to x_start and x_end, or EndSpeedError if either is out of reach.

    The start must lie in the controllable set ``[0, hi_0]``; the forward pass from it must reach
    x_end (it stops at ``hi_K = x_end`` when it can, below when it cannot).
    """
    v0, v1 = math.sqrt(x_start), math.sqrt(x_end)
    offset, last = 0, len(x) - 1
    if x_start > hi[0] * (1 + END_TOL):
        top = math.sqrt(hi[0])
        raise EndSpeedError(
            f"the start speed {v0:.6g} 1/s at s = {dyn.s[offset]:.6g} ({_pose(mech, dyn.q[offset])}) is too fast: "
            f"from it the motion cannot slow down to the end speed {v1:.6g} 1/s by the end within the bounds; the "
            f"largest feasible start speed is {top:.6g} 1/s ({v0 - top:.3g} 1/s less)",
            s=dyn.s[offset], pose=dyn.q[offset], index=offset, end="start", given=v0, largest=top)
    if x[-1] < x_end * (1 - END_TOL):
        st, S = problem.stages(shrink)
        top = min(math.sqrt(largest_end(st, problem.ds, S, x_start, problem.x_cap)), v1)
        raise EndSpeedError(
            f"the end speed {v1:.6g} 1/s at s = {dyn.s[last]:.6g} ({_pose(mech, dyn.q[last])}) cannot be reached: "
            f"starting at {v0:.6g} 1/s the fastest the motion can arrive within the bounds is {top:.6g} 1/s "
            f"({v1 - top:.3g} 1/s short)", s=dyn.s[last], pose=dyn.q[last], index=last, end="end", given=v1,
            largest=top)
    x = x.copy()
    x[0], x[-1] = x_start, x_end
    return x


def _solve_once(problem: _Problem, shrink: float, x_start: float, x_end: float, dyn: PathDynamics, mech: Mechanism,
                whose: str) -> tuple[NDArray, NDArray]:
    """One solve at ``shrink``: x and hi; the errors of an infeasible start, end or standstill (a
    SolverError asking for more gridpoints when only the shrink made it so)."""
    x, hi, _ = problem.solve(shrink, x_start=x_start, x_end=x_end)
    try:
        x = _meet_ends(x, hi, x_start, x_end, problem, shrink, dyn, mech)
    except EndSpeedError as exc:
        if shrink == 0.0:
            raise
        raise _coarse(len(dyn.s), shrink, whose, exc) from exc
    x, stuck = _stuck(x, dyn, mech)
    if stuck is not None:
        if shrink == 0.0:
            raise stuck
        raise _coarse(len(dyn.s), shrink, whose, stuck)
    return x, hi


def _coarse(grid_size: int, shrink: float, whose: str, exc: Exception | None = None) -> SolverError:
    cause = f" ({' '.join(str(exc).split())})" if exc is not None else ""
    return SolverError(f"the grid of {grid_size} gridpoints is too coarse for this path: between the gridpoints the "
                       f"{whose} bounds are exceeded, and shrinking every bound by {shrink:.3g} to make up for it "
                       f"leaves no motion{cause}; use more gridpoints (grid=)")


def time_optimal(path: Path, mech: Mechanism | str, *, split: SplitLike,
                 constraints: Iterable[Constraint] = (), grid: int | ArrayLike = DEFAULT_GRID,
                 progress: bool = False, scheme: str = "interpolation", verify: bool = True, check: int = 8,
                 max_iterations: int = 8, x_cap: float = X_CAP, t0: float = 0.0, params: Any = None,
                 compiled: bool | None = None, sd_start: float = 0.0, sd_end: float = 0.0,
                 reserve: float = 0.0) -> TimeOptimalMotion:
    """The fastest motion along ``path`` (rest to rest by default) with some split of the forces within the bounds.

    Time-optimal path parametrisation by reachability analysis (TOPP-RA), with the exact
    condition of a redundantly actuated mechanism: at every instant some split F with
    ``fmin <= F <= fmax`` gives ``J^T F = tau(q, qd, qdd)``, i.e. tau lies in the
    feasible-force zonotope (12 facets, linear in ``(sddot, sdot^2)``), and every constraint
    object's rows hold. Each step of the backward and forward passes is a two-variable LP
    solved exactly in closed form.

    Parameters
    ----------
    path : Path
        ``q(s)``, s in [0, 1], in the mode's coordinates (:class:`SegmentPath`, :class:`SplinePath`).
    mech : Mechanism, or a mode name / Mode
        A 3-DOF operation mode (1R2T or 2R1T). A name builds ``Mechanism(mode, params, compiled=compiled)``.
    split : ForceSplit (or a method name, which has no bounds and is refused)
        Its finite bounds ``fmin``, ``fmax`` [N, N, N, N m] are the feasibility condition; its
        method is kept in the result (:attr:`TimeOptimalMotion.split`) to split the output forces.
    constraints : iterable of Constraint
        :class:`ActuatorSpeed`, :class:`ActuatorAcceleration`, :class:`PlatformSpeed`,
        :class:`PathConstraint` or a user's :class:`Constraint`; each must admit rest.
    grid : int or array
        Number of gridpoints (default 1000, both ends included; :data:`MIN_GRID` to
        :data:`MAX_GRID`), or the gridpoints.
    progress : bool
        Draw a progress bar of the passes and the verification (on a terminal only).
    scheme : str
        ``interpolation`` (default): the bounds hold at both ends of every interval
        with that interval's constant sddot; ``collocation``: only at its start (faster,
        relies on the verification's shrinking more).
    verify : bool
        Check the force bounds between the gridpoints (the facet slacks at both ends of every
        interval and at its midpoint, one batched evaluation) and every other constraint at
        ``check + 1`` points of every interval and, where they are exceeded, shrink every bound internally and
        solve again (up to ``max_iterations`` solves). The amount is reported as ``shrink``.
    x_cap : float [1/s^2]
        Cap on ``sdot^2`` where no bound limits it.
    t0 : float [s]
        Start time of the motion.
    params, compiled :
        For a mechanism given by name.
    sd_start, sd_end : float [1/s]
        The path speeds sdot at s = 0 and s = 1 (default 0: at rest), finite and >= 0. The
        start speed must lie in the controllable set (from it the end speed can still be
        reached within the bounds), the end speed in the set the forward pass reaches from the
        start speed; both below the maximum-velocity curve.
    reserve : float
        Fraction in [0, 1) of every bound kept free for feedback: the force bounds are those of
        ``split.reserved(reserve)`` (a box shrinks about its centre), and every constraint
        is replaced by ``constraint.reserved(reserve)`` (:class:`ActuatorAcceleration` bounds
        scaled by ``1 - reserve``, :class:`~rpm_casadi.topp.DriveLimits` peak torques derated;
        speed bounds and :class:`PathConstraint` rows stay: a feedback correction needs force,
        not speed). The motion keeps to these; ``split`` as given is kept for splitting its forces.

    Returns
    -------
    TimeOptimalMotion

    Raises
    ------
    InfeasibleError
        The static load alone breaks the bounds at some gridpoint, a constraint excludes
        rest, or the path cannot be left from rest (or a point passed); carries the first
        such ``s`` and ``pose``. :class:`EndSpeedError` (a subclass) when ``sd_start`` or
        ``sd_end`` is not feasible: ``end`` says which, ``largest`` the largest feasible value.
    SolverError
        The grid is too coarse: the bounds are exceeded between gridpoints and shrinking
        them leaves no motion (a finer grid solves it).
    InputError
        Infinite or bad bounds, a bad grid (too few or too many gridpoints), a path in another mode,
        a negative or non-finite speed, a reserve outside [0, 1).
    WorkspaceError, SingularityError
        The path leaves the workspace or passes a singular pose.
    """
    _check_options(path, scheme, check, max_iterations, x_cap)
    given = _constraints(constraints)
    fs = _finite_split(split, given)
    r = check_reserve(reserve)
    plan = fs.reserved(r)
    cons = tuple(c.reserved(r) for c in given)
    v0, v1 = check_speed("sd_start", sd_start), check_speed("sd_end", sd_end)
    x_start, x_end = v0 * v0, v1 * v1
    s = check_grid(grid)
    mech = path_mechanism(mech, path, params=params, compiled=compiled)
    ds = np.diff(s)
    K = len(ds)

    t1 = time.perf_counter()
    force = ForceConstraint.of_split(plan)
    mid: ForceRows | None = None  # the force rows at the midpoints, for the verification
    if verify:
        dyn, rows, mid = path_rows_and_midpoints(path, mech, s, force=force)
    else:
        dyn, rows = path_rows(path, mech, s, force=force)
    general = [c.rows(dyn, mech) for c in cons]
    problem = _Problem(rows, general, ds, scheme=scheme, x_cap=x_cap, compiled=mech.compiled)
    t_rows = time.perf_counter() - t1 - dyn.eval_time  # the fused evaluation counts as dynamics
    _check_rest(problem, cons, general, 0.0, dyn, mech)
    if x_start or x_end:
        _check_mvc(problem, v0, v1, dyn, mech)
    shrink, iterations, excess, whose = 0.0, 0, None, "force"
    t_reach = t_verify = 0.0
    while True:
        iterations += 1
        if shrink > 0 and float(problem.force.static_margin(shrink).min()) < -STATIC_TOL:
            raise _coarse(len(s), shrink, whose)
        with progress_bar(3 * K if verify else 2 * K, desc=f"time-optimal solve {iterations}", progress=progress,
                          unit="stage") as bar:
            t1 = time.perf_counter()
            x, hi = _solve_once(problem, shrink, x_start, x_end, dyn, mech, whose)
            bar.update(2 * K)
            t2 = time.perf_counter()
            t_reach += t2 - t1
            law = PhasePlaneLaw.of_profile(s, x)
            if not verify:
                break
            if mid is None:
                mid = _midpoint_rows(path, mech, s, plan)
            excess, whose = _verify(path, mech, law, plan, cons, check, bar, rows, mid)
            t_verify += time.perf_counter() - t2
        if excess <= VERIFY_TOL:
            break
        if iterations >= max_iterations:
            raise SolverError(f"the {whose} bounds between gridpoints are still exceeded by {excess:.3g} of their size "
                              f"after {iterations} solves (bounds shrunk by {shrink:.3g}); use more gridpoints")
        shrink = min(shrink + 2.5 * excess + 1e-9, 0.5)
        LOG.info("time-optimal: the %s bounds are exceeded by %.3g between gridpoints; solving again with every "
                 "bound shrunk by %.3g", whose, excess, shrink)

    return TimeOptimalMotion(
        path, law, mech, t0=t0, split=fs, constraints=given, controllable=hi, shrink=shrink, max_excess=excess,
        iterations=iterations, scheme=scheme, dynamics=dyn,
        timings={"dynamics": dyn.eval_time, "constraints": t_rows, "reachability": t_reach, "verification": t_verify},
        rows=rows, general=general, reserve=r,
        retime_data=RetimeData(problem=problem, split=plan, force=force, constraints=cons, shrink=shrink),
    )
