"""rpm-casadi dme end to end, in a temporary folder (in-process, plus one real process)."""

import math
import subprocess

import numpy as np
import pytest

from rpm_casadi.analysis import Grid, dme_map
from rpm_casadi.cli.main import attach_negative_values, main
from rpm_casadi.io import DME_HEADER, read_dme_csv

HEADER_START = "mode,theta,phi,x,z,reachable,rank_R,omega_R,omega_T"
DEG = math.pi / 180


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_header_constant():
    assert ",".join(DME_HEADER).startswith(HEADER_START)
    assert len(set(DME_HEADER)) == len(DME_HEADER)


def test_one_mode_csv_with_masked_cells(in_tmp, capsys, params):
    args = ["dme", "--mode", "1r2t", "--z", "310mm", "--grid", "9", "--theta-range", "-30deg,30deg",
            "--x-range", "-80mm,80mm", "--out", "m.csv", "--plot", "m.png"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert (in_tmp / "m.png").stat().st_size > 10_000
    with open(in_tmp / "m.csv") as fh:
        assert fh.readline().strip().startswith(HEADER_START)
    c = read_dme_csv(in_tmp / "m.csv")
    assert len(c["mode"]) == 81 and set(c["mode"]) == {"1R2T"}
    # SI units: theta in rad, x and z in m; phi = 0 in 1R2T.
    assert c["theta"].min() == pytest.approx(-30 * DEG) and c["x"].max() == pytest.approx(0.080)
    assert np.all(c["z"] == 0.31) and np.all(c["phi"] == 0)
    masked = c["reachable"] == 0
    assert 0 < masked.sum() < 81 and set(np.unique(c["reachable"])) == {0.0, 1.0}
    later = [h for h in DME_HEADER if h not in ("mode", "theta", "phi", "x", "z", "reachable", "near_singular")]
    for h in later:
        assert np.isnan(c[h][masked]).all() and np.isfinite(c[h][~masked]).all(), h
    # Unreachable exactly where a limb cannot reach: |theta| > asin((L - z) / a).
    assert np.array_equal(masked, np.abs(c["theta"]) > math.asin((params.L - 0.31) / params.a))
    assert np.all(c["rank_R"][~masked] == 1) and np.all(c["omega_R"][~masked] == 1)
    # The same numbers as the Python API.
    m = dme_map("1R2T", grid=Grid(z=0.31, size=9, theta_range=(-30 * DEG, 30 * DEG), second_range=(-0.08, 0.08)))
    assert np.array_equal(c["omega_T"], m.indices.omega_T, equal_nan=True)
    assert np.array_equal(c["volume_T"], m.indices.translational.volume, equal_nan=True)
    assert f"masked: {int(masked.sum())} unreachable" in out and "wrote m.csv, m.png" in out


def test_default_draws_both_modes(in_tmp, capsys):
    assert main(["dme", "--grid", "7", "--phi-range", "-10deg,0.1"]) == 0
    out = capsys.readouterr().out
    c = read_dme_csv(in_tmp / "dme.csv")
    assert list(c["mode"][[0, 48, 49, -1]]) == ["1R2T", "1R2T", "2R1T", "2R1T"]
    two = c["mode"] == "2R1T"
    assert c["phi"][two].min() == pytest.approx(-10 * DEG) and c["phi"][two].max() == pytest.approx(0.1)
    assert np.allclose(c["x"][two], 0.23 * np.tan(c["theta"][two]))
    assert c["reachable"].all() and np.all(c["rank_R"][two] == 2)
    assert (in_tmp / "dme.png").stat().st_size > 20_000
    for text in ("within reach: 49 of 49 (100.0 %)", "omega_R = 1 by definition", "best", "worst",
                 'claim "isotropy is better for theta in (-10, 10) deg" on 1R2T',
                 'claim "isotropy is better for theta in (-10, 10) deg" on 2R1T'):
        assert text in out


def test_both_flag_and_no_plot(in_tmp):
    assert main(["dme", "--both", "--grid", "3", "--no-plot", "--out", "b.csv"]) == 0
    assert sorted(p.name for p in in_tmp.iterdir()) == ["b.csv"]
    assert len(read_dme_csv(in_tmp / "b.csv")["mode"]) == 18


@pytest.mark.parametrize("args, status, text", [
    (["--mode", "2R1T", "--x-range", "-1mm,1mm"], 2, "--x-range applies to the 1R2T map"),
    (["--mode", "1R2T", "--phi-range", "0,1deg"], 2, "--phi-range applies to the 2R1T map"),
    (["--mode", "4DOF"], 2, "--mode must be one of"),
    (["--theta-range", "15deg,-15deg"], 2, "first value must be below"),
    (["--theta-range", "-15deg"], 2, "two values"),
    (["--theta-range", "-1e300,1e300"], 2, "--theta-range: -1e+300,1e+300 rad is not a plausible range"),  # issue 18
    (["--theta-range", "-100deg,10deg"], 2, "--theta-range: theta range must lie within (-90, 90) deg"),
    (["--mode", "2R1T", "--phi-range", "-100deg,0"], 2, "--phi-range: phi range must lie within (-90, 90) deg"),
    (["--mode", "1R2T", "--x-range", "-20m,1m"], 2, "--x-range: -20,1 m is not a plausible range"),
    (["--z", "1e300"], 2, "--z: z must be within"),
    (["--x-range", "-50kg,50mm"], 2, "not a unit of length"),
    (["--z", "-1mm"], 1, "limit z: z = -0.001 m must be above z_min"),
    (["--grid", "1"], 2, "from 2 to"),
    (["--grid", "ten"], 2, "whole number"),
    (["--mode", "1R2T", "--both"], 2, "not allowed with"),
    (["--z", "400mm"], 1, "limb 1"),
    (["--params", "missing.toml"], 2, "cannot read"),
    (["--plot", "fig.nosuchformat"], 2, "cannot write figures of format 'nosuchformat'"),
])
def test_failures_exit_nonzero_with_one_line_and_no_file(in_tmp, capsys, args, status, text):
    try:
        code = main(["dme", "--grid", "3", *args])
    except SystemExit as exc:  # usage errors found by argparse itself
        code = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == status and len(err) == 1 and text in err[0], err
    assert list(in_tmp.iterdir()) == []


def test_failure_while_writing_leaves_no_file(in_tmp, capsys, monkeypatch):
    # The figure fails after the CSV is ready: neither file may appear.
    import rpm_casadi.plotting.dme as plotting_dme  # imported by the command when it draws

    def broken(*args, **kw):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(plotting_dme, "render_dme", broken)
    assert main(["dme", "--grid", "3", "--mode", "2R1T", "--plot", "fig.png"]) == 1
    assert list(in_tmp.iterdir()) == []
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_output_folder_missing_is_found_before_work(in_tmp, capsys):
    assert main(["dme", "--grid", "3", "--mode", "2R1T", "--plot", "no/such/folder/fig.png"]) == 2
    assert list(in_tmp.iterdir()) == []
    assert "folder" in capsys.readouterr().err


def test_negative_values_after_options_are_attached():
    assert attach_negative_values(["dme", "--theta-range", "-15deg,15deg", "--z", "0.23", "--", "-1"]) == [
        "dme", "--theta-range=-15deg,15deg", "--z", "0.23", "--", "-1"]
    assert attach_negative_values(["--x-range", "-.05,.05", "--no-plot"]) == ["--x-range=-.05,.05", "--no-plot"]


def test_exit_status_one_stderr_line_then_a_run(tmp_path, monkeypatch, capfd):
    """Exit status, one stderr line (fd level), no file; then a run (the entry point itself: test_cli)."""
    def run(*args):
        monkeypatch.chdir(tmp_path)
        capfd.readouterr()
        code = main(["dme", *args])
        out, err = capfd.readouterr()
        return subprocess.CompletedProcess(args, code, out, err)

    r = run("--mode", "2R1T", "--theta-range", "-15deg,15deg", "--phi-range", "oops")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--phi-range" in r.stderr
    assert list(tmp_path.iterdir()) == []
    r = run("--mode", "2R1T", "--grid", "5", "--theta-range", "-15deg,15deg", "--no-plot")
    assert r.returncode == 0, r.stderr
    assert len(read_dme_csv(tmp_path / "dme.csv")["mode"]) == 25


def test_solve_shares_the_output_options(in_tmp, capsys):
    # The output options and the whole-or-nothing write are shared with `solve`.
    assert main(["solve", "--mode", "1R2T", "--rate", "10", "--plot", "f.nosuchformat"]) == 2
    assert "cannot write figures of format" in capsys.readouterr().err and list(in_tmp.iterdir()) == []
    assert main(["solve", "--mode", "1R2T", "--rate", "10", "--no-plot", "--out", "f.csv"]) == 0
    assert sorted(p.name for p in in_tmp.iterdir()) == ["f.csv"]
