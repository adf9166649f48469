"""Running a sweep: in this process, on a local Dask cluster, or on an existing one.

:func:`sweep` is the Python entry point (``rc.sweep``); :func:`run_sweep` returns more
(the axes, the header, where it ran) for the command line. Rows reach the table (and the
CSV, when ``out`` is given) in design order, each chunk as soon as every design before
it is done, so an interrupted sweep keeps a prefix of whole rows that ``resume``
continues.

Execution:

- ``client`` (a ``distributed.Client``) or ``scheduler`` (its address, e.g.
  ``tcp://host:8786``): the designs run on that cluster; its workers need rpm-casadi
  installed (importable) and load the parametric core once each;
- ``workers=N``: a local Dask cluster of N worker processes, started and stopped here;
- neither: this process, one design after the other.

Dask is optional (``pip install 'rpm-casadi[sweep]'``); without it a sweep asked to run
on workers runs in this process and says so.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._version import __version__
from ..backend import wants_compiled
from ..description.parameters import Parameters
from ..distribution.force_split import SplitLike, as_split
from ..errors import InputError
from ..logs import progress_bar
from ..trajectories.paper import PAPER_DURATION
from .design import Evaluator, SweepConfig, evaluate_designs
from .evaluator import sweep_core
from .grid import Axis, Quantity, designs, explicit_values, parse_vary
from .metrics import Metric, metric_columns, resolve_metrics
from .table import SweepWriter, read_sweep_csv, structured_table
from .task import PoseReader, Task, parse_task

if TYPE_CHECKING:
    import pandas as pd
    from distributed import Client, LocalCluster

_LOG = logging.getLogger(__name__)
__all__ = ["DASK_HINT", "Execution", "SweepOptions", "SweepRun", "dask_available", "read_table", "record", "run_sweep",
           "sweep"]

#: A design to evaluate: its index in the grid and its values (one per axis, SI).
Design = tuple[int, tuple]
#: An evaluated design: index, values, metric values (NaN where a metric failed), status.
Result = tuple[int, tuple, list, str]

#: How to get the parallel sweep.
DASK_HINT = "pip install 'rpm-casadi[sweep]'"


def dask_available() -> bool:
    """Whether dask.distributed can be imported."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass
class SweepRun:
    """A finished (or interrupted) sweep.

    Attributes
    ----------
    table : structured array      one row a design: varied keys, metric columns, ``status``
    header : list of str
    axes : list of Axis
    metric_names : list of str
    executor : str                where it ran, in words
    evaluated : int               designs evaluated by this call
    skipped : int                 designs found already in the resumed file
    notes : list of str           things the user should know (e.g. no dask)
    """

    table: np.ndarray
    header: list[str]
    axes: list[Axis]
    metric_names: list[str]
    executor: str
    evaluated: int
    skipped: int
    notes: list[str] = field(default_factory=list)


class _OrderedSink:
    """Collects results that arrive in any order and emits them in design order."""

    def __init__(self, order: list[int], emit: Callable[[list], None]) -> None:
        self.order, self.emit, self.pos = order, emit, 0
        self.pending: dict[int, list] = {}

    def add(self, results: Iterable[Result]) -> None:
        for i, values, metrics, status in results:
            self.pending[i] = [*values, *metrics, status]
        batch = []
        while self.pos < len(self.order) and self.order[self.pos] in self.pending:
            batch.append(self.pending.pop(self.order[self.pos]))
            self.pos += 1
        if batch:
            self.emit(batch)


def _chunks(items: list, size: int) -> list[list]:
    return [items[k:k + size] for k in range(0, len(items), size)]


def _run_serial(config: SweepConfig, todo: list[Design], sink: _OrderedSink) -> None:
    for chunk in _chunks(todo, 1):
        sink.add(evaluate_designs(config, chunk))


def _failed_rows(chunk: list[Design], n_metric: int, exc: BaseException) -> list[Result]:
    text = " ".join(f"{type(exc).__name__}: {exc}".split())
    return [(i, v, [float("nan")] * n_metric, f"failed on the worker: {text}") for i, v in chunk]


def _run_dask(client: Client, config: SweepConfig, todo: list[Design], sink: _OrderedSink, n_metric: int) -> None:
    from distributed import as_completed

    nthreads = max(1, sum(client.nthreads().values()))
    size = max(1, min(16, len(todo) // (4 * nthreads) or 1))
    chunks = _chunks(todo, size)
    cfg = client.scatter(config, broadcast=True)
    futures = {client.submit(evaluate_designs, cfg, chunk, pure=False): chunk for chunk in chunks}
    try:
        for fut in as_completed(list(futures)):
            try:
                rows = fut.result()
            except Exception as exc:  # a worker lost or a bug: those designs get a row saying so
                rows = _failed_rows(futures[fut], n_metric, exc)
            sink.add(rows)
    finally:
        client.cancel(list(futures))


def _workers(client: Client) -> str:
    n = len(client.nthreads())
    return f"{n} worker" if n == 1 else f"{n} workers"


def _local_client(workers: int) -> tuple[Client, LocalCluster]:
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    return Client(cluster), cluster


@dataclass(frozen=True, kw_only=True)
class SweepOptions:
    """How finely and against what every design is evaluated (besides the metrics, task and split).

    Parameters
    ----------
    base : Parameters or mapping, optional
        What is not varied: Parameters, or a mapping of keys of the parameters file (keys left
        out, e.g. inertias, are derived again per design from the varied masses and lengths).
    rate : float [Hz]
        Samples per second of the task's motions (default 1000).
    duration : float [s]
        Duration of each task segment's motion for ``peak-force`` (default 5).
    topp_grid : int, optional
        Gridpoints of ``time-optimal`` (default that of :func:`~rpm_casadi.time_optimal`).
    dme_grid : int
        Points per axis of the maps of ``dme`` and ``capability`` (default 21).
    samples : int, optional
        Draw this many Latin-hypercube designs (``seed``) instead of the full grid.
    seed : int
    compiled : bool, optional
        Run on the compiled parametric core (default: as the environment says).
    """

    base: Parameters | Mapping[str, Any] | None = None
    rate: float = 1000.0
    duration: float = PAPER_DURATION
    topp_grid: int | None = None
    dme_grid: int = 21
    samples: int | None = None
    seed: int = 0
    compiled: bool | None = None


@dataclass(frozen=True, kw_only=True)
class Execution:
    """Where a sweep runs: ``client`` (a ``distributed.Client``), ``scheduler`` (its address, e.g.
    ``tcp://host:8786``), ``workers`` (a local Dask cluster of that many processes, started and
    stopped by the sweep), or none of them: this process."""

    workers: int | None = None
    client: Client | None = None
    scheduler: str | None = None

    def __post_init__(self) -> None:
        w = self.workers
        if w is not None and (isinstance(w, bool) or not isinstance(w, (int, np.integer)) or w < 1):
            raise InputError(f"workers must be a whole number of at least 1, got {w!r}")
        if sum(x is not None for x in (self.workers, self.client, self.scheduler)) > 1:
            raise InputError("give at most one of workers, client and scheduler")


def _bound(values: NDArray, infinite: float) -> tuple[float, ...] | None:
    """A ForceSplit bound as the config's tuple, None where no actuator is bounded."""
    return None if np.all(values == infinite) else tuple(float(v) for v in values)


def _config(vary: Mapping[str, Any] | list[str], metrics: str | Iterable[str], task: str | Task, split: SplitLike,
            options: SweepOptions, quantity: Quantity | None,
            pose: PoseReader | None) -> tuple[SweepConfig, list[Axis], list[Metric]]:
    """The checked configuration, the axes and the metrics (every input error raised here, before any work)."""
    axes = parse_vary(vary, quantity)
    s = as_split(split)
    chosen = resolve_metrics(metrics, bounds=s.finite)
    rate = options.rate
    if isinstance(rate, bool) or not (isinstance(rate, (int, float)) and np.isfinite(rate) and rate > 0):
        raise InputError(f"rate must be a positive number of samples per second, got {rate!r}")
    config = SweepConfig(axes=tuple(axes), base=explicit_values(options.base),
                         task=parse_task(task, duration=options.duration, pose=pose),
                         metrics=tuple(m.name for m in chosen), method=s.method, weights=s.weights,
                         fmin=_bound(s.lower, -np.inf), fmax=_bound(s.upper, np.inf), rate=float(rate),
                         topp_grid=options.topp_grid, dme_grid=int(options.dme_grid), compiled=options.compiled)
    Evaluator(config)  # bad bounds or weights fail here
    return config, axes, chosen


def record(config: SweepConfig) -> dict[str, Any]:
    """What defines a row of ``config`` besides its varied values (the record line of the CSV, checked on resume)."""
    return {"task": repr(config.task), "metrics": list(config.metrics), "method": config.method,
            "weights": config.weights, "fmin": config.fmin, "fmax": config.fmax, "rate": config.rate,
            "topp_grid": config.topp_grid, "dme_grid": config.dme_grid, "parameters": config.base,
            "version": __version__}


def _check_execution(resume: bool, out: str | os.PathLike | None) -> None:
    if resume and out is None:
        raise InputError("resume needs the file to continue (out)")


@contextlib.contextmanager
def _executor(execution: Execution, notes: list[str]) -> Iterator[tuple[Client | None, str]]:
    """(Dask client or None for this process, description); a cluster or client made here is closed after."""
    client, scheduler, workers = execution.client, execution.scheduler, execution.workers
    parallel = client is not None or scheduler is not None or workers is not None
    if parallel and not dask_available():
        if client is not None or scheduler is not None:
            raise InputError(f"running on a Dask cluster needs dask.distributed: {DASK_HINT}")
        notes.append(f"dask is not installed: the sweep runs in this process; for the parallel sweep, {DASK_HINT}")
        _LOG.warning("%s", notes[-1])
        parallel = False
    if not parallel:
        yield None, "this process"
        return
    if client is not None:
        yield client, f"the Dask cluster of {client} ({_workers(client)})"
        return
    if scheduler is not None:
        from distributed import Client

        try:
            own = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from exc
        try:
            yield own, f"the Dask cluster at {scheduler} ({_workers(own)})"
        finally:
            own.close()
        return
    assert workers is not None  # parallel, and neither a client nor a scheduler
    own, cluster = _local_client(int(workers))
    try:
        yield own, f"a local Dask cluster of {int(workers)} worker processes"
    finally:
        own.close()
        cluster.close()


def run_sweep(vary: Mapping[str, Any] | list[str], *, metrics: str | Iterable[str] = ("peak-force",),
              task: str | Task = "paper", split: SplitLike = None, options: SweepOptions | None = None,
              execution: Execution | None = None, out: str | os.PathLike | None = None, resume: bool = False,
              progress: bool = False, on_rows: Callable[[int, int], None] | None = None,
              quantity: Quantity | None = None, pose: PoseReader | None = None) -> SweepRun:
    """Run a sweep; see :func:`sweep` for the parameters. Returns a :class:`SweepRun`.

    ``quantity`` and ``pose`` read the values of ``vary`` and the poses of ``task`` with units
    (the command line's readers).
    """
    options = SweepOptions() if options is None else options
    execution = Execution() if execution is None else execution
    _check_execution(resume, out)
    config, axes, chosen = _config(vary, metrics, task, split, options, quantity, pose)
    header = [ax.name for ax in axes] + metric_columns(chosen) + ["status"]
    grid = [tuple(float(x) for x in v) for v in designs(axes, options.samples, options.seed)]
    notes: list[str] = []
    writer = SweepWriter(out, header, resume, record=record(config)) if out is not None else None
    rows: list[list] = list(writer.done) if writer is not None else []
    done_keys = {tuple(r[:len(axes)]) for r in rows}
    todo = [(i, v) for i, v in enumerate(grid) if v not in done_keys]
    done = [0]
    try:
        with progress_bar(len(todo), desc="sweep", progress=progress, unit="design") as bar:
            def emit(batch: list) -> None:
                if writer is not None:
                    writer.write(batch)
                rows.extend(batch)
                done[0] += len(batch)
                bar.update(len(batch))
                if on_rows is not None:
                    on_rows(done[0], len(todo))

            sink = _OrderedSink([i for i, _ in todo], emit)
            with _executor(execution, notes) as (dask_client, executor):
                if todo and wants_compiled(options.compiled):
                    sweep_core(True)  # compile (or load) once here, so that local workers only load it
                if on_rows is not None:
                    on_rows(0, len(todo))
                if dask_client is None:
                    _run_serial(config, todo, sink)
                elif todo:
                    _run_dask(dask_client, config, todo, sink, len(header) - len(axes) - 1)
    finally:
        if writer is not None:
            writer.close()
    return SweepRun(table=structured_table(header, rows), header=header, axes=axes,
                    metric_names=[m.name for m in chosen], executor=executor, evaluated=done[0],
                    skipped=len(grid) - len(todo), notes=notes)


def sweep(vary: Mapping[str, Any] | list[str], *, metrics: str | Iterable[str] = ("peak-force",),
          task: str | Task = "paper", split: SplitLike = None, options: SweepOptions | None = None,
          execution: Execution | None = None, out: str | os.PathLike | None = None, resume: bool = False,
          progress: bool = False, on_rows: Callable[[int, int], None] | None = None,
          frame: bool = False) -> np.ndarray | pd.DataFrame:
    """Evaluate designs over a grid (or a Latin hypercube) of parameter values.

    Parameters
    ----------
    vary : dict or list of str
        ``{key: values}`` or ``["key=values", ...]`` over keys of the parameters file:
        values ``"lo:hi:n"``, ``"v1,v2"`` or a sequence of numbers (SI); a vector key sets
        every element (``m_links``) or one (``m_links[2]``, 1-based). See :mod:`.grid`. At most
        :data:`~.grid.MAX_DESIGNS` designs (checked before any is made).
    metrics : list of str or str
        Any of ``peak-force``, ``time-optimal``, ``dme``, ``capability`` (see :mod:`.metrics`).
    task : str
        ``"paper"``, ``"MODE:POSE:POSE..."`` (SI values) or a file of such lines (see :mod:`.task`).
    split : ForceSplit or str, optional
        The split of ``peak-force`` (method, weights; default pinv) and the force bounds
        [N, N, N, N m] that ``time-optimal`` and ``capability`` need (finite) and the bounded
        methods of ``peak-force`` use.
    options : SweepOptions, optional
        The base parameters, rate, duration, grids, Latin-hypercube samples and seed, backend.
    execution : Execution, optional
        Where it runs (a Dask client, a scheduler, a local cluster of workers); default this process.
    out : path, optional
        A CSV written in chunks of whole rows, with a record line of what defines a row.
    resume : bool
        Continue ``out``: skip the designs already there. Its record (task, metrics, split and
        bounds, rate, grids, parameters, code version) and header must match this sweep's, else
        :class:`InputError` naming what differs.
    progress : bool
        Draw a progress bar of the designs (on a terminal only).
    on_rows : callable, optional
        ``on_rows(done, total)`` after every chunk of rows (an exception it raises stops the
        sweep; the rows done are kept).
    frame : bool
        Return a pandas DataFrame (pandas must be installed).

    Returns
    -------
    numpy structured array (or DataFrame)
        One row a design: the varied keys (SI), the metric columns, ``status`` (``ok`` or why
        not: e.g. ``peak-force: out of reach: ...``; NaN in the failed metric's columns).
    """
    run = run_sweep(vary, metrics=metrics, task=task, split=split, options=options, execution=execution, out=out,
                    resume=resume, progress=progress, on_rows=on_rows)
    if not frame:
        return run.table
    try:
        import pandas as pd
    except ImportError:
        raise InputError("frame=True needs pandas (pip install pandas); without it the table is a numpy "
                         "structured array") from None
    return pd.DataFrame({name: run.table[name] for name in run.header})


def read_table(path: str | os.PathLike) -> np.ndarray:
    """A sweep CSV as a structured array."""
    header, rows = read_sweep_csv(path)
    return structured_table(header, rows)
