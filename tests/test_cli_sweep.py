"""``rpm-casadi sweep``: output, a real Dask cluster equal to the serial run, Ctrl-C and --resume, no dask."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from rpm_casadi.cli.exit_codes import EXIT_INTERRUPTED, EXIT_OK
from rpm_casadi.cli.main import main
from rpm_casadi.sweep.table import read_sweep_csv

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENV = {**os.environ, "PYTHONPATH": ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""), "RPM_CASADI_COMPILE": "0"}
SMALL = ["--vary", "a=85mm:95mm:3", "--vary", "L=0.32,0.34", "--rate", "20"]


@pytest.fixture
def run(run_cli, monkeypatch):
    """``run(args, cwd)``: ``sweep`` in this process (conftest's run_cli)."""
    monkeypatch.setenv("RPM_CASADI_COMPILE", "0")
    return lambda args, cwd: run_cli(["sweep", *args], cwd)


def test_serial_sweep_writes_rows_and_summary(tmp_path, run):
    # (The figure is drawn by the next test: drawing costs more than these six designs.)
    r = run([*SMALL, "--serial", "--metrics", "peak-force,dme", "--dme-grid", "5", "--no-plot"], tmp_path)
    assert r.returncode == EXIT_OK, r.stderr
    header, rows = read_sweep_csv(tmp_path / "sweep.csv")
    assert header[:3] == ["a", "L", "peak_f1"] and header[-1] == "status" and "dme_valid_fraction" in header
    assert len(rows) == 6 and all(row[-1] == "ok" for row in rows)
    assert sorted({row[0] for row in rows}) == pytest.approx([0.085, 0.09, 0.095], rel=1e-12)
    assert not (tmp_path / "sweep.png").exists()
    assert "best peak_f1 (min)" in r.stdout and "6 designs: 6 ok" in r.stdout
    assert "designs" not in r.stderr  # the progress bar is drawn on a terminal only, never into a pipe
    # the best design named is the row with the smallest value
    best = min(rows, key=lambda row: row[2])
    line = next(ln for ln in r.stdout.splitlines() if "best peak_f1" in ln)
    assert f"a={best[0]:.6g}, L={best[1]:.6g}" in line


def test_parallel_coordinates_for_three_keys(tmp_path, run):
    r = run(["--vary", "a=0.085,0.09", "--vary", "L=0.32,0.34", "--vary", "m_platform=200g,300g", "--rate", "20",
             "--serial", "--samples", "3"], tmp_path)
    assert r.returncode == EXIT_OK, r.stderr
    header, rows = read_sweep_csv(tmp_path / "sweep.csv")
    assert header[:3] == ["a", "L", "m_platform"] and len(rows) == 3
    assert (tmp_path / "sweep.png").stat().st_size > 1000


@pytest.mark.parametrize("args, message", [
    (["--vary", "q=1,2"], "unknown key"),
    ([*SMALL, "--metrics", "time-optimal"], "--fmin"),
    ([*SMALL, "--plot", "x.nope"], "x.nope"),
    ([*SMALL, "--task", "1R2T:theta=0,x=0,z=230mm"], "MODE:POSE:POSE"),
    ([*SMALL, "--workers", "2", "--serial"], "--serial"),
])
def test_bad_options_fail_before_work(tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", *args, "--serial" if "--serial" not in args else "--no-plot"]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "sweep.csv").exists()


def test_task_segments_with_units(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    task = "1R2T:theta=0,x=0,z=230mm:theta=5deg,x=10mm,z=250mm:theta=0,x=0,z=240mm"
    assert main(["sweep", "--vary", "a=0.085,0.09", "--rate", "20", "--serial", "--no-plot", "--task", task]) == 0
    import rpm_casadi as rc

    rows = read_sweep_csv(tmp_path / "sweep.csv")[1]
    poses = [(0, 0, 0.23), (np.radians(5), 0.01, 0.25), (0, 0, 0.24)]
    trajs = [rc.QuinticMotion(rc.get_mode("1R2T"), a, b, duration=5.0, t0=5.0 * k).sample(20)
             for k, (a, b) in enumerate(zip(poses[:-1], poses[1:], strict=True))]
    sols = rc.solve_trajectories(trajs, params=rc.Parameters(a=0.085))
    peak = max(abs(s.peaks()[0][0]) for s in sols)
    assert rows[0][1] == pytest.approx(peak, rel=1e-12)  # columns: a, peak_f1, ...


def test_without_dask_runs_in_one_process_and_says_how(tmp_path, monkeypatch, capsys, caplog):
    import rpm_casadi.sweep.run as run_mod

    monkeypatch.setattr(run_mod, "dask_available", lambda: False)
    monkeypatch.chdir(tmp_path)
    status = main(["sweep", "--vary", "a=0.085,0.09", "--rate", "20", "--workers", "2", "--no-plot"])
    assert status == EXIT_OK
    err = capsys.readouterr().err
    assert err.count("pip install 'rpm-casadi[sweep]'") == 1
    caplog.clear()
    run_mod.run_sweep({"a": "0.085,0.09"}, options=run_mod.SweepOptions(rate=20.0),
                      execution=run_mod.Execution(workers=2))  # the Python API logs it
    assert [r.levelname for r in caplog.records if "rpm-casadi[sweep]" in r.getMessage()] == ["WARNING"]
    assert len(read_sweep_csv(tmp_path / "sweep.csv")[1]) == 2


def test_resume_of_another_sweep_is_exit_2_naming_what_differs(tmp_path, monkeypatch, capsys):
    """Issue 18, item 4: the same header but another rate, bounds or parameter file."""
    monkeypatch.chdir(tmp_path)
    base = ["sweep", "--vary", "a=0.085,0.09", "--rate", "20", "--serial", "--no-plot", "--out", "s.csv"]
    assert main(base) == EXIT_OK
    before = (tmp_path / "s.csv").read_bytes()
    (tmp_path / "p.toml").write_text("m_platform = 0.3\n")
    for extra, named in ((["--rate", "25"], "rate"), (["--method", "min-max"], "method"),
                         (["--params", "p.toml"], "parameters"), (["--duration", "4"], "task")):
        capsys.readouterr()
        assert main([*base, *extra, "--resume"]) == 2
        err = capsys.readouterr().err
        assert f"computed for another {named}" in err, err
    assert (tmp_path / "s.csv").read_bytes() == before
    capsys.readouterr()
    assert main([*base, "--resume"]) == EXIT_OK
    assert "0 designs evaluated, 2 already in s.csv" in capsys.readouterr().out


def test_a_range_too_large_is_exit_2_at_once(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    t0 = time.perf_counter()
    assert main(["sweep", "--vary", "a=0.08:0.10:100000000", "--serial", "--no-plot"]) == 2
    assert time.perf_counter() - t0 < 2.0 and "more than the 1000000 designs" in capsys.readouterr().err
    assert not (tmp_path / "sweep.csv").exists()


@pytest.mark.slow
def test_sigint_keeps_whole_rows_and_resume_completes(tmp_path, run):
    args = ["--vary", "a=0.08:0.10:5", "--vary", "L=0.31:0.35:4", "--rate", "300", "--serial", "--no-plot"]
    ref = run(args + ["--out", "full.csv"], tmp_path)
    assert ref.returncode == EXIT_OK, ref.stderr
    p = subprocess.Popen([sys.executable, "-m", "rpm_casadi", "sweep", *args, "--out", "part.csv"], cwd=tmp_path,
                         env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline:
            if (tmp_path / "part.csv").exists() and len(read_sweep_csv(tmp_path / "part.csv")[1]) >= 2:
                break
            time.sleep(0.02)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == EXIT_INTERRUPTED, err
    n_done = len(read_sweep_csv(tmp_path / "part.csv")[1])
    assert 2 <= n_done < 20
    r = run(args + ["--out", "part.csv", "--resume"], tmp_path)
    assert r.returncode == EXIT_OK, r.stderr
    assert f"{20 - n_done} designs evaluated, {n_done} already in part.csv" in r.stdout
    assert (tmp_path / "part.csv").read_bytes() == (tmp_path / "full.csv").read_bytes()


# -- a real Dask cluster: one scheduler and two workers on 127.0.0.1 -------------------------
@pytest.fixture(scope="module")
def dask_scheduler(tmp_path_factory):
    pytest.importorskip("distributed")
    folder = tmp_path_factory.mktemp("dask")
    sched_file = folder / "scheduler.json"
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)], cwd=folder, env=ENV,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.time() + 60
        while not sched_file.exists() and time.time() < deadline:
            time.sleep(0.1)
        time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--host", "127.0.0.1",
                                           "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                                           "--local-directory", str(folder)], cwd=folder, env=ENV,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=90)
        yield address
    finally:
        for p in reversed(procs):  # the workers are killed: their graceful close waits for the scheduler
            p.terminate() if p is procs[0] else p.kill()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.mark.slow
def test_dask_cluster_equals_serial_row_for_row(tmp_path, dask_scheduler, run):
    # Four designs (two per worker; an indexed key and a value with a unit among the varied): each costs a
    # time-optimal solve on either side, and the row-for-row equality does not depend on their number.
    args = ["--vary", "a=85mm,95mm", "--vary", "m_links[3]=0.3,0.4", "--rate", "20", "--metrics",
            "peak-force,time-optimal", "--fmin", "-20", "--fmax", "20", "--topp-grid", "50", "--no-plot"]
    serial = run(args + ["--serial", "--out", "serial.csv"], tmp_path)
    assert serial.returncode == EXIT_OK, serial.stderr
    dist = run(args + ["--scheduler", dask_scheduler, "--out", "dask.csv"], tmp_path)
    assert dist.returncode == EXIT_OK, dist.stderr
    assert "Dask cluster at tcp://127.0.0.1" in dist.stdout and "(2 workers)" in dist.stdout
    h1, rows1 = read_sweep_csv(tmp_path / "serial.csv")
    h2, rows2 = read_sweep_csv(tmp_path / "dask.csv")
    assert h1 == h2 and len(rows1) == 4
    for a, b in zip(rows1, rows2, strict=True):
        assert a[-1] == b[-1]
        np.testing.assert_array_equal(np.array(a[:-1]), np.array(b[:-1]))
