"""The MuJoCo check: the exported model holds under the toolkit's forces, sinks without them, follows the
paper motions with a small PD force; a wrong mass in the export, or MuJoCo's default soft constraints, fail it."""

import sys
from types import SimpleNamespace

import numpy as np
import pytest

import rpm_casadi as rc
from rpm_casadi.cli.main import main
from rpm_casadi.errors import InputError, RpmError
from rpm_casadi.export import MujocoSettings, to_mjcf
from rpm_casadi.verification import mujoco_check as mc

pytest.importorskip("mujoco", reason="MuJoCo is not installed (pip install 'rpm-casadi[mujoco]')")

TD = 0.5  # short paper motions keep the simulations at 0.5 s of model time each



@pytest.fixture(scope="module")
def scenario():
    return rc.verify_mujoco(duration=TD)


def test_the_exported_model_passes_in_both_modes(scenario):
    assert scenario.passed, scenario.format()
    assert {c.mode for c in scenario.checks} == {"1R2T", "2R1T"} and len(scenario.tracks) == 2
    for c in scenario.checks:
        v = np.atleast_1d(c.value)
        if c.name.startswith("hold") and "drift" in c.name:
            assert v.max() < mc.HOLD_TOL
        if c.name.startswith("sink"):
            assert v.min() > mc.SINK_MIN and c.at_least
    for tr in scenario.tracks:
        assert len(tr.t) == round(TD / MujocoSettings().timestep)
        assert np.abs(tr.F_pd).max() < mc.SHARE_TOL * np.abs(tr.F_ff).max()
        assert tr.closure.max() < mc.CLOSURE_TOL
        # MuJoCo followed the motion: the actuated coordinates moved as d(t) says.
        assert np.abs(tr.d[-1] - tr.d[0]).max() > 100 * np.abs(tr.d - tr.d_ref).max()
    text = scenario.format()
    assert "PASS" in text and "PD force / feedforward" in text


def test_a_wrong_mass_in_the_export_makes_the_pd_force_large():
    wrong = rc.DEFAULT_PARAMETERS.replace(m_platform=1.2 * rc.DEFAULT_PARAMETERS.m_platform)
    report = rc.verify_mujoco("1R2T", duration=TD, xml=to_mjcf(rc.Mechanism("1R2T", wrong)))
    assert not report.passed
    share = next(c for c in report.checks if "PD force" in c.name)
    assert not share.passed and np.max(share.value) > 5 * mc.SHARE_TOL
    hold = next(c for c in report.checks if "drift" in c.name)
    assert not hold.passed
    assert "FAIL" in report.format()


def test_mujocos_default_soft_constraints_open_the_loops():
    """The stated settings matter: MuJoCo's defaults (solref 0.02 s, solimp 0.9/0.95) break the closure tolerance."""
    soft = MujocoSettings(solref=(0.02, 1.0), solimp=(0.9, 0.95, 0.001, 0.5, 2.0))
    report = rc.verify_mujoco("2R1T", duration=TD, settings=soft)
    closure = [c for c in report.checks if "closure" in c.name]
    assert closure and not all(c.passed for c in closure)
    assert max(float(c.value) for c in closure) > 10 * mc.CLOSURE_TOL


def test_bad_input_and_a_missing_mujoco(monkeypatch):
    with pytest.raises(InputError, match="duration"):
        rc.verify_mujoco("1R2T", duration=0.0)
    with pytest.raises(InputError, match="1R2T or 2R1T"):
        rc.verify_mujoco("4DOF")
    with pytest.raises(InputError, match="cannot load"):
        rc.verify_mujoco("1R2T", duration=TD, xml="<mujoco><worldbody><body/></worldbody>")
    with pytest.raises(InputError, match="lacks"):
        rc.verify_mujoco("1R2T", duration=TD, xml="<mujoco/>")
    monkeypatch.setitem(sys.modules, "mujoco", None)
    assert not mc.mujoco_available()
    with pytest.raises(RpmError, match="pip install"):
        rc.verify_mujoco("1R2T", duration=TD)


def test_cli_verify_mujoco(capsys, monkeypatch):
    """--mujoco adds the MuJoCo table and its verdict to verify's (the other checks stubbed: they are slow)."""
    import rpm_casadi.verification.harness.report as vc  # the CLI imports these names when it runs
    import rpm_casadi.verification.mujoco_check as mv

    monkeypatch.setattr(vc, "verify_motions", lambda motions, **kw: [SimpleNamespace(passed=True, mode=m.mode)
                                                                     for m in motions])
    monkeypatch.setattr(vc, "format_report", lambda reports, header: header)
    argv = ["verify", "--mode", "2R1T", "--duration", str(TD), "--rate", "50", "--no-plot"]
    assert main(argv + ["--mujoco"]) == 0
    out = capsys.readouterr().out
    assert "MuJoCo check: time step 0.0005 s, paper motions of td = 0.5 s" in out and "PASS: the model holds" in out
    assert main(argv) == 0
    assert "MuJoCo check" not in capsys.readouterr().out
    failing = SimpleNamespace(passed=False, format=lambda: "FAIL: some MuJoCo check exceeds its tolerance")
    monkeypatch.setattr(mv, "verify_mujoco", lambda *a, **kw: failing)
    assert main(argv + ["--mujoco"]) == 1
