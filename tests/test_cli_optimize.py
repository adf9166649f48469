"""rpm-casadi optimize end to end, in-process in a temporary folder: outputs, the summary, bad input (exit codes, one
line, no file)."""

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from rpm_casadi import DEFAULT_PARAMETERS, Mechanism
from rpm_casadi.cli.main import main
from rpm_casadi.io import FORCES_HEADER, read_forces_csv


@pytest.fixture
def run(tmp_path, monkeypatch, capfd):
    """Run ``rpm-casadi optimize ARGS`` in tmp_path: (returncode, stdout, stderr) as a namespace."""
    monkeypatch.chdir(tmp_path)

    def _run(args, cwd=None):
        capfd.readouterr()
        code = main(["optimize", *args])
        out, err = capfd.readouterr()
        return SimpleNamespace(returncode=code, stdout=out, stderr=err)

    return _run


@pytest.mark.slow
def test_reconfiguration_through_a_fixed_switch(tmp_path, run):
    # (10 intervals per phase: the checks are of the output's structure, the switch and the bounds, none of the
    # optimum's accuracy)
    r = run(["--objective", "effort", "--duration", "2", "--fmin=-5", "--fmax", "5", "--intervals", "10",
             "--switch", "theta=0,z=230mm", "--rate", "200"], tmp_path)
    assert r.returncode == 0, r.stderr
    for name in ("optimal.csv", "optimal.png", "optimal-path.png"):
        assert (tmp_path / name).stat().st_size > 1000
    with open(tmp_path / "optimal.csv") as fh:
        assert tuple(fh.readline().strip().split(",")) == FORCES_HEADER
    c = read_forces_csv(tmp_path / "optimal.csv")
    modes = c["mode"]
    assert modes[0] == "1R2T" and modes[-1] == "2R1T"
    # The switch sample appears once per mode, at the same time and pose (phi = 0, x = z tan(theta) = 0).
    i = int(np.argmax(modes == "2R1T"))
    assert c["t"][i - 1] == pytest.approx(c["t"][i]) == pytest.approx(2.0)
    for col, want in (("theta", 0.0), ("phi", 0.0), ("x", 0.0), ("z", 0.23)):
        assert c[col][i - 1] == pytest.approx(want, abs=1e-9) and c[col][i] == pytest.approx(want, abs=1e-9)
    assert np.all(c["feasible"] == 1)
    assert np.all(np.abs(np.column_stack([c[f"f{k}"] for k in range(1, 5)])) <= 5 + 1e-9)
    # The CSV's actuator values are the model's at the CSV's poses.
    m = Mechanism("2R1T")
    q = np.column_stack([c["theta"], c["phi"], c["z"]])[i:]
    np.testing.assert_allclose(m.ik(q), np.column_stack([c[f"d{k}"] for k in range(1, 5)])[i:], atol=1e-12)
    out = r.stdout
    assert "objective effort:" in out and "switch configuration: theta=0.0000deg" in out
    assert "IPOPT: Solve_Succeeded" in out and "largest bound violation between the nodes" in out
    assert "peak |f_i|" in out


def test_one_mode_time_to_stdout(tmp_path, run):
    r = run(["--mode", "2R1T", "--fmin=-5", "--fmax", "5", "--intervals", "20", "--no-plot", "--out", "-"],
            tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert tuple(lines[0].split(",")) == FORCES_HEADER
    assert "objective time:" in r.stderr
    t_end = float(lines[-1].split(",")[0])
    assert 0 < t_end < 1 and math.isfinite(t_end)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args, status, text", [
    (["--objective", "fastest"], 2, "unknown objective"),
    (["--objective", "effort"], 2, "needs a duration"),
    (["--fmin", "5", "--fmax=-5"], 2, "greater than fmax"),
    (["--mode", "1R2T", "--start", "theta=0,x=0,z=500mm", "--end", "theta=0,x=0,z=230mm"], 1, "limb"),
    (["--fmin=-0.5", "--fmax", "0.5"], 3, "static load"),
    # (infeasible on any grid: on 4 intervals IPOPT proves it in a quarter of the time it takes on 10)
    pytest.param(["--mode", "1R2T", "--objective", "effort", "--duration", "0.02", "--intervals", "4"], 3,
                 "Infeasible_Problem_Detected", marks=pytest.mark.slow),
    (["--mode", "1R2T", "--switch", "theta=0,z=230mm"], 2, "reconfiguration"),
    (["--switch", "theta=0,x=10mm,z=230mm"], 2, "not a switch configuration"),
    (["--margin", "-1mm"], 2, "margin"),
    # issue 18 item 7: the same start and end is no motion (it gave a 1 ms one)
    (["--mode", "1R2T", "--start", "theta=0,x=0,z=230mm", "--end", "theta=0,x=0,z=230mm"], 2, "same pose"),
    (["--start", "theta=0,x=0,z=230mm", "--switch", "theta=0,z=230mm"], 2, "fixed switch configuration"),
    (["--method", "zero-reaction", "--weights", "1,2,3,4"], 2, "does not use weights"),
])
def test_bad_input(tmp_path, run, args, status, text):
    base = [] if any(a.startswith("--fmin") for a in args) else ["--fmin=-5", "--fmax", "5"]
    r = run([*base, *args, *([] if "--intervals" in args else ["--intervals", "10"])], tmp_path)
    assert r.returncode == status, (r.stdout, r.stderr)
    err = [ln for ln in r.stderr.splitlines() if not ln.startswith("CasADi")]
    assert len(err) == 1 and text in err[0], r.stderr
    assert err[0].startswith("rpm-casadi optimize:")
    assert list(tmp_path.iterdir()) == []


def test_start_outside_a_mechanism_limit(tmp_path, run):
    dataclasses.replace(DEFAULT_PARAMETERS, d4_range=(-0.05, 0.05)).save(tmp_path / "p.toml")
    r = run(["--mode", "1R2T", "--fmin=-5", "--fmax", "5", "--intervals", "10", "--params", "p.toml"], tmp_path)
    assert r.returncode == 1
    assert "start pose breaks the mechanism limit d4" in r.stderr and "d4_range" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "optimal.csv").exists()
