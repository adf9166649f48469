"""Pinocchio (where installed), forward simulation and the verify command."""

import re
import sys
from pathlib import Path

import numpy as np
import pytest

import rpm_casadi as rc
from rpm_casadi import RpmError
from rpm_casadi.cli.main import main
from rpm_casadi.errors import InputError
from rpm_casadi.verification import FullCoordinateModel
from rpm_casadi.verification.harness.report import (
    MAX_SIM_BYTES,
    SHARE_TOL,
    SIM_STEP_BYTES,
    TRACK_TOL,
    check_sim_steps,
    verify_motion,
)
from rpm_casadi.verification.harness.simulation import simulate
from rpm_casadi.verification.independent.pinocchio_check import PINOCCHIO_MISSING, available

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
needs_pin = pytest.mark.skipif(not available(), reason=PINOCCHIO_MISSING)


@needs_pin
@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_pinocchio_against_model_and_full_coordinates(mode):
    from rpm_casadi.verification.independent.pinocchio_check import PinocchioModel

    pm = PinocchioModel()
    tr = rc.paper_motion(mode, 0.5).sample(100.0)
    res = pm.solve(mode, tr.q, tr.qd, tr.qdd)
    Fm = rc.Mechanism(mode).forces(tr.q, tr.qd, tr.qdd)
    Ff = FullCoordinateModel().solve(mode, tr.q, tr.qd, tr.qdd).F
    peak = np.max(np.abs(Fm))
    assert np.max(res.constraint_residual) < 1e-12      # the configurations close both loops
    assert np.max(res.velocity_residual) < 1e-12
    assert list(np.flatnonzero(res.dof == 4)) == ([len(tr.t) - 1] if mode == "1R2T" else [0])  # the switch
    three = res.dof == 3
    assert np.max(np.abs(res.F - Fm)[three]) < 1e-6 * peak
    assert np.max(np.abs(res.F - Ff)) < 1e-6 * peak
    zr = PinocchioModel(zero_reaction=True).solve(mode, tr.q, tr.qd, tr.qdd, method="zero-reaction")
    Fz = FullCoordinateModel().solve(mode, tr.q, tr.qd, tr.qdd, method="zero-reaction").F
    assert np.max(np.abs(zr.F - Fz)) < 1e-6 * peak
    # A heavier platform in Pinocchio does not match: the comparison can fail.
    heavy = PinocchioModel(rc.Parameters(m_platform=0.28)).solve(mode, tr.q, tr.qd, tr.qdd)
    assert np.max(np.abs(heavy.F - Fm)) > 1e-3


def test_without_pinocchio_verify_skips_its_check_and_says_how_to_install_it(monkeypatch, capsys):
    """Hide pinocchio (import fails): the model raises the install hint, verify skips the check."""
    from rpm_casadi.verification.independent.pinocchio_check import PinocchioModel

    monkeypatch.setitem(sys.modules, "pinocchio", None)
    assert not available()
    with pytest.raises(RpmError) as ei:
        PinocchioModel()
    # The hint names an extra that pyproject.toml declares and that installs pin.
    extra = re.search(r"pip install 'rpm-casadi\[(\w+)\]'", str(ei.value)).group(1)
    with open(ROOT / "pyproject.toml", "rb") as fh:
        extras = tomllib.load(fh)["project"]["optional-dependencies"]
    assert any(re.match(r"pin\b", req) for req in extras[extra])
    code = main(["verify", "--mode", "2R1T", "--duration", "0.5", "--rate", "50", "--sim-steps", "40", "--no-plot"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert f"note: {ei.value}; its check is skipped" in out
    # Shown as skipped, with no error value and no "yes": it did not pass, it did not run.
    row = next(line for line in out.splitlines() if re.match(r"\s+2R1T\s+pinocchio\b", line))
    assert re.search(r"pinocchio\s+-\s+-\s+skipped\s+\(pin not installed\)", row), row
    assert "e+" not in row and "e-" not in row and "yes" not in row
    assert "(skipped: 2R1T pinocchio)" in out.splitlines()[-1]


def test_verify_at_a_coarse_rate_gives_the_protocol_a_result(capsys):
    """At 20 Hz over 0.5 s the protocol used to crash the command (its pose solve stopped early)."""
    code = main(["verify", "--mode", "2R1T", "--duration", "0.5", "--rate", "20", "--sim-steps", "40", "--no-plot",
                 "--cond-max", "1e9"])
    out = capsys.readouterr().out
    assert code == 0, out
    row = next(line for line in out.splitlines() if "protocol" in line)
    assert re.search(r"protocol \(f1-f3 from d1-d3, f4\)\s+\d\.\d\de[-+]\d\d .* yes  \(10/11 samples", row), row


def test_forward_simulation_tracks_with_small_feedback():
    """Full-coordinate plant, model feedforward: RK4 error only (see report.TRACK_TOL)."""
    m = rc.paper_motion("2R1T", 0.5)
    sim = simulate(m, steps=60)
    assert np.max(sim.tracking_error) < TRACK_TOL and sim.feedback_share < SHARE_TOL
    # A plant with a 20 % heavier platform needs far more feedback: the check can fail.
    wrong = simulate(m, steps=60, plant="model", plant_params=rc.Parameters(m_platform=0.254 * 1.2))
    assert wrong.feedback_share > 10 * SHARE_TOL and np.max(wrong.tracking_error) > 10 * TRACK_TOL


def test_open_loop_drift_is_the_integrators_fourth_order_error():
    """Open loop on the model's own plant the drift is RK4's error only: it shrinks as h^4."""
    m = rc.paper_motion("1R2T", 0.5)
    drift = [np.max(simulate(m, steps=k, feedback=False, plant="model").tracking_error) for k in (50, 100, 200)]
    assert 0 < drift[-1] < 1e-6
    order = np.log2(np.array(drift[:-1]) / np.array(drift[1:]))
    assert np.all((3.6 < order) & (order < 4.4)), order


@pytest.mark.slow  # the whole command at 100 Hz with its figure: several seconds
def test_verify_command(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = main(["verify", "--mode", "2r1t", "--duration", "0.5", "--rate", "100", "--sim-steps", "40"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "full-coordinate at switch vs zero-reaction" in out and "PASS" in out
    # The one ill-posed protocol sample (the switch pose at t = 0) is named as an instant.
    row = next(line for line in out.splitlines() if "protocol (f1-f3" in line)
    assert "ill-posed" in row and "at t = 0 s" in row and "for t in" not in row, row
    assert (tmp_path / "verify.png").stat().st_size > 10_000


def test_verify_command_rejects_unknown_method(tmp_path, monkeypatch, capsys):
    """An unknown method is bad input (exit 2) and writes nothing."""
    monkeypatch.chdir(tmp_path)
    assert main(["verify", "--mode", "1R2T", "--method", "min-max", "--no-plot"]) == 2
    assert "zero-reaction" in capsys.readouterr().err
    assert not (tmp_path / "verify.png").exists()


def test_huge_sim_steps_are_refused_before_anything_is_allocated(tmp_path, monkeypatch, capsys):
    """``--sim-steps 100000000`` took 3.2 GB before failing; now it is refused at once (exit 2), naming it."""
    import time

    monkeypatch.chdir(tmp_path)
    t0 = time.perf_counter()
    assert main(["verify", "--mode", "1R2T", "--sim-steps", "100000000", "--no-plot"]) == 2
    assert time.perf_counter() - t0 < 5
    err = capsys.readouterr().err
    assert "--sim-steps" in err and "GB" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    # Just under the limit is accepted by the check; the Python API refuses the same sizes.
    check_sim_steps(MAX_SIM_BYTES // SIM_STEP_BYTES)
    with pytest.raises(InputError, match="sim_steps"):
        verify_motion(rc.paper_motion("1R2T", 0.5), sim_steps=100_000_000)
    for bad in (0, -3, 2.5, True):
        with pytest.raises(InputError, match="positive integer"):
            check_sim_steps(bad)


def test_verify_motions_advances_one_bar_by_every_check(monkeypatch):
    """The Python API's progress=: one bar over every check of every motion, drawn only when asked for."""
    import contextlib

    from rpm_casadi.verification.harness import report

    seen = []

    class Bar:
        def __init__(self):
            self.n = 0

        def update(self, n=1):
            self.n += n

        def set_postfix_str(self, s="", refresh=True):
            pass

    @contextlib.contextmanager
    def fake_bar(total, *, desc, progress=False, unit="it"):
        bar = Bar()
        seen.append((total, progress, bar))
        yield bar

    monkeypatch.setattr(report, "progress_bar", fake_bar)
    motions = list(rc.paper_scenario(0.5))
    reps = report.verify_motions(motions, rate=20.0, sim_steps=10, pinocchio=False, simulate_open_loop=False,
                                 progress=True)
    assert len(reps) == 2 and [r.mode for r in reps] == ["1R2T", "2R1T"]
    assert [(total, progress) for total, progress, _ in seen] == [(2 * report.STAGES, True)]
    assert seen[0][2].n == 2 * report.STAGES  # every stage of both motions, no more


def test_verify_cond_max_reaches_the_model_forces(capsys):
    args = ["verify", "--mode", "2R1T", "--duration", "0.5", "--rate", "20", "--sim-steps", "20", "--no-plot",
            "--weights", "1e-12,1,1,1"]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert re.search(r"condition number 1.4\de\+14 \(limit 1e\+08\).*--cond-max, now 1e\+08", err), err
    main([*args, "--cond-max", "1e30"])  # accepted now: the checks run (and show the digits lost)
    cap = capsys.readouterr()
    assert "full-coordinate" in cap.out and "power balance" in cap.out and "condition number" not in cap.err
    assert main([*args, "--cond-max", "0.5"]) == 2
    assert "--cond-max must be a number above 1" in capsys.readouterr().err


def test_a_protocol_without_well_posed_samples_is_a_skipped_row(monkeypatch):
    from rpm_casadi.verification.harness import report

    monkeypatch.setattr(report, "PROTOCOL_COND_MAX", 0.0)  # no sample counts as well posed
    rep = report.verify_motion(rc.paper_motion("2R1T", 0.5), rate=20.0, sim_steps=20, pinocchio=False,
                               simulate_open_loop=False)
    row = next(c for c in rep.checks if c.name.startswith("protocol"))
    assert row.skipped and row.passed and "not applicable" in row.note
    text = report.format_report([rep], "header")
    line = next(ln for ln in text.splitlines() if "protocol" in ln)
    assert re.search(r"protocol .*-\s+-\s+skipped\s+\(not applicable: none of the 11 samples", line), line
    assert text.splitlines()[-1].endswith("(skipped: 2R1T protocol (f1-f3 from d1-d3, f4))")
