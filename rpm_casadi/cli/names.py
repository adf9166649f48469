"""The library's names and numbers that the parsers show in their options and help texts.

Spelled out here so that building a command's parser (``rpm-casadi <command> --help``) imports
neither numpy nor CasADi nor matplotlib: the modules that define them import those.
tests/test_cli_startup.py checks each against the value it copies. Also the constants that a
command's parser and its work share (``COMPARE_HEADER``), so that neither imports the other.
"""

from __future__ import annotations

__all__ = ["COMPARE_HEADER", "DEFAULT_MAP_GRID", "DEFAULT_SMOOTH_GRID", "INTEGRATORS", "MAX_MAP_GRID",
           "OBJECTIVES", "OPERATION_MODES", "OPTIMAL_INTERVALS", "OPTIMAL_MARGIN", "PAPER_DURATION", "SWEEP_METRICS"]

#: :data:`rpm_casadi.trajectories.PAPER_DURATION`: the paper's motion duration td [s].
PAPER_DURATION = 5.0
#: :data:`rpm_casadi.description.modes.OPERATION_MODES`.
OPERATION_MODES = ("1R2T", "2R1T")
#: :data:`rpm_casadi.analysis.maps.DEFAULT_GRID` and ``MAX_GRID``: points per axis of a map.
DEFAULT_MAP_GRID = 101
MAX_MAP_GRID = 1001
#: :data:`rpm_casadi.optimal.OBJECTIVES`, ``DEFAULT_INTERVALS`` and ``DEFAULT_MARGIN`` [m].
OBJECTIVES = ("time", "effort", "energy")
OPTIMAL_INTERVALS = 100
OPTIMAL_MARGIN = 0.01
#: :data:`rpm_casadi.topp.DEFAULT_SMOOTH_GRID`: gridpoints of the smooth time-optimal law.
DEFAULT_SMOOTH_GRID = 150
#: :data:`rpm_casadi.export.INTEGRATORS`: MuJoCo's integrators.
INTEGRATORS = ("Euler", "implicit", "implicitfast", "RK4")
#: The keys of :data:`rpm_casadi.sweep.metrics.METRICS`.
SWEEP_METRICS = ("peak-force", "time-optimal", "dme", "capability")

#: Columns of the --compare-methods CSV: peak |f_i| [N, N, N, N m], the largest finite
#: |reaction| [N m] (nan if none), how many samples have an infinite reaction and how
#: many violate the bounds, and the solve time per sample [us] (inverse dynamics included).
COMPARE_HEADER = ("method", "peak_f1", "peak_f2", "peak_f3", "peak_f4", "peak_reaction", "reaction_inf",
                  "infeasible", "us_per_sample")
