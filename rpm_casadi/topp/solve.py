"""The time-optimal motion along a path: :func:`time_optimal` and :class:`TimeOptimalMotion`."""

from __future__ import annotations

import functools
import time

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..distribution.force_split import ForceSplit
from ..errors import InfeasibleError, InputError, SolverError
from ..mechanism import Mechanism, distribute_state
from ..trajectories.laws import PhasePlaneLaw
from ..trajectories.motion import Motion
from ..trajectories.paths import Path
from .constraints import ForceConstraint, ForceRows, SpeedConstraint
from .dynamics import PathDynamics, as_mechanism, path_dynamics
from .reachability import (
    backward_pass,
    forward_pass,
    max_velocity_curve,
    stage_rows,
    static_bounds,
)

__all__ = ["DEFAULT_GRID", "TimeOptimalMotion", "time_optimal"]

#: Default number of gridpoints.
DEFAULT_GRID = 1000
#: The static load may be outside Z by this much (relative to the zonotope's size) and count as on its boundary.
STATIC_TOL = 1e-9
#: Force excess (relative to each actuator's range) the verification accepts: rounding.
VERIFY_TOL = 1e-9
#: A constraint counts as active (saturated) within this fraction of the zonotope's size, or of vmax^2.
ACTIVE_TOL = 1e-6
#: x = sdot^2 [1/s^2] below this (or below 1e-12 of the largest x) counts as standing still.
X_ZERO = 1e-24
#: Default cap on x = sdot^2 [1/s^2] where no bound limits the speed.
X_CAP = 1e12


def _gridpoints(grid) -> NDArray:
    if isinstance(grid, (int, np.integer)):
        if grid < 2:
            raise InputError(f"grid must be at least 2 gridpoints, got {grid}")
        return np.linspace(0.0, 1.0, int(grid))
    s = np.asarray(grid, dtype=float).reshape(-1)
    if s.size < 2 or not np.all(np.isfinite(s)) or s[0] != 0.0 or s[-1] != 1.0 or np.any(np.diff(s) <= 0):
        raise InputError("grid must be a number of gridpoints (>= 2) or gridpoints increasing strictly from 0 to 1")
    return s


def _pose(mech: Mechanism, q: NDArray) -> str:
    return ", ".join(f"{c}={v:.6g}" for c, v in zip(mech.mode.coordinates, q, strict=False))


class TimeOptimalMotion(Motion):
    """The fastest rest-to-rest motion along a path within the force (and speed) bounds.

    A :class:`~rpm_casadi.trajectories.Motion` (``duration``, ``s(t)``, ``sdot(t)``,
    ``sddot(t)``, ``evaluate(t)``, ``sample(rate)``) whose law is a
    :class:`~rpm_casadi.trajectories.PhasePlaneLaw`, plus the solution's data.

    Attributes
    ----------
    mechanism : Mechanism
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
        Actuators at their speed bound.
    mvc, sdot_mvc : array, shape (K + 1,)
        The maximum-velocity curve (x = sdot^2 and sdot) for the phase-plane figure.
    fmin, fmax : array, shape (4,)            the bounds asked for
    vmax : array, shape (4,) or None
    shrink : float
        Fraction by which every range (and vmax) was shrunk about its centre so that
        the forces between gridpoints stay within the bounds asked for (0 if none was needed).
    max_excess : float or None
        Largest force excess found by the verification, relative to each actuator's
        range (<= VERIFY_TOL), None without verification.
    iterations : int                           solves done (1 + shrink steps)
    scheme : str                               ``interpolation`` or ``collocation``
    timings : dict [s]
        ``dynamics`` (path and model along the gridpoints), ``constraints`` (facet rows),
        ``reachability`` (all solves), ``verification``.
    dynamics : PathDynamics
    """

    def __init__(self, path: Path, law: PhasePlaneLaw, mechanism: Mechanism, t0: float, *, controllable: NDArray,
                 fmin: NDArray, fmax: NDArray, vmax: NDArray | None, shrink: float, max_excess: float | None,
                 iterations: int, scheme: str, dynamics: PathDynamics, timings: dict, rows: ForceRows,
                 x_speed_bounds: NDArray):
        super().__init__(path, law, t0=t0, mode=mechanism.mode.name)
        self.law: PhasePlaneLaw = law
        self.mechanism = mechanism
        self.controllable = controllable
        self.fmin, self.fmax, self.vmax = fmin, fmax, vmax
        self.shrink, self.max_excess, self.iterations = shrink, max_excess, iterations
        self.scheme, self.dynamics, self.timings = scheme, dynamics, timings
        self._rows, self._x_speed_bounds = rows, x_speed_bounds

    @property
    def gridpoints(self) -> NDArray:
        return self.law.gridpoints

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

    @functools.cached_property
    def speed_saturated(self) -> NDArray:
        """Actuators at their speed bound at each gridpoint, (K + 1, 4) bool."""
        xb = (1 - self.shrink) ** 2 * self._x_speed_bounds
        return (self.x[:, None] >= (1 - ACTIVE_TOL) * xb) & np.isfinite(xb)

    @property
    def mvc(self) -> NDArray:
        """The maximum-velocity curve as ``x = sdot^2`` at the gridpoints (K + 1,); inf where unbounded.

        The largest x at which some acceleration satisfies the (possibly shrunk) bounds
        at that gridpoint: the classic limit curve of the phase plane (s, sdot).
        """
        rows: ForceRows = self._rows
        x_speed = (1 - self.shrink) ** 2 * self._x_speed_bounds.min(axis=1)
        return max_velocity_curve(rows.alpha, rows.beta, np.maximum(rows.gamma(self.shrink), 0.0), x_speed)

    @property
    def sdot_mvc(self) -> NDArray:
        """The maximum-velocity curve as sdot [1/s] at the gridpoints."""
        return np.sqrt(self.mvc)

    def saturated_spans(self, speed: bool = False) -> list[tuple[int, float, float]]:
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


def _solve(rows: ForceRows, shrink: float, ds: NDArray, x_speed: NDArray, scheme: str, x_cap: float,
           dyn: PathDynamics, mech: Mechanism) -> tuple[NDArray, NDArray]:
    margin = rows.static_margin(shrink)
    bad = margin < -STATIC_TOL
    if bad.any():
        k = int(np.argmax(bad))
        extra = "" if shrink == 0 else (f" (with the ranges shrunk by {shrink:.3g} to keep the forces "
                                        "between gridpoints within them)")
        raise InfeasibleError(
            f"the static load alone breaks the force bounds{extra} at path position s = {dyn.s[k]:.6g} "
            f"({_pose(mech, dyn.q[k])}): no split of the forces within fmin..fmax holds the mechanism "
            f"(facet margin {margin[k]:.3g} of the feasible-force set's size); widen the bounds or change the path",
            s=dyn.s[k], pose=dyn.q[k], index=k)
    gamma = np.maximum(rows.gamma(shrink), 0.0)
    st = stage_rows(rows.alpha, rows.beta, gamma, ds, scheme)
    S = static_bounds(st, ds, x_speed[:-1], x_cap)
    hi = backward_pass(st, ds, S)
    x = forward_pass(st, ds, hi)
    zero = x <= max(1e-12 * float(x.max()), X_ZERO)
    stuck = zero[:-1] & zero[1:]
    if stuck.any():
        k = int(np.argmax(stuck))
        what = "the path cannot be left from rest" if k == 0 else "the motion cannot get past this point"
        raise InfeasibleError(
            f"{what} at path position s = {dyn.s[k]:.6g} ({_pose(mech, dyn.q[k])}): the force bounds leave "
            "no acceleration along the path there; widen the bounds or change the path",
            s=dyn.s[k], pose=dyn.q[k], index=k)
    x = np.where(zero, 0.0, x)
    return x, hi


def _verify(path: Path, mech: Mechanism, law: PhasePlaneLaw, lo: NDArray, hi: NDArray, vmax: NDArray | None,
            check: int) -> float:
    """Largest excess of the exact split's forces (and the actuator speeds) over the bounds, relative to each range.

    Checked at ``check + 1`` points of every grid interval (both ends included), each
    with the interval's own acceleration.
    """
    s = law.gridpoints
    K = len(s) - 1
    j = np.arange(check + 1) / check
    k = np.repeat(np.arange(K), check + 1)
    sf = np.minimum(s[:-1, None] + j[None, :] * np.diff(s)[:, None], s[1:, None]).reshape(-1)
    x, u = law.at_s(sf, k)
    q, dq, ddq = path.derivatives(sf)
    sd = np.sqrt(x)
    st = mech.state(q, dq * sd[:, None], dq * u[:, None] + ddq * x[:, None], base=False)
    F = distribute_state(st, split=ForceSplit("exact", fmin=lo, fmax=hi), compiled=mech.compiled).F
    rng = hi - lo
    excess = float(np.max(np.maximum(np.maximum(F - hi, lo - F), 0.0) / rng))
    if vmax is not None:
        v = np.abs(np.einsum("nij,nj->ni", st.J, dq * sd[:, None]))
        excess = max(excess, float(np.max(np.where(np.isfinite(vmax), (v - vmax) / vmax, 0.0))))
    return max(excess, 0.0)


def time_optimal(path: Path, mechanism, fmin: ArrayLike, fmax: ArrayLike, vmax: ArrayLike | None = None,
                 grid: int | ArrayLike = DEFAULT_GRID, *, scheme: str = "interpolation", verify: bool = True,
                 check: int = 8, max_iterations: int = 8, x_cap: float = X_CAP, t0: float = 0.0,
                 params=None, compiled: bool | None = None) -> TimeOptimalMotion:
    """The fastest rest-to-rest motion along ``path`` with every force split within the bounds.

    Time-optimal path parametrisation by reachability analysis (TOPP-RA), with the
    exact condition of a redundantly actuated mechanism: at every instant some split
    F with ``fmin <= F <= fmax`` gives ``J^T F = tau(q, qd, qdd)``, i.e. tau lies in the
    feasible-force zonotope (12 facets, linear in ``(sddot, sdot^2)``). Each step of the
    backward and forward passes is a two-variable LP solved exactly in closed form.

    Parameters
    ----------
    path : Path
        ``q(s)``, s in [0, 1], in the mode's coordinates (:class:`SegmentPath`, :class:`SplinePath`).
    mechanism : Mechanism, or a mode name / Mode
        A 3-DOF operation mode (1R2T or 2R1T). A name builds ``Mechanism(mode, params, compiled=compiled)``.
    fmin, fmax : float or array of 4
        Finite force bounds [N, N, N, N m].
    vmax : float or array of 4, optional
        Actuator speed bounds ``|d_i'| <= vmax_i`` [m/s, m/s, m/s, rad/s]; inf leaves one free.
    grid : int or array
        Number of gridpoints (default 1000, both ends included), or the gridpoints.
    scheme : str
        ``interpolation`` (default): the bounds hold at both ends of every interval
        with that interval's constant sddot; ``collocation``: only at its start (faster,
        relies on the verification's shrinking more).
    verify : bool
        Check the exact split at ``check + 1`` points of every interval and, where the
        forces between gridpoints exceed the bounds, shrink the ranges internally and
        solve again (up to ``max_iterations`` solves). The amount is reported as ``shrink``.
    x_cap : float [1/s^2]
        Cap on ``sdot^2`` where no bound limits it.
    t0 : float [s]
        Start time of the motion.

    Returns
    -------
    TimeOptimalMotion

    Raises
    ------
    InfeasibleError
        The static load alone breaks the bounds at some gridpoint, or the path cannot
        be left from rest (or a point passed); carries the first such ``s`` and ``pose``.
    InputError
        Infinite or bad bounds, a bad grid, a path in another mode.
    WorkspaceError, SingularityError
        The path leaves the workspace or passes a singular pose.
    """
    if scheme not in ("interpolation", "collocation"):
        raise InputError(f"scheme must be 'interpolation' or 'collocation', got {scheme!r}")
    if not isinstance(path, Path):
        raise InputError(f"path must be a Path (SegmentPath, SplinePath), got {type(path).__name__}")
    if not (isinstance(check, (int, np.integer)) and check >= 1):
        raise InputError(f"check must be a positive integer, got {check!r}")
    if not (x_cap > 0 and np.isfinite(x_cap)):
        raise InputError(f"x_cap must be a positive finite number, got {x_cap!r}")
    mech = as_mechanism(mechanism, path, params=params, compiled=compiled)
    force = ForceConstraint(fmin, fmax)
    speed = SpeedConstraint(vmax) if vmax is not None else None
    s = _gridpoints(grid)
    ds = np.diff(s)

    dyn = path_dynamics(path, mech, s)
    t1 = time.perf_counter()
    rows = force.rows(dyn)
    x_speed_bounds = speed.x_bounds(dyn) if speed is not None else np.full((len(s), 4), np.inf)
    t_rows = time.perf_counter() - t1
    shrink, iterations, excess = 0.0, 0, None
    t_reach = t_verify = 0.0
    while True:
        iterations += 1
        x_speed = (1 - shrink) ** 2 * x_speed_bounds.min(axis=1)
        t1 = time.perf_counter()
        x, hi = _solve(rows, shrink, ds, x_speed, scheme, x_cap, dyn, mech)
        law = PhasePlaneLaw(s, x)
        t2 = time.perf_counter()
        t_reach += t2 - t1
        if not verify:
            break
        excess = _verify(path, mech, law, force.fmin, force.fmax, speed.vmax if speed else None, check)
        t_verify += time.perf_counter() - t2
        if excess <= VERIFY_TOL:
            break
        if iterations >= max_iterations:
            raise SolverError(f"the forces between gridpoints still exceed the bounds by {excess:.3g} of their range "
                              f"after {iterations} solves (ranges shrunk by {shrink:.3g}); use more gridpoints")
        shrink = min(shrink + 2.5 * excess + 1e-9, 0.5)

    return TimeOptimalMotion(
        path, law, mech, t0, controllable=hi, fmin=force.fmin, fmax=force.fmax,
        vmax=speed.vmax if speed else None, shrink=shrink, max_excess=excess, iterations=iterations, scheme=scheme,
        dynamics=dyn, timings={"dynamics": dyn.eval_time, "constraints": t_rows, "reachability": t_reach,
                                    "verification": t_verify},
        rows=rows, x_speed_bounds=x_speed_bounds,
    )
