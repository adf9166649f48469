"""Planning on top of the force solve: the shortest feasible duration and a comparison of the methods.

:func:`min_duration` stretches a motion in time until its forces stay within the bounds of a
split (a bisection on the duration); :func:`compare_methods` runs every force-split method on
the same samples and reports peaks, reactions, violations and speed. Both are what the CLI's
``solve --min-duration`` and ``solve --compare-methods`` print.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..description.parameters import Parameters
from ..distribution.force_split import UNWEIGHTED_METHODS, ForceSplit, SplitLike, as_split
from ..errors import InfeasibleError, InputError
from ..trajectories.protocol import MotionLike
from ..trajectories.trajectory import Trajectory
from .distribute import available_methods
from .solution import ForceSolution, solve_trajectories

__all__ = ["MethodComparison", "MinDuration", "compare_methods", "min_duration"]


@dataclass(frozen=True, kw_only=True)
class MinDuration:
    """Result of :func:`min_duration`.

    Attributes
    ----------
    duration : float [s]
        The shortest duration found feasible, a whole multiple of ``resolution``; one
        ``resolution`` less is infeasible (or is zero).
    resolution : float [s]
    solutions : list of ForceSolution
        The forces at ``duration``, one per motion of the built scenario.
    """

    duration: float
    resolution: float
    solutions: list[ForceSolution]


def _motions(built: MotionLike | Sequence[MotionLike]) -> list[MotionLike]:
    if isinstance(built, MotionLike):
        return [built]
    motions = list(built)
    if not motions or not all(isinstance(m, MotionLike) for m in motions):
        raise InputError("min_duration: build(td) must return a motion or a sequence of motions "
                         "(duration, evaluate(t), sample(rate))")
    return motions


def min_duration(build: Callable[[float], MotionLike | Sequence[MotionLike]], *, split: SplitLike,
                 rate: float = 1000.0, start: float = 1.0, resolution: float = 1e-3,
                 max_duration: float = 10_000.0, params: Parameters | None = None,
                 compiled: bool | None = None) -> MinDuration:
    """The shortest duration td for which the motion ``build(td)`` stays within the bounds of ``split``.

    Parameters
    ----------
    build : callable, td [s] -> motion or sequence of motions
        The motion at duration td, e.g. ``rc.paper_scenario`` or
        ``lambda td: rc.QuinticMotion("1R2T", q0, q1, td)``.
    split : ForceSplit or str
        The split and its bounds (at least one finite bound).
    rate : float [Hz]
        Samples per second of each motion.
    start : float [s]
        First duration tried; the search doubles it until feasible, then bisects.
    resolution : float [s]
        The answer is a whole multiple of it.
    max_duration : float [s]
        Longest duration tried.
    params, compiled :
        Of the mechanisms (see :func:`~rpm_casadi.solve_trajectories`).

    Returns
    -------
    MinDuration

    Raises
    ------
    InfeasibleError
        The load at rest (gravity alone, at the poses of ``build(start)``) breaks the bounds, so no
        duration is feasible; or no duration up to ``max_duration`` is.

    Feasibility is taken as monotone in td: slower is never harder (the inertial load scales
    as 1/td^2 at the same poses, the static load does not change).
    """
    sp = as_split(split)
    _check_search(sp, start, resolution, max_duration)

    def solve(k: int) -> list[ForceSolution]:
        trajs = [m.sample(rate) for m in _motions(build(k * resolution))]
        return solve_trajectories(trajs, split=sp, params=params, compiled=compiled)

    _check_static(build(start), rate, sp, params, compiled, start)
    hi = max(1, round(start / resolution))
    top = max(1, math.floor(max_duration / resolution))
    sols = solve(hi)
    while not all(s.all_feasible for s in sols):
        if hi >= top:
            raise InfeasibleError(f"the motion breaks the force bounds at every duration up to {max_duration:g} s",
                                  s=0.0, pose=sols[0].trajectory.q[0])
        hi = min(2 * hi, top)
        sols = solve(hi)
    lo = hi // 2
    while lo >= 1:
        trial = solve(lo)
        if not all(s.all_feasible for s in trial):
            break
        hi, sols, lo = lo, trial, lo // 2
    while hi - lo > 1:
        mid = (lo + hi) // 2
        trial = solve(mid)
        if all(s.all_feasible for s in trial):
            hi, sols = mid, trial
        else:
            lo = mid
    return MinDuration(duration=hi * resolution, resolution=resolution, solutions=sols)


def _check_search(sp: ForceSplit, start: float, resolution: float, max_duration: float) -> None:
    """The arguments of :func:`min_duration`: a bounded split, positive finite times."""
    if not sp.bounded:
        raise InputError("min_duration needs a split with force bounds (fmin and/or fmax)")
    for name, v in (("start", start), ("resolution", resolution), ("max_duration", max_duration)):
        if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise InputError(f"min_duration: {name} must be a positive finite number of seconds, got {v!r}")
    if resolution > max_duration:
        raise InputError("min_duration: resolution must not exceed max_duration")


def _check_static(built: MotionLike | Sequence[MotionLike], rate: float, sp: ForceSplit,
                  params: Parameters | None, compiled: bool | None, td: float) -> None:
    """Raise InfeasibleError where gravity alone, at rest at the poses of the motion, breaks the bounds."""
    trajs = [m.sample(rate) for m in _motions(built)]
    rest = [dataclasses.replace(t, qd=np.zeros_like(t.q), qdd=np.zeros_like(t.q)) for t in trajs]
    for sol, tr in zip(solve_trajectories(rest, split=sp, params=params, compiled=compiled), trajs, strict=True):
        spans = sol.infeasible_spans()
        if spans:
            a, b = spans[0]
            k = int(np.argmin(sol.feasible))
            s = float((tr.t[k] - tr.t[0]) / (tr.t[-1] - tr.t[0])) if tr.t[-1] > tr.t[0] else 0.0
            raise InfeasibleError(
                f"the static load alone (gravity, at rest) breaks the bounds along the path ({tr.mode.name} poses "
                f"of t = {a:.4f}..{b:.4f} s at td = {td:g} s), so no duration is feasible", s=s, pose=tr.q[k])


@dataclass(frozen=True, kw_only=True)
class MethodComparison:
    """One method's row of :func:`compare_methods`.

    Attributes
    ----------
    method : str
    peaks : array, shape (4,) [N, N, N, N m]
        Largest |f_i| over all samples.
    peak_reaction : float [N m]
        Largest finite |reaction| on the reconfigurable joint (NaN if none is finite).
    reaction_inf : int
        Samples with an infinite reaction (the switch configuration, loaded).
    infeasible : int
        Samples whose forces break the bounds.
    seconds_per_sample : float [s]
        Wall time per sample of the whole solve (inverse dynamics included).
    """

    method: str
    peaks: NDArray[np.float64]
    peak_reaction: float
    reaction_inf: int
    infeasible: int
    seconds_per_sample: float


def compare_methods(trajectories: Iterable[Trajectory], *, split: SplitLike = None,
                    methods: Sequence[str] | None = None, params: Parameters | None = None,
                    compiled: bool | None = None) -> list[MethodComparison]:
    """Every force-split method on the same samples: peaks, joint reaction, bound violations, time.

    Parameters
    ----------
    trajectories : iterable of Trajectory
        The samples (e.g. ``rc.paper_scenario(1.0).sample(1000)``).
    split : ForceSplit or str, optional
        Where the weights, the bounds and ``cond_max`` come from (its method is not used);
        the weights go to the methods that use them.
    methods : sequence of str, optional
        Default :func:`~rpm_casadi.mechanism.available_methods`; ``max-margin`` is left out
        unless every bound is finite.
    params, compiled :
        As for :func:`~rpm_casadi.solve_trajectories`.

    Returns
    -------
    list of MethodComparison, one per method run, in the order of ``methods``.
    """
    sp = as_split(split)
    trajs = list(trajectories)
    n = sum(len(t) for t in trajs)
    if n == 0:
        raise InputError("compare_methods needs at least one sample")
    rows = []
    for method in (available_methods() if methods is None else methods):
        if method == "max-margin" and not sp.finite:
            continue
        msp = ForceSplit(method, weights=None if method in UNWEIGHTED_METHODS else sp.weights, fmin=sp.fmin,
                         fmax=sp.fmax, cond_max=sp.cond_max)
        warm = [dataclasses.replace(t, t=t.t[:2], q=t.q[:2], qd=t.qd[:2], qdd=t.qdd[:2]) for t in trajs]
        solve_trajectories(warm, split=msp, params=params, compiled=compiled)  # build the graphs outside the timing
        t0 = time.perf_counter()
        sols = solve_trajectories(trajs, split=msp, params=params, compiled=compiled)
        dt = time.perf_counter() - t0
        F = np.vstack([s.F for s in sols])
        mu = np.concatenate([s.reaction if s.reaction is not None else np.full(len(s.F), np.nan) for s in sols])
        fin = np.isfinite(mu)
        rows.append(MethodComparison(
            method=method, peaks=np.max(np.abs(F), axis=0),
            peak_reaction=float(np.max(np.abs(mu[fin]))) if fin.any() else math.nan,
            reaction_inf=int(np.isinf(mu).sum()), infeasible=sum(int((~s.feasible).sum()) for s in sols),
            seconds_per_sample=dt / n))
    return rows
