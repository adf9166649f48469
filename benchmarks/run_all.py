"""Run every benchmark and regenerate ``benchmarks/README.md``: the machine, the date and one table row per item.

Run: ``python benchmarks/run_all.py --quick [--only api solve] [--timeout S] [--output PATH]``

Each ``benchmarks/bench_*.py`` runs as its own process (with ``--quick`` when given: small sizes,
few repeats), this checkout first on the path. Its human-readable output is echoed; the
machine-readable rows it prints through :func:`common.report` (``BENCH {json}`` lines: item,
time, baseline timed in the same process, ratio) become the table. A benchmark that has no
``--quick`` mode, fails or times out gets one row saying so, and the others go on. The README
is written atomically (a temporary file renamed over it).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from common import ROW_PREFIX, machine  # noqa: E402

ROOT = HERE.parent


@dataclass
class Result:
    """What one benchmark gave: its rows and how the run ended (``"ok"`` or why not)."""

    name: str
    status: str = "ok"
    rows: list[dict] = field(default_factory=list)
    seconds: float = 0.0


def parse_rows(text: str) -> list[dict]:
    """The rows of a benchmark's stdout: every line ``BENCH {json}`` with at least ``what`` and ``time_s``."""
    rows = []
    for line in text.splitlines():
        if not line.startswith(ROW_PREFIX):
            continue
        try:
            row = json.loads(line[len(ROW_PREFIX):])
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict) and "what" in row and isinstance(row.get("time_s"), (int, float)):
            rows.append(row)
    return rows


def has_quick(path: pathlib.Path) -> bool:
    """Whether a benchmark script offers ``--quick`` (read from its source: the flag or
    :func:`common.add_quick`; nothing is run)."""
    text = path.read_text(encoding="utf-8")
    return "--quick" in text or "add_quick(" in text


def run_benchmark(path: pathlib.Path, *, quick: bool, timeout: float, echo: bool = True) -> Result:
    """Run one benchmark script in its own process and collect its rows."""
    res = Result(path.stem)
    if quick and not has_quick(path):
        res.status = "not run: no --quick mode"
        return res
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    argv = [sys.executable, str(path)] + (["--quick"] if quick else [])
    t0 = time.perf_counter()
    try:
        done = subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        res.seconds = time.perf_counter() - t0
        out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        res.rows, res.status = parse_rows(out), f"timed out after {timeout:g} s"
        return res
    res.seconds = time.perf_counter() - t0
    res.rows = parse_rows(done.stdout)
    if echo:
        human = "\n".join(line for line in done.stdout.splitlines() if not line.startswith(ROW_PREFIX))
        print(f"\n== {path.name} ({res.seconds:.1f} s)\n{human}", flush=True)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        res.status = f"failed (exit {done.returncode}): {last}"
        if echo:
            print(done.stderr, file=sys.stderr)
    elif not res.rows:
        res.status = "ran, but printed no BENCH rows"
    return res


def _seconds(t: float | None) -> str:
    if t is None:
        return ""
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9)):
        if abs(t) >= scale or unit == "ns":
            return f"{t / scale:.3g} {unit}"
    return f"{t:.3g} s"


def _cell(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def compiler_line() -> str:
    """The C compiler and the flags the compiled core is built with (or why there is none)."""
    try:
        from rpm_casadi.codegen.build import CFLAGS, compiler_identity, find_compiler
    except ImportError as exc:  # an old checkout
        return f"unknown ({exc})"
    cc = find_compiler()
    return "none found" if cc is None else f"{compiler_identity(cc)}; flags `{' '.join(CFLAGS)}`"


#: The speed probe's work: a pure-Python loop of this many additions (no package code, so any two tables compare).
PROBE_ADDITIONS = 3_000_000


def speed_probe(repeat: int = 3) -> float:
    """Best of ``repeat`` timings of a fixed pure-Python loop [s]: how fast this machine runs right now (a shared
    or throttled machine can be twice as slow at one moment as at another, and the load average does not show
    it)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        total = 0
        for i in range(PROBE_ADDITIONS):
            total += i
        best = min(best, time.perf_counter() - t0)
    return best


def render(results: list[Result], *, machine_line: str, compiler: str, date: str, command: str,
           load: float | None = None, probe: tuple[float, float] | None = None) -> str:
    """The text of ``benchmarks/README.md``."""
    lines = [
        "# Benchmark results",
        "",
        f"Regenerated by `{command}` on {date}; do not edit by hand",
        "([docs/benchmarks.md](../docs/benchmarks.md) explains the benchmarks and how a script reports",
        "its rows). Each ratio is the item's time over its baseline's,",
        "both timed in the same process (below 1: faster than the baseline). Quick mode uses small sizes",
        "and few repeats, so the figures are indicative; a shared machine's load adds to every wall time.",
        "",
        "## Machine",
        "",
        f"- {machine_line}",
        f"- C compiler: {compiler}",
    ]
    if load is not None:
        lines.append(f"- load average at the start: {load:.2f}")
    if probe is not None:
        lines.append(f"- speed probe (a pure-Python loop of {PROBE_ADDITIONS:,} additions, best of 3) at the start "
                     f"and the end: {probe[0]:.3f} s and {probe[1]:.3f} s; times scale with it")
    lines += ["", "## Results", "", "| benchmark | item | time | baseline | baseline time | ratio | note |",
              "| --- | --- | ---: | --- | ---: | ---: | --- |"]
    for res in results:
        if res.status != "ok" and not res.rows:
            lines.append(f"| {res.name} | *{_cell(res.status)}* | | | | | |")
            continue
        for row in res.rows:
            ratio = row.get("ratio")
            lines.append("| " + " | ".join([
                res.name, _cell(row["what"]), _seconds(row.get("time_s")), _cell(row.get("baseline") or ""),
                _seconds(row.get("baseline_s")), "" if ratio is None else f"{ratio:.3g}",
                _cell(row.get("note") or "")]) + " |")
        if res.status != "ok":
            lines.append(f"| {res.name} | *{_cell(res.status)}* | | | | | |")
    return "\n".join(lines) + "\n"


def write_atomic(path: pathlib.Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder, renamed over it."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="run each benchmark with --quick")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="only these benchmarks (bench_NAME.py)")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per benchmark (default 600)")
    ap.add_argument("--dir", type=pathlib.Path, default=HERE, help=argparse.SUPPRESS)
    ap.add_argument("--output", type=pathlib.Path, default=HERE / "README.md", help="default benchmarks/README.md")
    args = ap.parse_args(argv)
    scripts = sorted(args.dir.glob("bench_*.py"))
    if args.only:
        wanted = {n.removeprefix("bench_").removesuffix(".py") for n in args.only}
        scripts = [p for p in scripts if p.stem.removeprefix("bench_") in wanted]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    probe_start = speed_probe()
    results = []
    for path in scripts:
        print(f"running {path.name} ...", flush=True)
        results.append(run_benchmark(path, quick=args.quick, timeout=args.timeout))
        print(f"{path.name}: {results[-1].status}, {len(results[-1].rows)} rows", flush=True)
    command = "python benchmarks/run_all.py" + (" --quick" if args.quick else "") + (
        f" --only {' '.join(args.only)}" if args.only else "")
    date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    probe = (probe_start, speed_probe())
    text = render(results, machine_line=machine(), compiler=compiler_line(), date=date, command=command, load=load,
                  probe=probe)
    write_atomic(args.output, text)
    print(f"\nwrote {args.output}: {sum(len(r.rows) for r in results)} rows from {len(results)} benchmarks")
    return 0 if all(r.status == "ok" for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
