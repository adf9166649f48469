"""rpm-casadi solve / params end to end, in a temporary folder."""

import contextlib
import dataclasses
import io
import os
import subprocess

import numpy as np
import pytest

import reference as ref
from rpm_casadi import load_parameters
from rpm_casadi.cli.main import main
from rpm_casadi.io import FORCES_HEADER, read_forces_csv

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

HEADER = ("t,mode,theta,phi,x,z,d1,d2,d3,d4,tau1,tau2,tau3,f1,f2,f3,f4,feasible,s,reaction,"
          "dtheta,dphi,dx,dz,ddtheta,ddphi,ddx,ddz")


def run(args, cwd):
    """``rpm-casadi ARGS`` in-process (``main(argv)``) in the folder ``cwd``: exit status, stdout, stderr."""
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(list(args))
            except SystemExit as exc:  # argparse
                code = exc.code if isinstance(exc.code, int) else 2
    finally:
        os.chdir(old)
    return subprocess.CompletedProcess(list(args), code, out.getvalue(), err.getvalue())


def test_header_constant():
    assert ",".join(FORCES_HEADER) == HEADER


def _fd_jacobian(mode, q, p, h=1e-7):
    """dd/dq of the independent reference (tests/reference.py) by central differences."""
    def d(x):
        return ref.actuators(ref.q4_of(mode, x), p.a, p.L)

    return np.column_stack([(d(q + e) - d(q - e)) / (2 * h) for e in h * np.eye(3)])


def test_paper_scenario(tmp_path, params):
    r = run(["solve"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "forces.png").stat().st_size > 10_000
    with open(tmp_path / "forces.csv") as fh:
        assert fh.readline().strip() == HEADER
    c = read_forces_csv(tmp_path / "forces.csv")
    assert len(c["t"]) == 2 * 5001
    assert list(c["mode"][[0, 5000, 5001, -1]]) == ["1R2T", "1R2T", "2R1T", "2R1T"]
    # The switch instant appears once per mode; t runs on over the switch.
    assert c["t"][5000] == c["t"][5001] == 5.0 and c["t"][-1] == 10.0
    assert np.all(np.diff(c["t"]) >= 0)
    # At t = 0 the platform rests at Eq. 37's start: theta = 10 deg, x = -30 mm, z = 250 mm.
    a, L, th, x, z = params.a, params.L, np.radians(10), -0.030, 0.250
    assert c["theta"][0] == pytest.approx(th) and c["x"][0] == pytest.approx(x) and c["phi"][0] == 0
    assert c["d1"][0] == pytest.approx(a * np.cos(th) - x + np.sqrt(L**2 - (z + a * np.sin(th)) ** 2), rel=1e-12)
    # At rest tau is the gravity load: the z-force is the platform's weight plus half of each link's.
    assert c["tau3"][0] == pytest.approx(params.g * (params.m_platform + sum(params.m_links) / 2), rel=1e-12)
    assert c["tau1"][0] == pytest.approx(0, abs=1e-12) and c["tau2"][0] == pytest.approx(0, abs=1e-12)
    # The summary names the peaks per mode.
    assert "1R2T  f1 [N]" in r.stdout and "2R1T  f4 [N m]" in r.stdout


def test_forces_csv_loads_with_numpy_and_its_columns_agree(tmp_path, params):
    """The CSV read by numpy alone: named columns, SI units that fit together (d from the pose,
    tau = J^T F with J of the independent reference)."""
    r = run(["solve", "--duration", "0.5", "--rate", "20", "--no-plot"], tmp_path)
    assert r.returncode == 0, r.stderr
    t = np.genfromtxt(tmp_path / "forces.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert t.dtype.names == tuple(HEADER.split(",")) and len(t) == 2 * 11
    assert set(t["mode"]) == {"1R2T", "2R1T"} and set(t["feasible"]) == {1}
    c = read_forces_csv(tmp_path / "forces.csv")
    for name in t.dtype.names:
        assert np.array_equal(t[name], c[name], equal_nan=name != "mode"), name
    for row in t:
        mode = str(row["mode"])
        q4 = np.array([row["theta"], row["phi"], row["x"], row["z"]])
        q = q4[[0, 2, 3]] if mode == "1R2T" else q4[[0, 1, 3]]
        assert np.allclose(ref.q4_of(mode, q), q4, rtol=1e-12, atol=1e-15)          # theta, phi [rad]; x, z [m]
        d = np.array([row[f"d{i}"] for i in range(1, 5)])
        assert np.allclose(d, ref.actuators(q4, params.a, params.L), rtol=1e-12, atol=1e-15)  # [m, m, m, rad]
        F = np.array([row[f"f{i}"] for i in range(1, 5)])                            # [N, N, N, N m]
        tau = np.array([row[f"tau{i}"] for i in range(1, 4)])
        assert np.allclose(_fd_jacobian(mode, q, params).T @ F, tau, rtol=1e-6, atol=1e-6 * np.abs(tau).max())


def test_one_mode_with_options(tmp_path):
    r = run(["solve", "--mode", "2r1t", "--duration", "0.5", "--rate", "200", "--weights", "1,1,1,2",
             "--out", "a.csv", "--no-plot"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert not (tmp_path / "forces.png").exists()
    c = read_forces_csv(tmp_path / "a.csv")
    assert len(c["t"]) == 101 and set(c["mode"]) == {"2R1T"}
    # 2R1T: x = z tan(theta), d4 = theta.
    assert np.allclose(c["x"], c["z"] * np.tan(c["theta"]), atol=1e-15)
    assert np.allclose(c["d4"], c["theta"], atol=1e-13)


def test_start_end_pose_with_units(tmp_path):
    r = run(["solve", "--mode", "1R2T", "--start", "theta=10deg,x=-30mm,z=250mm",
             "--end", "theta=0,x=0,z=0.23", "--no-plot", "--rate", "100"], tmp_path)
    assert r.returncode == 0, r.stderr
    c = read_forces_csv(tmp_path / "forces.csv")
    ref = run(["solve", "--mode", "1R2T", "--no-plot", "--rate", "100", "--out", "paper.csv"], tmp_path)
    assert ref.returncode == 0
    p = read_forces_csv(tmp_path / "paper.csv")
    assert np.allclose(c["f1"], p["f1"], rtol=1e-12) and np.allclose(c["f4"], p["f4"], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("args, text", [
    (["solve", "--mode", "1R2T", "--start", "theta=0,x=0,z=400mm", "--end", "theta=0,x=0,z=230mm"], "limb 1"),
    (["solve", "--mode", "1R2T", "--start", "theta=0,x=0,z=230mm"], "--start and --end"),
    (["solve", "--mode", "2R1T", "--start", "theta=0,x=0,z=0.23", "--end", "theta=0,phi=0,z=0.23"], "'x'"),
    (["solve", "--mode", "3R"], "--mode must be one of 1R2T, 2R1T"),
    (["solve", "--weights", "1,1,0,1"], "weights"),
    (["solve", "--duration", "0"], "--duration"),
    (["solve", "--rate", "abc"], "invalid float"),
    (["solve", "--start", "theta=0,x=0,z=0.23", "--end", "theta=0,x=0,z=0.23"], "--mode"),
])
def test_failures_exit_nonzero_with_one_line_and_no_file(tmp_path, args, text):
    r = run(args, tmp_path)
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and text in lines[0], r.stderr
    assert list(tmp_path.iterdir()) == []


def test_out_of_reach_is_status_1_and_names_time(tmp_path):
    r = run(["solve", "--mode", "1R2T", "--start", "theta=0,x=0,z=230mm", "--end", "theta=0,x=0,z=340mm"], tmp_path)
    assert r.returncode == 1
    assert "limb 1" in r.stderr and "t = " in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_params_file_is_used(tmp_path, params):
    (tmp_path / "p.toml").write_text("m_platform = 1.254\n")
    r = run(["solve", "--mode", "1R2T", "--rate", "10", "--no-plot", "--params", "p.toml"], tmp_path)
    assert r.returncode == 0, r.stderr
    c = read_forces_csv(tmp_path / "forces.csv")
    assert c["tau3"][0] == pytest.approx(params.g * (1.254 + sum(params.m_links) / 2), rel=1e-12)
    (tmp_path / "bad.toml").write_text("mass = 1\n")
    r = run(["solve", "--params", "bad.toml"], tmp_path)
    assert r.returncode == 2 and "'mass'" in r.stderr


def test_params_prints_loadable_toml(tmp_path, params):
    r = run(["params"], tmp_path)
    assert r.returncode == 0, r.stderr
    (tmp_path / "p.toml").write_text(r.stdout)
    assert load_parameters(tmp_path / "p.toml") == params
    # The derived inertias are written as comments, every other key as a value.
    assert set(tomllib.loads(r.stdout)) == {f.name for f in dataclasses.fields(params)} - {"I_platform", "I_links"}


def test_params_file_edit_rederives_inertias(tmp_path, params):
    """Editing L or m_platform in a printed file derives the inertias again; an explicit one stays."""
    text = run(["params"], tmp_path).stdout
    assert "# I_links = [" in text and "uncomment to fix it" in text
    L, m_pl = 0.5, 0.4
    edited = text.replace(f"\nL = {params.L}\n", f"\nL = {L}\n")
    edited = edited.replace(f"\nm_platform = {params.m_platform}\n", f"\nm_platform = {m_pl}\n")
    assert edited.count(f"L = {L}\n") == 1 and f"m_platform = {m_pl}\n" in edited
    (tmp_path / "e.toml").write_text(edited)
    p = load_parameters(tmp_path / "e.toml")
    assert p.L == L and p.I_links == pytest.approx([m * L**2 / 12 for m in params.m_links], rel=1e-14)
    r = m_pl * params.a**2
    assert np.array(p.I_platform) == pytest.approx(np.diag([r / 4, r / 4, r / 2]), rel=1e-14)
    # An explicit inertia is printed as a value and survives a change of L.
    (tmp_path / "x.toml").write_text("I_links = [0.01, 0.02, 0.03]\n")
    text = run(["params", "--params", "x.toml"], tmp_path).stdout
    assert "\nI_links = [0.01, 0.02, 0.03]\n" in text and "# I_platform = [" in text
    (tmp_path / "x2.toml").write_text(text.replace(f"\nL = {params.L}\n", f"\nL = {L}\n"))
    p = load_parameters(tmp_path / "x2.toml")
    assert p.L == L and p.I_links == (0.01, 0.02, 0.03)
    assert p == load_parameters(tmp_path / "x.toml").replace(L=L)


def test_bounded_method_columns(tmp_path):
    r = run(["solve", "--mode", "1R2T", "--method", "exact", "--fmin", "-2.35", "--fmax", "1",
             "--rate", "100", "--no-plot"], tmp_path)
    assert r.returncode == 0, r.stderr + r.stdout
    c = read_forces_csv(tmp_path / "forces.csv")
    assert np.all(c["feasible"] == 1) and np.min(np.stack([c[f"f{i}"] for i in range(1, 5)])) >= -2.35 - 1e-9
    assert np.any(c["s"] != 0)  # the bound is active somewhere
    assert np.isinf(c["reaction"][-1])  # the 1R2T motion ends at the switch with a loaded joint


def test_infeasible_motion_exit_3_lists_spans_and_writes_csv(tmp_path):
    r = run(["solve", "--mode", "2R1T", "--duration", "0.5", "--method", "exact", "--fmin", "-2.5",
             "--fmax", "2.5", "--rate", "200", "--no-plot"], tmp_path)
    assert r.returncode == 3, r.stderr + r.stdout
    assert "INFEASIBLE" in r.stdout and "2R1T t = " in r.stdout
    c = read_forces_csv(tmp_path / "forces.csv")
    assert len(c["t"]) == 101 and 0 < np.sum(c["feasible"] == 0) < 101
    # A listed span starts at the first infeasible sample.
    first = c["t"][np.argmax(c["feasible"] == 0)]
    assert f"t = {first:.4f}.." in r.stdout


def test_min_duration_is_the_shortest_feasible(tmp_path):
    args = ["solve", "--mode", "1R2T", "--method", "exact", "--fmin", "-3", "--fmax", "3", "--rate", "500"]
    r = run(args + ["--min-duration", "--duration", "1", "--no-plot"], tmp_path)
    assert r.returncode == 0, r.stderr + r.stdout
    td = float(r.stdout.split("minimum duration td = ")[1].split()[0])
    ok = run(args + ["--duration", str(td), "--no-plot", "--out", "a.csv"], tmp_path)
    short = run(args + ["--duration", str(round(td * 0.98, 6)), "--no-plot", "--out", "b.csv"], tmp_path)
    assert ok.returncode == 0 and short.returncode == 3, (td, ok.stdout, short.stdout)


@pytest.mark.parametrize("args, text", [
    (["--method", "exact", "--fmin", "2", "--fmax", "1"], "fmin"),
    (["--method", "exact", "--fmin", "nan"], "NaN"),
    (["--method", "exact", "--fmin", "1,2"], "4 comma-separated"),
    (["--method", "magic"], "unknown --method"),
    (["--method", "qp:nosuch"], "unknown --method"),
    (["--min-duration"], "--fmin"),
])
def test_bad_bounds_and_methods(tmp_path, args, text):
    r = run(["solve", "--mode", "1R2T", "--rate", "10"] + args, tmp_path)
    assert r.returncode == 2 and text in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_compare_methods_table(tmp_path):
    r = run(["solve", "--mode", "1R2T", "--compare-methods", "--rate", "20", "--fmin", "-3", "--fmax", "3"], tmp_path)
    assert r.returncode == 0, r.stderr
    for m in ("pinv", "exact", "max-margin", "min-max", "zero-reaction", "qp:osqp", "qp:clarabel"):
        assert f"\n{m} " in r.stdout
    assert list(tmp_path.iterdir()) == []


def test_minus_inf_bound_and_unwritable_output(tmp_path):
    r = run(["solve", "--mode", "1R2T", "--rate", "20", "--no-plot", "--method", "exact",
             "--fmin", "-inf", "--fmax", "2.5"], tmp_path)
    assert r.returncode == 0, r.stderr
    r = run(["solve", "--mode", "1R2T", "--rate", "20", "--no-plot", "--out", "nodir/f.csv"], tmp_path)
    assert r.returncode == 2 and "cannot write 'nodir/f.csv'" in r.stderr and ".tmp" not in r.stderr


def test_single_mode_solve_csv_is_a_trajectory(tmp_path):
    """A solve CSV of one mode is read back as its trajectory: same forces; a two-mode file is refused."""
    r = run(["solve", "--mode", "2R1T", "--rate", "50", "--no-plot", "--out", "a.csv"], tmp_path)
    assert r.returncode == 0, r.stderr
    r = run(["solve", "--trajectory", "a.csv", "--no-plot", "--out", "b.csv"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "rates from the file" in r.stdout
    a, b = read_forces_csv(tmp_path / "a.csv"), read_forces_csv(tmp_path / "b.csv")
    assert list(b["mode"]) == list(a["mode"]) and np.array_equal(a["t"], b["t"])
    for k in ("theta", "phi", "z", "f1", "f2", "f3", "f4", "tau1", "tau2", "tau3"):
        assert np.allclose(b[k], a[k], rtol=1e-12, atol=1e-12), k
    r = run(["solve", "--rate", "20", "--no-plot", "--out", "s.csv"], tmp_path)
    assert r.returncode == 0, r.stderr
    r = run(["solve", "--trajectory", "s.csv", "--no-plot", "--out", "c.csv"], tmp_path)
    assert r.returncode == 2 and "1R2T" in r.stderr and "2R1T" in r.stderr and "split" in r.stderr
    r = run(["solve", "--trajectory", "a.csv", "--mode", "1R2T", "--no-plot", "--out", "c.csv"], tmp_path)
    assert r.returncode == 2 and "2R1T trajectory" in r.stderr
    assert not (tmp_path / "c.csv").exists()


def _err(r, code):
    assert r.returncode == code, r.stderr + r.stdout
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    return lines[0]


def test_messages_name_the_input(tmp_path):
    base = ["solve", "--mode", "1R2T", "--no-plot", "--rate", "20"]
    e = _err(run([*base, "--path", "nonexist.csv"], tmp_path), 2)
    assert "cannot read 'nonexist.csv': No such file or directory" in e and "Errno" not in e
    (tmp_path / "bin.csv").write_bytes(bytes(range(256)))
    assert "is not a UTF-8 text CSV" in _err(run([*base, "--path", "bin.csv"], tmp_path), 2)
    # File line numbers, not 0-based sample indices.
    (tmp_path / "w.csv").write_text("theta,x,z\n0,0,0.23\n0,0,0.9\n")
    e = _err(run([*base, "--path", "w.csv"], tmp_path), 1)
    assert "line 3" in e and "out of reach" in e and "sample" not in e
    (tmp_path / "d.csv").write_text("theta,x,z\n0,0,0.23\n\n0,0,0.23\n0,0,0.24\n")
    e = _err(run([*base, "--path", "d.csv"], tmp_path), 2)
    assert "lines 2 and 4" in e and "same pose" in e
    e = _err(run([*base, "--fmin", "-3deg"], tmp_path), 2)
    assert "'-3deg' is not a number" in e and "one value or 4" in e and "N m for f4" in e and "no units" in e
    e = _err(run([*base, "--start", "theta=0,x=0,z=250", "--end", "theta=0,x=0,z=0.23"], tmp_path), 1)
    assert "did you mean 250mm?" in e and "bare numbers are SI" in e
    e = _err(run([*base, "--start", "theta=0,x=0,z=250mm", "--end", "theta=0,x=0,z=0.9"], tmp_path), 1)
    assert "did you mean" not in e  # 0.9 is a plausible length in m
    assert "convert the file to metres" not in e  # 0.57 m short: not a unit mix-up
    (tmp_path / "mm.csv").write_text("theta,x,z\n0.1,-30,250\n0,0,230\n")  # millimetres in a file
    e = _err(run([*base, "--path", "mm.csv"], tmp_path), 1)
    assert "line 2" in e and "convert the file to metres" in e
    e = _err(run([*base, "--weights", "1,1,1,-1"], tmp_path), 2)
    assert e.startswith("rpm-casadi solve: error: --weights: ") and "positive" in e
    # Issue 18.16: weights with a method that ignores them were accepted and echoed.
    for method in ("zero-reaction", "max-margin"):
        e = _err(run([*base, "--method", method, "--fmin", "-3", "--fmax", "3", "--weights", "1,2,1,1"], tmp_path), 2)
        assert "--weights does not go with --method " + method in e
    # Issue 18.3: a common scale of the weights gives the unit-weight forces, not NaN rows.
    assert run([*base, "--out", "unit.csv"], tmp_path).returncode == 0
    assert run([*base, "--weights", "1e150,1e150,1e150,1e150", "--out", "big.csv"], tmp_path).returncode == 0
    unit, big = read_forces_csv(tmp_path / "unit.csv"), read_forces_csv(tmp_path / "big.csv")
    for k in ("f1", "f2", "f3", "f4"):
        assert np.all(np.isfinite(big[k])) and np.allclose(big[k], unit[k], rtol=1e-12, atol=1e-12)
    e = _err(run([*base, "--cond-max", "nan"], tmp_path), 2)
    assert "--cond-max" in e
    assert list(tmp_path.glob("forces*")) == []


def test_plot_to_standard_output_is_named_in_the_wrote_line(tmp_path, monkeypatch, capfdbinary):
    from rpm_casadi.cli.main import main

    monkeypatch.chdir(tmp_path)
    assert main(["solve", "--mode", "1R2T", "--rate", "20", "--out", "a.csv", "--plot", "-"]) == 0
    out, err = capfdbinary.readouterr()
    assert out.startswith(b"\x89PNG")
    assert "wrote a.csv, standard output" in err.decode()
