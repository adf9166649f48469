"""Design studies: parameter sweeps evaluated on one parametric core, in this process or on a Dask cluster.

- :mod:`.grid`: the axes (``a=0.08:0.10:5``), the full grid or a Latin hypercube;
- :mod:`.task`: the task every design is evaluated on (the paper's scenario, segments);
- :mod:`.metrics`: the registry of metrics (peak forces, time-optimal duration, DME, capability);
- :mod:`.evaluator`: a Mechanism on the parametric core (no compilation per design);
- :mod:`.design`: the evaluation of one design (a failure is a status, not an exception);
- :mod:`.table`: the chunked, resumable CSV;
- :mod:`.run`: :func:`sweep` (serial, local Dask cluster, or an existing cluster);
- :mod:`.summary`: the best design per metric column.
"""

import inspect
import sys
import types
from typing import Any

from .design import SweepConfig, evaluate_designs
from .evaluator import ParametricMechanism, sweep_core
from .grid import Axis, designs, parameter_keys, parse_axis, parse_vary
from .metrics import METRICS, Metric, register_metric
from .run import DASK_HINT, Execution, SweepOptions, SweepRun, dask_available, read_table, record, run_sweep, sweep
from .summary import best_designs, summary_lines
from .task import Segment, Task, parse_task

__all__ = [
    "Axis", "DASK_HINT", "Execution", "METRICS", "Metric", "ParametricMechanism", "Segment", "SweepConfig",
    "SweepOptions", "SweepRun", "Task", "best_designs", "dask_available", "designs", "evaluate_designs",
    "parameter_keys", "parse_axis", "parse_task", "parse_vary", "read_table", "record", "register_metric",
    "run_sweep", "summary_lines", "sweep", "sweep_core",
]


class _CallableModule(types.ModuleType):
    """This subpackage, callable as :func:`sweep`: ``rc.sweep(...)`` works whether ``rc.sweep`` names the
    function (first looked up on ``rpm_casadi``) or this subpackage (imported before), which Python's
    import system puts in the same attribute."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return sweep(*args, **kwargs)

    @property
    def __signature__(self) -> inspect.Signature:
        """That of :func:`sweep`, so that ``inspect.signature(rc.sweep)`` is the same either way."""
        return inspect.signature(sweep)


sys.modules[__name__].__class__ = _CallableModule
