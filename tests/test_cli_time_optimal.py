"""rpm-casadi solve --time-optimal, --path FILE, --trajectory FILE and the CSV's rate columns, end to end.

Small grids and rates keep every run to a few seconds (the SX virtual machine, see conftest).
"""

import contextlib
import io
import os
import re
import time
from types import SimpleNamespace

import numpy as np
import pytest

from reference import splittable
from rpm_casadi.cli.main import main
from rpm_casadi.io import read_forces_csv
from rpm_casadi.trajectories import PAPER_POSES

FMIN, FMAX = -3.0, 3.0
BOUNDS = ["--fmin", str(FMIN), "--fmax", str(FMAX)]
FAST = ["--grid", "60", "--rate", "400"]
#: Force excess over a bound accepted as rounding, relative to the range.
ROUND = 1e-9


def run(args, cwd):
    """The CLI in-process (``main(argv)`` in folder ``cwd``): an object with returncode, stdout, stderr."""
    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main([str(a) for a in args])
            except SystemExit as exc:  # argparse's own errors
                code = exc.code if isinstance(exc.code, int) else 2
    finally:
        os.chdir(here)
    return SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


def durations(stdout):
    """The printed per-phase durations: {mode: T}, and the total (None without one)."""
    per = {m: float(t) for m, t in re.findall(r"^(1R2T|2R1T): time-optimal duration: ([0-9.eE+-]+) s", stdout, re.M)}
    total = re.search(r"^total: time-optimal duration: ([0-9.eE+-]+) s", stdout, re.M)
    return per, (float(total.group(1)) if total else None)


def within_bounds(c):
    F = np.column_stack([c[f"f{i}"] for i in range(1, 5)])
    return bool(np.all(F <= FMAX + ROUND * (FMAX - FMIN)) and np.all(F >= FMIN - ROUND * (FMAX - FMIN)))


def one_line_error(r, code, *texts):
    assert r.returncode == code, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    for t in texts:
        assert t in lines[0], lines[0]


def nothing_written(folder):
    return not any(p.suffix in (".png", ".csv") and p.name.startswith("forces") for p in folder.iterdir())


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_each_mode(tmp_path, mode):
    r = run(["solve", "--time-optimal", "--mode", mode, *BOUNDS, *FAST, "--plot", "f.png"], tmp_path)
    assert r.returncode == 0, r.stderr
    c = read_forces_csv(tmp_path / "forces.csv")
    assert within_bounds(c) and np.all(c["feasible"] == 1)
    assert np.all(np.diff(c["t"]) > 0) and c["t"][0] == 0
    per, total = durations(r.stdout)
    assert total is None and per[mode] == pytest.approx(c["t"][-1], rel=1e-5)  # printed to 6 digits
    # The path is the paper's segment: rest at both ends, the paper's poses.
    q = np.column_stack([c[k] for k in ("theta", "x", "z")] if mode == "1R2T" else [c[k] for k in
                                                                                    ("theta", "phi", "z")])
    assert np.allclose(q[[0, -1]], PAPER_POSES[mode], atol=1e-12)
    assert np.allclose([c[k][[0, -1]] for k in ("dtheta", "dphi", "dx", "dz")], 0, atol=1e-9)
    # Faster than the paper's 5 s by far, and an actuator at its bound somewhere (bang-bang).
    assert 0.01 < c["t"][-1] < 5
    F = np.column_stack([c[f"f{i}"] for i in range(1, 5)])
    assert np.mean(np.any(np.isclose(np.abs(F), 3, rtol=1e-4), axis=1)) > 0.5
    assert "method exact" in r.stdout and "at a force bound: f" in r.stdout and "retimed in" in r.stdout
    assert (tmp_path / "f.png").stat().st_size > 10_000 and (tmp_path / "f-phase.png").stat().st_size > 10_000


def test_scenario_each_phase_on_its_own(tmp_path):
    r = run(["solve", "--time-optimal", *BOUNDS, *FAST, "--no-plot"], tmp_path)
    assert r.returncode == 0, r.stderr
    c = read_forces_csv(tmp_path / "forces.csv")
    first, second = c["mode"] == "1R2T", c["mode"] == "2R1T"
    per, total = durations(r.stdout)
    assert per["1R2T"] == pytest.approx(c["t"][first][-1], rel=1e-5)
    # t runs on over the switch: the 2R1T phase starts where the 1R2T one ends, at rest at the switch pose.
    assert c["t"][second][0] == c["t"][first][-1]
    assert per["2R1T"] == pytest.approx(c["t"][second][-1] - c["t"][second][0], rel=1e-5)
    assert total == pytest.approx(c["t"][-1], rel=1e-5)
    assert np.all(np.diff(c["t"][first]) > 0) and np.all(np.diff(c["t"][second]) > 0)
    k = np.flatnonzero(second)[0]
    assert np.allclose([c[n][k - 1:k + 1] for n in ("theta", "phi", "x", "dtheta", "dx", "dz")], 0, atol=1e-9)
    assert within_bounds(c) and np.all(c["feasible"] == 1)


def test_vmax_bounds_the_actuator_speeds(tmp_path):
    v = 0.05
    r = run(["solve", "--time-optimal", "--mode", "1R2T", *BOUNDS, "--vmax", f"{v * 1e3:g}mm/s,50mm/s,50mm/s,2deg/s",
             *FAST, "--no-plot"], tmp_path)
    assert r.returncode == 0, r.stderr
    c = read_forces_csv(tmp_path / "forces.csv")
    t = c["t"]
    # Mean speeds over each sample interval (a bound on the speed bounds them too).
    for i, vmax in enumerate([v, v, v, np.radians(2)]):
        assert np.max(np.abs(np.diff(c[f"d{i + 1}"]) / np.diff(t))) <= vmax * (1 + 1e-6)
    assert "at a speed bound: d" in r.stdout
    free = run(["solve", "--time-optimal", "--mode", "1R2T", *BOUNDS, *FAST, "--no-plot", "--out", "free.csv"],
               tmp_path)
    assert durations(free.stdout)[0]["1R2T"] < durations(r.stdout)[0]["1R2T"]


def test_path_file(tmp_path):
    (tmp_path / "wp.csv").write_text("theta,x,z\n0.17,-0.03,0.25\n0.1,-0.01,0.245\n0,0,0.23\n")
    r = run(["solve", "--time-optimal", "--path", "wp.csv", *BOUNDS, *FAST, "--no-plot"], tmp_path)  # mode inferred
    assert r.returncode == 0, r.stderr
    c = read_forces_csv(tmp_path / "forces.csv")
    assert set(c["mode"]) == {"1R2T"} and within_bounds(c) and np.all(c["feasible"] == 1)
    assert np.allclose([c["theta"][0], c["x"][0], c["z"][0]], [0.17, -0.03, 0.25], atol=1e-12)
    assert np.allclose([c["theta"][-1], c["x"][-1], c["z"][-1]], [0, 0, 0.23], atol=1e-12)
    assert durations(r.stdout)[0]["1R2T"] == pytest.approx(c["t"][-1], rel=1e-5)
    # With --duration and no --time-optimal: the quintic law over that duration, through the middle waypoint.
    r = run(["solve", "--path", "wp.csv", "--mode", "1r2t", "--duration", "0.5", "--rate", "40", "--no-plot",
             "--out", "q.csv"], tmp_path)
    assert r.returncode == 0, r.stderr
    q = read_forces_csv(tmp_path / "q.csv")
    assert q["t"][-1] == 0.5 and len(q["t"]) == 21
    pts = np.column_stack([q["theta"], q["x"], q["z"]])
    assert np.min(np.linalg.norm(pts - [0.1, -0.01, 0.245], axis=1)) < 0.01


def _write_trajectory(path, c, rates):
    names = ["t", "theta", "x", "z"] + (["dtheta", "dx", "dz", "ddtheta", "ddx", "ddz"] if rates else [])
    rows = [",".join(names)] + [",".join(repr(float(c[n][i])) for n in names) for i in range(len(c["t"]))]
    path.write_text("\n".join(rows) + "\n")


def test_trajectory_file_matches_solve(tmp_path):
    """A quintic written as a trajectory file gives the forces of solve on that quintic.

    With the rates in the file they are the same numbers. Without, the rates come from
    the quintic interpolating spline; along a segment every coordinate of the paper's
    motion is a polynomial of degree 5 in t, which a not-a-knot quintic spline reproduces
    exactly, so the forces agree to rounding (1e-9 of the peak force).
    """
    r = run(["solve", "--mode", "1R2T", "--duration", "0.5", "--rate", "60", "--no-plot", "--out", "q.csv"], tmp_path)
    assert r.returncode == 0, r.stderr
    q = read_forces_csv(tmp_path / "q.csv")
    for rates in (True, False):
        _write_trajectory(tmp_path / "traj.csv", q, rates)
        r = run(["solve", "--trajectory", "traj.csv", "--no-plot", "--out", "a.csv"], tmp_path)
        assert r.returncode == 0, r.stderr
        assert ("quintic spline through the samples" in r.stdout) is not rates
        a = read_forces_csv(tmp_path / "a.csv")
        assert np.array_equal(a["t"], q["t"])
        F, G = (np.column_stack([c[f"f{i}"] for i in range(1, 5)]) for c in (a, q))
        if rates:
            assert np.array_equal(F, G)
        else:
            assert np.allclose(F, G, rtol=0, atol=1e-9 * np.abs(G).max())
            assert not np.array_equal(a["ddtheta"], q["ddtheta"])  # the spline's, not the file's


def test_rate_columns_against_finite_differences(tmp_path):
    """dtheta..ddz against central differences of the CSV's own theta..z columns (2R1T: x = z tan(theta))."""
    for mode in ("2R1T", "1R2T"):
        r = run(["solve", "--mode", mode, "--duration", "0.5", "--rate", "4000", "--no-plot"], tmp_path)
        assert r.returncode == 0, r.stderr
        c = read_forces_csv(tmp_path / "forces.csv")
        h = c["t"][1] - c["t"][0]
        for n in ("theta", "phi", "x", "z"):
            v, d, dd = c[n], c["d" + n], c["dd" + n]
            fd1 = (v[2:] - v[:-2]) / (2 * h)
            fd2 = (v[2:] - 2 * v[1:-1] + v[:-2]) / h**2
            scale1, scale2 = max(np.abs(d).max(), 1e-3), max(np.abs(dd).max(), 1e-3)
            assert np.allclose(d[1:-1], fd1, rtol=0, atol=1e-5 * scale1), (mode, n)
            assert np.allclose(dd[1:-1], fd2, rtol=0, atol=1e-4 * scale2), (mode, n)
        if mode == "2R1T":
            assert np.abs(c["dx"]).max() > 0.01  # the chain rule at work
        else:
            assert np.all(c["dphi"] == 0) and np.all(c["ddphi"] == 0)


def test_infeasible_bound_exit_3_nothing_written(tmp_path):
    r = run(["solve", "--time-optimal", "--mode", "1R2T", "--fmin", "-0.1", "--fmax", "0.1", *FAST], tmp_path)
    one_line_error(r, 3, "infeasible", "static load", "s = 0", "theta=")
    assert nothing_written(tmp_path)
    r = run(["solve", "--time-optimal", *BOUNDS[:2], "--fmax", "3,3,3,0.3", *FAST], tmp_path)
    assert r.returncode == 3 and "phase" in r.stderr and "s = " in r.stderr, r.stderr
    assert nothing_written(tmp_path)


BAD_PATHS = [
    ("theta,x\n0.1,0\n0,0.01\n", 2, "line 1", "missing column z"),
    ("theta,x,z,w\n0.1,0,0.23,1\n0,0,0.24,1\n", 2, "line 1 column 4", "unknown column 'w'"),
    ("theta,x,z\n0.1,0,0.23\n", 2, "1 waypoint", "at least 2"),
    ("theta,x,z\n0.1,0,0.23\n0,nan,0.24\n", 2, "line 3 column 2 (x)", "not a finite number"),
    ("theta,x,z\n0.1,0,0.23\n0,abc,0.24\n", 2, "line 3 column 2 (x)", "not a number"),
    ("theta,x,z\n0.1,0,0.23\n\n0,0,2.5\n", 1, "line 4", "out of reach"),
    ("theta,x,z\n0.1,0,0.23\n0.1,0,0.23\n", 2, "lines 2 and 3", "same pose"),
]


@pytest.mark.parametrize("text,code,where,what,time_opt",
                         [(*case, False) for case in BAD_PATHS] + [(*BAD_PATHS[i], True) for i in (0, 3, 5)])
def test_bad_path_files(tmp_path, text, code, where, what, time_opt):
    (tmp_path / "bad.csv").write_text(text)
    extra = ["--time-optimal", *BOUNDS] if time_opt else []
    r = run(["solve", "--path", "bad.csv", "--mode", "1R2T", *extra, "--rate", "50"], tmp_path)
    one_line_error(r, code, "--path bad.csv", where, what)
    assert nothing_written(tmp_path)


BAD_TRAJECTORIES = [
    ("theta,x,z\n0,0,0.23\n0,0,0.24\n", 2, "line 1", "missing column t"),
    ("t,theta,x,z\n0,0,0,0.23\n0.1,0,0,0.231\n0.1,0,0,0.232\n", 2, "line 4 column 1", "increase strictly"),
    ("t,theta,x,z,dtheta\n0,0,0,0.23,0\n0.1,0,0,0.231,0\n", 2, "line 1", "missing column dx, dz"),
    ("t,theta,phi,z,dtheta,dphi,dz\n" + "".join(f"{k / 10},0,0,{0.23 + k / 1000},0,0,0.01\n" for k in range(3)),
     2, "line 1", "missing column x"),  # another mode's file with --mode 1R2T
    ("t,theta,x,z\n0,0,0,0.23\n0.1,0,0,0.231\n0.2,0,0,0.232\n", 2, "3 samples", "at least 6"),
    ("t,theta,x,z\n0,0,0,0.23\ninf,0,0,0.231\n", 2, "line 3 column 1 (t)", "not a finite number"),
]


@pytest.mark.parametrize("text,code,where,what", BAD_TRAJECTORIES)
def test_bad_trajectory_files(tmp_path, text, code, where, what):
    (tmp_path / "bad.csv").write_text(text)
    r = run(["solve", "--trajectory", "bad.csv", "--mode", "1R2T"], tmp_path)
    one_line_error(r, code, "--trajectory bad.csv", where, what)
    assert nothing_written(tmp_path)


@pytest.mark.parametrize("args,text", [
    (["--mode", "1R2T", "--path", "wp.csv", "--start", "theta=0,x=0,z=0.23", "--end", "theta=0,x=0,z=0.24"],
     "--path and --start"),
    (["--trajectory", "wp.csv", "--time-optimal", *BOUNDS], "--trajectory and --time-optimal"),
    (["--trajectory", "wp.csv", "--rate", "10"], "own sample times"),
    (["--time-optimal", "--fmin", "-3", "--fmax", "inf"], "finite --fmin and --fmax"),
    (["--time-optimal", "--fmin", "-3"], "finite --fmin and --fmax"),
    (["--time-optimal", *BOUNDS, "--min-duration"], "--time-optimal and --min-duration"),
    (["--time-optimal", *BOUNDS, "--compare-methods"], "--time-optimal and --compare-methods"),
    (["--grid", "10"], "--grid needs --time-optimal"),
    (["--time-optimal", *BOUNDS, "--vmax", "0.1,0.2"], "--vmax"),
    (["--time-optimal", *BOUNDS, "--vmax", "10deg/s"], "takes no unit"),
    (["--time-optimal", *BOUNDS, "--plot", "-"], "two figures"),
    (["--time-optimal", *BOUNDS, "--mode", "1R2T", "--grid", "2"], "at least 3 gridpoints"),
    (["--time-optimal", *BOUNDS, "--mode", "1R2T", "--grid", "100000000"], "at most"),
    (["--time-optimal", "--fmin", "-1e300", "--fmax", "1e300", "--mode", "1R2T"], "numerically infinite"),
    (["--time-optimal", "--fmin", "-1e300", "--fmax", "1e300"], "numerically infinite"),
])
def test_conflicting_options(tmp_path, args, text):
    (tmp_path / "wp.csv").write_text("theta,x,z\n0.1,0,0.23\n0,0,0.24\n")
    r = run(["solve", *args], tmp_path)
    one_line_error(r, 2, text)
    assert nothing_written(tmp_path)


def test_phase_figure_path_checked_before_work(tmp_path):
    (tmp_path / "f-phase.png").mkdir()
    r = run(["solve", "--time-optimal", "--mode", "1R2T", *BOUNDS, *FAST, "--plot", "f.png"], tmp_path)
    one_line_error(r, 2, "f-phase.png", "folder")
    assert not (tmp_path / "forces.csv").exists() and not (tmp_path / "f.png").exists()


def test_grid_too_coarse_is_usage_and_every_accepted_grid_solves(tmp_path):
    """--grid 2 used to report "the path cannot be left from rest" (exit 3) on a path that --grid 3 and 1000
    solve: it is refused (exit 2, naming the minimum), and the coarsest accepted grids solve."""
    r = run(["solve", "--time-optimal", "--mode", "1R2T", *BOUNDS, "--grid", "2", "--rate", "400", "--no-plot"],
            tmp_path)
    one_line_error(r, 2, "--grid", "at least 3")
    for grid in ("3", "4", "7"):
        r = run(["solve", "--time-optimal", "--mode", "1R2T", *BOUNDS, "--grid", grid, "--rate", "400", "--no-plot"],
                tmp_path)
        assert r.returncode == 0, r.stderr


def test_huge_grid_refused_before_any_work(tmp_path):
    t0 = time.perf_counter()
    r = run(["solve", "--time-optimal", "--mode", "1R2T", *BOUNDS, "--grid", "100000000", "--no-plot"], tmp_path)
    one_line_error(r, 2, "--grid 100000000", "at most")
    assert time.perf_counter() - t0 < 5 and nothing_written(tmp_path)
    # below the hard limit, the memory estimate decides
    r = run(["solve", "--time-optimal", *BOUNDS, "--grid", "150000", "--no-plot"], tmp_path)  # two phases
    one_line_error(r, 2, "gridpoints would need about", "lower --grid")


def test_very_wide_bounds_advise_what_can_be_changed(tmp_path):
    """A very fast motion gives too few samples: the advice is --rate or tighter bounds, not --duration
    (which --time-optimal refuses)."""
    r = run(["solve", "--time-optimal", "--mode", "1R2T", "--fmin", "-1e6", "--fmax", "1e6", "--grid", "30",
             "--rate", "400", "--no-plot"], tmp_path)
    one_line_error(r, 2, "time-optimal motion", "raise --rate", "Hz or more", "--fmin/--fmax")
    assert "--duration" not in r.stderr and nothing_written(tmp_path)
    need = int(re.search(r"to (\d+) Hz or more", r.stderr).group(1))
    r = run(["solve", "--time-optimal", "--mode", "1R2T", "--fmin", "-1e6", "--fmax", "1e6", "--grid", "30",
             "--rate", str(need), "--no-plot"], tmp_path)
    assert r.returncode == 0, r.stderr


def test_reserve_keeps_a_share_of_the_bounds_free(tmp_path):
    """--reserve 0.25 with bounds of 6: a slower motion whose generalised forces can be split within 0.75 of
    the box (a numpy null-space check on the CSV's motion), while the CSV's forces are split within the full
    bounds."""
    from rpm_casadi import Mechanism

    WIDE = ["--fmin", "-6", "--fmax", "6"]

    plain = run(["solve", "--time-optimal", "--mode", "1R2T", *WIDE, *FAST, "--no-plot", "--out", "a.csv"], tmp_path)
    r = run(["solve", "--time-optimal", "--mode", "1R2T", *WIDE, *FAST, "--reserve", "0.25", "--no-plot",
             "--out", "b.csv"], tmp_path)
    assert plain.returncode == 0 and r.returncode == 0, r.stderr
    assert "planned with 0.25 of every bound kept free" in r.stdout
    assert durations(r.stdout)[0]["1R2T"] > 1.05 * durations(plain.stdout)[0]["1R2T"]
    c = read_forces_csv(tmp_path / "b.csv")
    F = np.column_stack([c[f"f{i}"] for i in range(1, 5)])
    assert np.all(np.abs(F) <= 6 * (1 + ROUND))
    q = np.column_stack([c[k] for k in ("theta", "x", "z")])
    qd = np.column_stack([c[k] for k in ("dtheta", "dx", "dz")])
    qdd = np.column_stack([c[k] for k in ("ddtheta", "ddx", "ddz")])
    st = Mechanism("1R2T", compiled=False).state(q, qd, qdd)
    assert splittable(st.J, st.tau, -0.75 * 6, 0.75 * 6, tol=1e-6).all()
    one_line_error(run(["solve", "--reserve", "0.2", "--no-plot"], tmp_path), 2, "--reserve needs --time-optimal")
    one_line_error(run(["solve", "--time-optimal", *BOUNDS, "--reserve", "1", "--no-plot"], tmp_path), 2,
                   "--reserve", "[0, 1)")
