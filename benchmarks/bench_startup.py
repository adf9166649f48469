"""Start-up of the command line: ``--help``, ``solve --help``, ``solve --no-plot`` and ``solve`` with its figure.

Run: ``python benchmarks/bench_startup.py [--repeat N] [--base CHECKOUT] [--quick]``

Each command runs as a real subprocess (a fresh interpreter, as the ``rpm-casadi`` script
runs it: ``from rpm_casadi.cli.main import main``) with this checkout first on the path, in a
temporary folder; one untimed run first warms the caches (the compiled core), then the
median wall and CPU time (user + system) of ``--repeat`` runs are printed. Baselines, run the
same way in the same run: ``python -c pass`` (the interpreter), ``python -c "import casadi"``
(the floor every command pays) and ``python -c "import rpm_casadi"``, and, with ``--base``, the
same commands from another checkout side by side (e.g. ``git worktree add /tmp/base 30604b5``).
Prints the times, the ratios to the baselines and the targets of issue 19 (0.3 s, 1 s, 1.8 s; a
subcommand's ``--help`` is held to the top-level one's 0.3 s), met when the wall time is below them
(the CPU time, the figure helper's included, shows what a loaded machine's wait adds). ``solve`` is
timed twice with its figure: as it runs (the figure helper decides by the CPUs free at its start)
and with ``RPM_CASADI_FIGURE_HELPER=0`` (drawn in the command); the last rows give the figure's cost,
``solve`` against ``solve --no-plot``, and the helper's gain, the two against each other.
``--quick``: 3 runs each, no ``--base``.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
from common import add_quick, machine, report  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: (label, argv of rpm-casadi, target [s] of issue 19, environment variables set)
COMMANDS: list[tuple[str, list[str], float, dict[str, str]]] = [
    ("rpm-casadi --help", ["--help"], 0.3, {}),
    ("rpm-casadi solve --help", ["solve", "--help"], 0.3, {}),
    ("rpm-casadi solve --no-plot", ["solve", "--no-plot"], 1.0, {}),
    ("rpm-casadi solve (figure)", ["solve"], 1.8, {}),
    # the same with the figure drawn in the command's own process (no helper process)
    ("solve (figure, no helper)", ["solve"], 1.8, {"RPM_CASADI_FIGURE_HELPER": "0"}),
]

#: Where the children keep their bytecode (PYTHONPYCACHEPREFIX): an installed package has its .pyc
#: files, so the children write and reuse theirs, even where PYTHONDONTWRITEBYTECODE is set, without
#: writing into the checkouts.
_PYCACHE = os.path.join(tempfile.gettempdir(), f"rpm-casadi-bench-startup-pycache-{os.getuid()}")

_CLI = "import sys; from rpm_casadi.cli.main import main; sys.exit(main(sys.argv[1:]))"


def _cpu() -> float:
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def _env(checkout: str, extra: dict[str, str] | None = None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONDONTWRITEBYTECODE", "RPM_CASADI_FIGURE_HELPER")}
    env.update(extra or {})
    env["PYTHONPATH"] = checkout + os.pathsep + os.environ.get("PYTHONPATH", "")
    env["PYTHONPYCACHEPREFIX"] = _PYCACHE
    return env


def _run(checkout: str, code: str, argv: list[str], cwd: str, extra: dict[str, str] | None = None
         ) -> tuple[float, float]:
    """Wall and CPU time [s] of one ``python -c code argv...`` with ``checkout`` first on the path (and the
    environment variables ``extra``); the CPU time includes the children's (the figure helper)."""
    env = _env(checkout, extra)
    t0, c0 = time.perf_counter(), _cpu()
    done = subprocess.run([sys.executable, "-c", code, *argv], cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, text=True)
    elapsed, cpu = time.perf_counter() - t0, _cpu() - c0
    if done.returncode != 0:
        raise SystemExit(f"{checkout}: rpm-casadi {' '.join(argv)} failed ({done.returncode}):\n{done.stderr}")
    return elapsed, cpu


def median_time(checkout: str, code: str, argv: list[str], repeat: int, extra: dict[str, str] | None = None
                ) -> tuple[float, float]:
    """Median wall time and median CPU time [s] of ``repeat`` runs after one untimed (warming) run."""
    with tempfile.TemporaryDirectory() as cwd:
        _run(checkout, code, argv, cwd, extra)
        runs = [_run(checkout, code, argv, cwd, extra) for _ in range(repeat)]
    return statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)


def _imported_from(checkout: str) -> str:
    env = _env(checkout)
    out = subprocess.run([sys.executable, "-c", "import rpm_casadi; print(rpm_casadi.__file__)"], env=env,
                         cwd=tempfile.gettempdir(), capture_output=True, text=True, check=True)
    return out.stdout.strip()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed runs per command (default 5)")
    ap.add_argument("--base", metavar="CHECKOUT", default="/tmp/base" if os.path.isdir("/tmp/base") else None,
                    help="another checkout to time side by side (default /tmp/base if it exists)")
    add_quick(ap)
    args = ap.parse_args()
    if args.quick:
        args.repeat, args.base = min(args.repeat, 3), None
    checkouts = [("this", ROOT)] + ([("base", os.path.abspath(args.base))] if args.base else [])
    print(machine())
    print(f"median of {args.repeat} runs each, after one warming run; wall and CPU time of a subprocess (the "
          "CPU time, user + system, is steadier on a shared machine, where the load adds to the wall time); "
          f"load average now {os.getloadavg()[0]:.1f}")
    for name, path in checkouts:
        where = _imported_from(path)
        if not where.startswith(path):
            raise SystemExit(f"{name} checkout {path}: rpm_casadi comes from {where}")
        print(f"  {name}: {path}")
    floors = [(label, median_time(ROOT, code, [], args.repeat)) for label, code in
              (("python -c pass", "pass"), ("python -c 'import casadi'", "import casadi"),
               ("python -c 'import rpm_casadi'", "import rpm_casadi"))]
    floor = floors[1][1]  # import casadi: what every command pays
    print(f"\n{'command':<30} {'wall [s]':>9} {'cpu [s]':>8} {'cpu/casadi':>10} {'target':>8}" + (
        f" {'base wall':>10} {'base cpu':>9} {'base/this cpu':>14}" if args.base else ""))
    for label, (wall, cpu) in floors:
        print(f"{label:<30} {wall:>9.3f} {cpu:>8.3f} {cpu / floor[1]:>10.2f}")
    report("python -c 'import rpm_casadi', wall", floors[2][1][0], baseline="python -c 'import casadi', wall",
           baseline_s=floor[0], note=f"python -c pass: {floors[0][1][0]:.3f} s")
    walls: dict[str, float] = {}
    for label, argv, target, extra in COMMANDS:
        wall, cpu = median_time(ROOT, _CLI, argv, args.repeat, extra)
        walls[label] = wall
        mark = ("ok " if wall <= target else "NO ") + f"{target:g}"
        row = f"{label:<30} {wall:>9.3f} {cpu:>8.3f} {cpu / floor[1]:>10.2f} {mark:>8}"
        if args.base:
            bwall, bcpu = median_time(checkouts[1][1], _CLI, argv, args.repeat, extra)
            row += f" {bwall:>10.3f} {bcpu:>9.3f} {bcpu / cpu:>14.2f}"
        print(row)
        report(f"{label}, wall (median of {args.repeat})", wall, baseline="python -c 'import casadi', wall",
               baseline_s=floor[0], note=f"target {target:g} s: {'met' if wall <= target else 'missed'}; "
               f"cpu {cpu:.3f} s")
    fig, bare = walls["rpm-casadi solve (figure)"], walls["rpm-casadi solve --no-plot"]
    alone = walls["solve (figure, no helper)"]
    print(f"the figure's cost: solve / solve --no-plot = {fig / bare:.2f} ({fig - bare:+.3f} s); "
          f"with the helper / without = {fig / alone:.2f}")
    report(f"rpm-casadi solve (figure), wall (median of {args.repeat})", fig,
           baseline="rpm-casadi solve --no-plot, wall", baseline_s=bare, note="what the figure adds")
    report(f"rpm-casadi solve (figure), wall (median of {args.repeat})", fig,
           baseline="the same, figure drawn in the command (RPM_CASADI_FIGURE_HELPER=0)", baseline_s=alone,
           note="what the figure helper saves")


if __name__ == "__main__":
    main()
