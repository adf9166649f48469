"""rpm-casadi capability end to end, in a temporary folder (in-process, plus one real process)."""

import math
import subprocess

import numpy as np
import pytest
from scipy.optimize import linprog

from rpm_casadi import ForceSplit, Mechanism
from rpm_casadi.analysis import Grid
from rpm_casadi.cli.main import main
from rpm_casadi.force_capability import capability_map
from rpm_casadi.io import CAPABILITY_HEADER, read_capability_csv

HEADER_START = "mode,theta,phi,x,z,reachable,feasible,margin,accel_iso"
DEG = math.pi / 180


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_header_constant():
    assert ",".join(CAPABILITY_HEADER).startswith(HEADER_START)
    assert len(set(CAPABILITY_HEADER)) == len(CAPABILITY_HEADER)


def test_one_mode_csv_with_masked_cells(in_tmp, capsys, params):
    args = ["capability", "--mode", "1r2t", "--fmin", "-2.6", "--fmax", "2.6", "--payload", "20g", "--z", "310mm",
            "--grid", "9", "--theta-range", "-30deg,30deg", "--x-range", "-80mm,80mm", "--out", "c.csv",
            "--plot", "c.png"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert (in_tmp / "c.png").stat().st_size > 10_000
    with open(in_tmp / "c.csv") as fh:
        assert fh.readline().strip().startswith(HEADER_START)
    c = read_capability_csv(in_tmp / "c.csv")
    assert len(c["mode"]) == 81 and set(c["mode"]) == {"1R2T"}
    assert c["theta"].min() == pytest.approx(-30 * DEG) and c["x"].max() == pytest.approx(0.080)
    assert np.all(c["z"] == 0.31) and np.all(c["phi"] == 0) and np.all(c["payload"] == 0.02)
    masked = c["reachable"] == 0
    assert np.array_equal(masked, np.abs(c["theta"]) > math.asin((params.L - 0.31) / params.a))
    assert 0 < masked.sum() < 81
    for h in CAPABILITY_HEADER[6:-2]:
        assert np.isnan(c[h][masked]).all(), h
    assert np.all(np.isnan(c["accel_phi_pos"])) and np.all(np.isnan(c["accel_phi_neg"]))
    feasible = c["feasible"] == 1
    assert set(np.unique(c["feasible"][~masked])) <= {0.0, 1.0}
    assert np.array_equal(feasible, c["margin"] >= 0)
    for h in ("accel_iso", "accel_theta_pos", "accel_x_neg", "accel_z_pos"):
        assert np.all(np.isfinite(c[h][feasible])) and np.all(np.isnan(c[h][~feasible])), h
    # Feasibility against an LP, cell by cell.
    mech = Mechanism("1R2T")
    reach = np.flatnonzero(~masked)
    q = np.column_stack([c["theta"], c["x"], c["z"]])[reach]
    J = mech.jacobian(q)
    G = mech.gravity(q) + np.array([0, 0, 0.02 * params.g])
    for k, i in enumerate(reach):
        r = linprog(np.zeros(4), A_eq=J[k].T, b_eq=G[k], bounds=[(-2.6, 2.6)] * 4, method="highs")
        if abs(c["margin"][i]) > 1e-7:
            assert (r.status == 0) == feasible[i]
    # The same numbers as the Python API.
    m = capability_map("1R2T", split=ForceSplit(fmin=-2.6, fmax=2.6), payload=0.02,
                       grid=Grid(z=0.31, size=9, theta_range=(-30 * DEG, 30 * DEG), second_range=(-0.08, 0.08)))
    assert np.array_equal(c["margin"], m.values("margin"), equal_nan=True)
    assert np.array_equal(c["accel_x_pos"], m.values("accel_pos")[:, 1], equal_nan=True)
    assert f"masked: {int(masked.sum())} unreachable" in out and "wrote c.csv, c.png" in out
    assert "wrench-feasible" in out and "switch configuration" in out


def test_default_draws_both_modes_with_the_dme_defaults(in_tmp, capsys):
    assert main(["capability", "--fmin", "-3", "--fmax", "3,3,3,1.5", "--grid", "5", "--no-plot"]) == 0
    c = read_capability_csv(in_tmp / "capability.csv")
    assert list(dict.fromkeys(c["mode"])) == ["1R2T", "2R1T"] and len(c["mode"]) == 50
    one = c["mode"] == "1R2T"
    assert c["theta"].min() == pytest.approx(-15 * DEG) and c["x"][one].max() == pytest.approx(0.05)
    assert c["phi"][~one].max() == pytest.approx(15 * DEG) and np.all(c["z"] == 0.23)
    assert np.allclose(c["x"][~one], 0.23 * np.tan(c["theta"][~one]))
    assert np.all(np.isnan(c["accel_x_pos"][~one])) and np.all(np.isnan(c["accel_phi_pos"][one]))
    assert not (in_tmp / "capability.png").exists()


def test_stdout_output(in_tmp, capfd):
    assert main(["capability", "--mode", "2R1T", "--fmin", "-3", "--fmax", "3", "--grid", "3", "--out", "-",
                 "--no-plot"]) == 0
    cap = capfd.readouterr()
    assert cap.out.startswith(HEADER_START) and len(cap.out.strip().splitlines()) == 10
    assert "force capability maps" in cap.err


@pytest.mark.parametrize("args, status, text", [
    (["--fmax", "3"], 2, "--fmin"),
    (["--fmin", "-3", "--fmax", "inf"], 2, "finite"),
    (["--fmin", "3", "--fmax", "-3"], 2, "fmin"),
    (["--fmin", "-3", "--fmax", "3,3"], 2, "4 comma-separated"),
    (["--fmin", "-3", "--fmax", "3", "--payload", "-1"], 2, "--payload"),
    (["--fmin", "-3", "--fmax", "3", "--payload", "1m"], 2, "not a unit of mass"),
    (["--fmin", "-3", "--fmax", "3", "--length", "0"], 2, "--length"),
    (["--fmin", "-3", "--fmax", "3", "--length", "1e9"], 2, "--length: length must be from"),     # issue 18, item 5
    (["--fmin", "-3", "--fmax", "3", "--length", "1e-300"], 2, "--length: length must be from"),
    (["--fmin", "-1e300", "--fmax", "1e300"], 2, "must be finite on every actuator"),            # issue 18, item 8
    (["--fmin", "-3", "--fmax", "3", "--theta-range", "-1e300,1e300"], 2, "--theta-range: -1e+300,1e+300 rad is not"),
    (["--fmin", "-3", "--fmax", "3", "--theta-range", "-100deg,10deg"], 2, "--theta-range: theta range must lie"),
    (["--fmin", "-3", "--fmax", "3", "--mode", "1R2T", "--x-range", "-1e300,1e300"], 2, "--x-range: -1e+300,1e+300 m"),
    (["--fmin", "-3", "--fmax", "3", "--mode", "2R1T", "--x-range", "-1mm,1mm"], 2, "applies to the 1R2T"),
    (["--fmin", "-3", "--fmax", "3", "--grid", "1"], 2, "from 2 to"),
    (["--fmin", "-3", "--fmax", "3", "--z", "400mm"], 1, "limb 1"),
    (["--fmin", "-3", "--fmax", "3", "--grid", "1001"], 2, "GB"),
    (["--fmin", "-3", "--fmax", "3", "--plot", "fig.nosuchformat"], 2, "cannot write figures"),
])
def test_failures_exit_nonzero_with_one_line_and_no_file(in_tmp, capsys, args, status, text):
    try:
        code = main(["capability", "--grid", "3", *args])
    except SystemExit as exc:  # usage errors found by argparse itself
        code = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == status and len(err) == 1 and text in err[0], err
    assert list(in_tmp.iterdir()) == []


def test_failure_while_writing_leaves_no_file(in_tmp, capsys, monkeypatch):
    import rpm_casadi.plotting.capability as cmd  # imported by the command when it draws

    def broken(*args, **kw):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(cmd, "render_capability", broken)
    assert main(["capability", "--fmin", "-3", "--fmax", "3", "--grid", "3", "--mode", "2R1T"]) == 1
    assert list(in_tmp.iterdir()) == []


def test_exit_status_one_stderr_line_then_a_run(tmp_path, monkeypatch, capfd):
    def run(*args):
        monkeypatch.chdir(tmp_path)
        capfd.readouterr()
        code = main(["capability", *args])
        out, err = capfd.readouterr()
        return subprocess.CompletedProcess(args, code, out, err)

    r = run("--mode", "2R1T", "--fmin", "-3", "--fmax", "3", "--phi-range", "oops")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--phi-range" in r.stderr
    assert list(tmp_path.iterdir()) == []
    r = run("--mode", "2R1T", "--fmin", "-3", "--fmax", "3", "--grid", "5", "--theta-range", "-10deg,10deg")
    assert r.returncode == 0, r.stderr
    assert len(read_capability_csv(tmp_path / "capability.csv")["mode"]) == 25
    assert (tmp_path / "capability.png").stat().st_size > 10_000
