"""A one-shot command does not wait for the compiler: SX now, the compiled core built in the background."""

import os
import re
import subprocess
import sys
import time

import pytest

from rpm_casadi import Parameters
from rpm_casadi.backend import select
from rpm_casadi.codegen.build import find_compiler

needs_cc = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture
def fresh(monkeypatch, tmp_path):
    monkeypatch.setenv("RPM_CASADI_CACHE", str(tmp_path))
    monkeypatch.setenv("RPM_CASADI_COMPILE", "1")
    monkeypatch.setattr(select, "_announced", [])
    monkeypatch.setattr(select, "_NOT_READY", set())
    started = []
    monkeypatch.setattr(select, "start_background_build", lambda p: started.append(p))
    return started


def test_without_a_built_core_a_small_run_goes_to_sx_and_starts_one_background_build(fresh, caplog):
    p = Parameters(m_platform=0.2542)  # built by no test
    assert select.one_shot_compiled(p, 10_000) is False
    assert select.one_shot_compiled(p, 10_000) is False
    assert fresh == [p]
    err = [r.getMessage() for r in caplog.records if r.name.startswith("rpm_casadi")]
    assert len(err) == 1 and "background" in err[0] and "RPM_CASADI_BACKGROUND_BUILD" in err[0]


def test_a_large_run_no_background_or_no_compile_decide_otherwise(fresh, monkeypatch, capfd, caplog):
    p = Parameters(m_platform=0.2543)
    assert select.one_shot_compiled(p, select.FOREGROUND_SAMPLES) is True  # worth the wait: compiles now
    assert select.one_shot_compiled(p, 10, compiled=False) is False
    monkeypatch.setenv("RPM_CASADI_BACKGROUND_BUILD", "0")
    assert select.one_shot_compiled(p, 10) is True
    monkeypatch.setenv("RPM_CASADI_COMPILE", "0")
    assert select.one_shot_compiled(p, 10) is False
    assert fresh == [] and capfd.readouterr().err == ""
    assert not [r for r in caplog.records if r.name.startswith("rpm_casadi") and "background" in r.getMessage()]


def _solve(cache, out, **env):
    e = dict(os.environ, RPM_CASADI_CACHE=str(cache), RPM_CASADI_COMPILE="1", PYTHONPATH=ROOT, **env)
    return subprocess.run([sys.executable, "-m", "rpm_casadi", "solve", "--rate", "200", "--no-plot", "--out", out],
                          cwd=cache.parent, env=e, capture_output=True, text=True, timeout=300)


@needs_cc
def test_solve_with_a_compiler_that_fails_runs_on_sx_with_one_line(tmp_path):
    cache = tmp_path / "cache"
    r = _solve(cache, "a.csv", CC="false")
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "SX virtual machine" in lines[0] and "Traceback" not in r.stderr, r.stderr


@needs_cc
def test_solve_with_an_unusable_cache_folder_runs_on_sx_with_one_line(tmp_path):
    f = tmp_path / "a-file"
    f.write_text("not a folder")
    e = dict(os.environ, RPM_CASADI_CACHE=str(f), RPM_CASADI_COMPILE="1", PYTHONPATH=ROOT)
    r = subprocess.run([sys.executable, "-m", "rpm_casadi", "solve", "--rate", "200", "--no-plot", "--out", "a.csv"],
                       cwd=tmp_path, env=e, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "cache folder" in lines[0] and "SX virtual machine" in lines[0], r.stderr


@needs_cc
@pytest.mark.slow
def test_first_solve_does_not_wait_the_background_build_serves_the_next_and_a_compile_is_timed_apart(tmp_path):
    """An empty cache: the first solve runs on SX and starts the detached build of both cores; the next
    solve loads them (nothing said on stderr, the summary naming the load) and gives the same forces.
    Then the split core's library is deleted (its index is then not trusted): a solve with the
    background build off compiles it in the foreground, and the summary gives that compile's time apart
    from the solve's. (One test: a foreground compile of both cores into a second empty cache would
    compile the model core a second time, the most expensive compilation of the suite, for the same check.)"""
    cache = tmp_path / "cache"
    r = _solve(cache, "a.csv")
    assert r.returncode == 0, r.stderr
    assert "background" in r.stderr and "compiling the" not in r.stderr, r.stderr
    deadline = time.time() + 240
    while time.time() < deadline:  # the detached builder: both cores, then nothing else left
        names = os.listdir(cache)
        if (sum(n.endswith(".so") for n in names) == 2 and sum(n.endswith(".index") for n in names) == 2
                and not [n for n in names if n.startswith(".") or n.endswith(".lock")]):
            break
        time.sleep(0.5)
    else:
        pytest.fail(f"the background build did not finish cleanly: {os.listdir(cache)}")
    assert sum(n.endswith(".sha256") for n in names) == 2
    rows = (tmp_path / "a.csv").read_text().splitlines()[1:]
    r2 = _solve(cache, "b.csv")
    assert r2.returncode == 0 and r2.stderr == "", r2.stderr  # compiled now, nothing to say
    assert "(loading the C core took" in r2.stdout and "compiling" not in r2.stdout, r2.stdout
    assert (tmp_path / "b.csv").read_text().splitlines()[1:] == rows
    split_lib, = [n for n in names if n.startswith("rpm_split_") and n.endswith(".so")]
    os.unlink(cache / split_lib)
    r3 = _solve(cache, "c.csv", RPM_CASADI_BACKGROUND_BUILD="0")  # compiles the split core in the foreground
    assert r3.returncode == 0, r3.stderr
    m = re.search(r"solved in ([0-9.]+) ms \(compiling the C core took ([0-9.]+) ms more\)", r3.stdout)
    assert m is not None, r3.stdout
    assert float(m.group(1)) < float(m.group(2))  # the solve of 2002 samples is far quicker than a compile
    assert (cache / split_lib).is_file() and (tmp_path / "c.csv").read_text().splitlines()[1:] == rows
