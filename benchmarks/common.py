"""Shared helpers for the benchmark scripts: timing, a machine description, the ``--quick`` flag and
the machine-readable rows that ``benchmarks/run_all.py`` collects.

A benchmark prints its human-readable output as before and, for each measured item, one row through
:func:`report`: a line ``BENCH {json}`` on stdout with the item, its time, the baseline it is compared
with (run in the same process) and the ratio. ``run_all.py`` runs every ``bench_*.py`` with
``--quick`` and turns the rows into the table of ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time

#: The prefix of a machine-readable row on stdout.
ROW_PREFIX = "BENCH "


def machine() -> str:
    """One line naming the CPU, core count, Python and the numeric packages."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import casadi
    import numpy

    return (f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"CasADi {casadi.__version__}, numpy {numpy.__version__}")


def best_of(fn, repeat: int = 5) -> float:
    """Best wall time of ``repeat`` calls [s]."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def best_cpu(fn, repeat: int = 5) -> float:
    """Best process CPU time of ``repeat`` calls [s] (steadier than wall time on a shared machine)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def add_quick(ap: argparse.ArgumentParser) -> None:
    """Add ``--quick`` (small sizes, few repeats: every benchmark in a minute or so, for ``run_all.py``)."""
    ap.add_argument("--quick", action="store_true", help="small sizes and few repeats (benchmarks/run_all.py)")


def report(what: str, time_s: float, *, baseline: str | None = None, baseline_s: float | None = None,
           note: str = "") -> dict:
    """Print one machine-readable row ``BENCH {json}`` and return it.

    Parameters
    ----------
    what : str
        The measured item, e.g. ``"Mechanism.forces, one sample, compiled"``.
    time_s : float
        Its time [s] (per call or per sample: say which in ``what``).
    baseline, baseline_s : str and float, optional
        What it is compared with, timed in the same process, and that time [s]; the row's ``ratio``
        is ``time_s / baseline_s`` (below 1: faster than the baseline).
    note : str
        Anything the table should say next to the row (a target, a load average).
    """
    ratio = time_s / baseline_s if baseline_s else None
    row = {"what": what, "time_s": float(time_s), "baseline": baseline,
           "baseline_s": None if baseline_s is None else float(baseline_s),
           "ratio": None if ratio is None or not math.isfinite(ratio) else float(ratio), "note": note}
    sys.stdout.write(ROW_PREFIX + json.dumps(row) + "\n")
    sys.stdout.flush()
    return row
