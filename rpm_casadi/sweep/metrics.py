"""The metrics a sweep computes per design: a registry of named metrics and their columns.

===============  ==========================================================================
metric           columns [unit]
===============  ==========================================================================
``peak-force``   ``peak_f1`` .. ``peak_f4`` [N, N, N, N m]: the largest |f_i| along the task's
                 motions, split by ``method`` (default ``pinv``); a bounded method that finds no
                 split within ``fmin``..``fmax`` at some sample makes the design infeasible
``time-optimal`` ``time_optimal_duration`` [s]: the sum over the task's segments of the
                 duration of :func:`~rpm_casadi.time_optimal` within ``fmin``..``fmax``
``dme``          ``dme_1r2t_omega_T_mean``, ``dme_1r2t_omega_T_max``, ``dme_2r1t_omega_R_mean``,
                 ``dme_2r1t_omega_R_max``, ``dme_2r1t_omega_T_mean``, ``dme_2r1t_omega_T_max`` [-]
                 over the valid cells of the default maps (:func:`~rpm_casadi.dme_map`;
                 1 is isotropic, lower is better), ``dme_valid_fraction`` [-] of both maps' cells
``capability``   ``cap_feasible_fraction`` [-], ``cap_margin_min`` [N, N m]: force-capability map
                 statistics (:func:`rpm_casadi.capability_map` of both modes)
===============  ==========================================================================

A metric is a :class:`Metric` (name, columns, the sense in which each column is better,
an ``evaluate(context) -> {column: value}`` on a :class:`MetricContext`);
:func:`register_metric` adds one. A metric that fails raises one of the package's errors,
which the sweep turns into the row's status.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..analysis.maps import dme_map
from ..description.modes import OPERATION_MODES
from ..distribution.force_split import ForceSplit
from ..errors import InfeasibleError, InputError
from ..force_capability.maps import capability_map
from ..mechanism import distribute_state
from ..topp import DEFAULT_GRID, time_optimal

if TYPE_CHECKING:
    from ..description.parameters import Parameters
    from ..trajectories.trajectory import Trajectory
    from .evaluator import ParametricMechanism
    from .task import Task

__all__ = ["METRICS", "Metric", "MetricContext", "metric_columns", "register_metric", "resolve_metrics"]

#: How to give the bounds a metric needs.
BOUNDS_HINT = "give fmin and fmax (split=ForceSplit(fmin=..., fmax=...); --fmin, --fmax)"


class MetricContext(Protocol):
    """What a metric sees of one design: its parameters, the task and the sweep's options (SI units)."""

    params: Parameters
    task: Task
    method: str
    weights: tuple | None
    fmin: tuple | None
    fmax: tuple | None
    topp_grid: int | None
    dme_grid: int
    bounded: bool

    def mechanism(self, mode: str) -> ParametricMechanism:
        """The design's mechanism in ``mode`` (made once per design and mode)."""
        ...

    def trajectories(self) -> list[Trajectory]:
        """The task's motions, sampled at the sweep's rate."""
        ...


@dataclass(frozen=True)
class Metric:
    """A sweep metric.

    Attributes
    ----------
    name : str                 as ``--metrics`` names it
    columns : tuple of str     the table columns it fills
    better : tuple of str      per column ``"min"`` or ``"max"``: which value is the best design
    evaluate : callable        ``evaluate(context) -> {column: float}`` (raises the package's errors)
    needs_bounds : bool        needs finite ``fmin`` and ``fmax``
    unavailable : callable     ``() -> reason or None``: why it cannot run in this installation
    """

    name: str
    columns: tuple[str, ...]
    better: tuple[str, ...]
    evaluate: Callable[[MetricContext], dict[str, float]]
    needs_bounds: bool = False
    unavailable: Callable[[], str | None] = field(default=lambda: None)


#: The metrics by name, in the order their columns appear.
METRICS: dict[str, Metric] = {}


def register_metric(metric: Metric) -> Metric:
    """Add (or replace) a metric of the registry."""
    if len(metric.columns) != len(metric.better) or any(b not in ("min", "max") for b in metric.better):
        raise ValueError(f"metric {metric.name}: one 'min' or 'max' per column")
    METRICS[metric.name] = metric
    return metric


def resolve_metrics(names: str | Iterable[str], *, bounds: bool) -> list[Metric]:
    """The metrics named (a list or a comma-separated string), checked: known, available, bounds given."""
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",") if n.strip()]
    names = list(dict.fromkeys(names))
    if not names:
        raise InputError(f"name at least one metric: {', '.join(METRICS)}")
    out = []
    for n in names:
        m = METRICS.get(n)
        if m is None:
            raise InputError(f"unknown metric {n!r}; the metrics are {', '.join(METRICS)}")
        why = m.unavailable()
        if why:
            raise InputError(f"metric {n} is not available: {why}")
        if m.needs_bounds and not bounds:
            raise InputError(f"metric {n} needs finite force bounds: "
                         + BOUNDS_HINT)
        out.append(m)
    return out


def metric_columns(metrics: list[Metric]) -> list[str]:
    """The columns of the metrics, in order."""
    return [c for m in metrics for c in m.columns]


# -- peak-force ------------------------------------------------------------------------
def _peak_force(ctx: MetricContext) -> dict[str, float]:
    peaks = np.zeros(4)
    for traj in ctx.trajectories():
        mech = ctx.mechanism(traj.mode.name)
        st = mech.state(traj.q, traj.qd, traj.qdd)
        split = ForceSplit(ctx.method, weights=ctx.weights, fmin=ctx.fmin, fmax=ctx.fmax)
        dist = distribute_state(st, split=split, compiled=mech.compiled)
        # A split that respects the bounds but finds none within them: the design fails (pinv and
        # zero-reaction ignore the bounds; their peaks are reported as they are).
        if ctx.bounded and split.respects_bounds and not np.all(dist.feasible):
            k = int(np.argmin(dist.feasible))
            raise InfeasibleError(f"the {ctx.method} forces leave fmin..fmax along the {traj.mode.name} motion "
                                  f"at t = {traj.t[k]:.6g} s", s=float(traj.t[k]), pose=traj.q[k], index=k)
        peaks = np.maximum(peaks, np.max(np.abs(dist.F), axis=0))
    return {f"peak_f{i + 1}": float(peaks[i]) for i in range(4)}


register_metric(Metric("peak-force", tuple(f"peak_f{i}" for i in range(1, 5)), ("min",) * 4, _peak_force))


# -- time-optimal ----------------------------------------------------------------------
def _time_optimal(ctx: MetricContext) -> dict[str, float]:
    if ctx.fmin is None or ctx.fmax is None:
        raise InputError("metric time-optimal needs finite force bounds: "
                         + BOUNDS_HINT)
    grid = DEFAULT_GRID if ctx.topp_grid is None else ctx.topp_grid
    total = 0.0
    for path in ctx.task.paths():
        assert path.mode is not None  # Task.paths gives every path the mode of its segment
        total += time_optimal(path, ctx.mechanism(path.mode), split=ForceSplit("exact", fmin=ctx.fmin, fmax=ctx.fmax),
                              grid=grid).duration
    return {"time_optimal_duration": float(total)}


register_metric(Metric("time-optimal", ("time_optimal_duration",), ("min",), _time_optimal, needs_bounds=True))


# -- dme -------------------------------------------------------------------------------
_DME_STATS = (("1R2T", "omega_T"), ("2R1T", "omega_R"), ("2R1T", "omega_T"))


def _dme(ctx: MetricContext) -> dict[str, float]:
    maps = {m: dme_map(m, grid=ctx.dme_grid, params=ctx.params, function=ctx.mechanism(m).dme_function())
            for m in OPERATION_MODES}
    out: dict[str, float] = {}
    for mode, name in _DME_STATS:
        values = maps[mode].field(name)
        finite = values[np.isfinite(values)]
        slug = mode.lower()
        out[f"dme_{slug}_{name}_mean"] = float(finite.mean())
        out[f"dme_{slug}_{name}_max"] = float(finite.max())
    cells = sum(m.counts()["total"] for m in maps.values())
    out["dme_valid_fraction"] = sum(m.counts()["valid"] for m in maps.values()) / cells
    return out


_DME_COLUMNS = tuple(f"dme_{m.lower()}_{n}_{s}" for m, n in _DME_STATS for s in ("mean", "max"))
register_metric(Metric("dme", _DME_COLUMNS + ("dme_valid_fraction",), ("min",) * len(_DME_COLUMNS) + ("max",),
                       _dme))


# -- capability ------------------------------------------------------------------------
def _capability(ctx: MetricContext) -> dict[str, float]:
    """Force-capability map statistics over both modes' maps (the grids of ``dme``, ``--dme-grid``).

    ``cap_feasible_fraction``: share of the cells within reach and the limits where the static
    load can be split within the bounds; ``cap_margin_min``: the smallest static capacity
    margin over those cells [N, N m mixed], negative where a cell is infeasible.
    """
    if ctx.fmin is None or ctx.fmax is None:
        raise InputError("metric capability needs finite force bounds: "
                         + BOUNDS_HINT)
    feasible = reachable = 0
    margins = []
    for mode in OPERATION_MODES:
        cmap = capability_map(mode, split=ForceSplit(fmin=ctx.fmin, fmax=ctx.fmax), params=ctx.params,
                              grid=ctx.dme_grid)
        counts = cmap.counts()
        feasible += counts["feasible"]
        reachable += counts["reachable"]
        m = cmap.values("margin")
        margins.append(float(np.nanmin(m)) if np.isfinite(m).any() else np.nan)
    if reachable == 0:
        raise InfeasibleError("no cell of the capability maps is within reach and the limits", s=0.0, pose=())
    return {"cap_feasible_fraction": feasible / reachable, "cap_margin_min": float(np.nanmin(margins))}


register_metric(Metric("capability", ("cap_feasible_fraction", "cap_margin_min"), ("max", "max"), _capability,
                       needs_bounds=True))
