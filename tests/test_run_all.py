"""benchmarks/run_all.py on fake benchmarks: the rows it parses, the table it writes, the failures it tolerates.

No real benchmark runs here (speed is never asserted in tests)."""

from __future__ import annotations

import importlib.util
import pathlib
import sys

import pytest

BENCH = pathlib.Path(__file__).resolve().parent.parent / "benchmarks"


@pytest.fixture(scope="module")
def run_all():
    spec = importlib.util.spec_from_file_location("run_all_under_test", BENCH / "run_all.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclass looks itself up there
    try:
        spec.loader.exec_module(mod)
        yield mod
    finally:
        del sys.modules[spec.name]


FAKE = f'''
import argparse, sys
sys.path.insert(0, {str(BENCH)!r})
from common import add_quick, report
ap = argparse.ArgumentParser()
add_quick(ap)
args = ap.parse_args()
print("a human line | with a bar")
report("fast thing, one call", 2e-6 if args.quick else 1.0, baseline="slow thing", baseline_s=8e-6, note="quick")
report("lonely item", 0.25)
print("BENCH {{not json")
'''


def _write(folder: pathlib.Path, name: str, text: str) -> None:
    (folder / name).write_text(text, encoding="utf-8")


def test_rows_parse_and_the_table_is_written(run_all, tmp_path, capsys, monkeypatch):
    probes = iter([0.125, 0.25])  # the speed probe at the start and the end of the run
    monkeypatch.setattr(run_all, "speed_probe", lambda: next(probes))
    _write(tmp_path, "bench_fake.py", FAKE)
    _write(tmp_path, "bench_old.py", "print('BENCH {\"what\": \"never\", \"time_s\": 1}')\n")  # no quick mode
    _write(tmp_path, "bench_broken.py", "import sys\n# --quick\nsys.exit('it broke')\n")
    out = tmp_path / "README.md"
    out.write_text("old table\n", encoding="utf-8")
    assert run_all.main(["--quick", "--dir", str(tmp_path), "--output", str(out)]) == 1  # not all ran
    text = out.read_text(encoding="utf-8")
    assert "old table" not in text and "## Machine" in text and "C compiler:" in text
    assert "run_all.py --quick" in text
    assert "speed probe (a pure-Python loop of 3,000,000 additions, best of 3) at the start and the end: 0.125 s " \
           "and 0.250 s" in text
    lines = text.splitlines()
    fast = next(line for line in lines if "fast thing" in line)
    cells = [c.strip() for c in fast.strip("|").split("|")]
    assert cells == ["bench_fake", "fast thing, one call", "2 us", "slow thing", "8 us", "0.25", "quick"]
    lonely = next(line for line in lines if "lonely item" in line)
    assert "250 ms" in lonely
    assert any("bench_old" in line and "no --quick" in line for line in lines)
    assert any("bench_broken" in line and "failed (exit 1): it broke" in line for line in lines)
    assert not any("never" in line for line in lines)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []  # no temporary left
    assert "a human line | with a bar" in capsys.readouterr().out  # the benchmark's own output is kept


def test_speed_probe_times_its_loop(run_all, monkeypatch):
    """The probe is the best of its repeats of a loop that takes real time (a smaller loop here, for speed)."""
    monkeypatch.setattr(run_all, "PROBE_ADDITIONS", 10_000)
    t = run_all.speed_probe(repeat=2)
    assert 0.0 < t < 1.0


def test_parse_rows_skips_what_is_not_a_row(run_all):
    text = "\n".join(["BENCH {\"what\": \"x\", \"time_s\": 1e-3, \"ratio\": 2.0}", "BENCH [1, 2]",
                      "BENCH {\"what\": \"no time\"}", "BENCH {bad", "BENCHMARK {\"what\": \"y\", \"time_s\": 1}",
                      "  BENCH {\"what\": \"indented\", \"time_s\": 1}"])
    rows = run_all.parse_rows(text)
    assert [r["what"] for r in rows] == ["x"]


def test_the_helper_prints_one_parsable_row(run_all, capsys):
    sys.path.insert(0, str(BENCH))
    try:
        from common import report
    finally:
        sys.path.remove(str(BENCH))
    row = report("item", 3e-3, baseline="base", baseline_s=1e-3)
    printed = capsys.readouterr().out
    assert run_all.parse_rows(printed) == [row]
    assert row["ratio"] == pytest.approx(3.0)
