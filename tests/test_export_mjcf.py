"""MJCF export: the file loads in MuJoCo, its state at a pose is assembled and puts o' where the pose says.

The checks compare MuJoCo's own forward kinematics of the exported file with the independent
reference (tests/reference.py), not with the exporter's numbers.
"""

import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import rpm_casadi as rc
from reference import bodies, q4_of, random_poses
from rpm_casadi.cli.main import main
from rpm_casadi.errors import InputError, WorkspaceError
from rpm_casadi.export import ACTUATED, JOINTS, MujocoSettings, keyframe_poses, mjcf_state, to_mjcf

P = rc.DEFAULT_PARAMETERS


def _mujoco():
    return pytest.importorskip("mujoco", reason="MuJoCo is not installed (pip install 'rpm-casadi[mujoco]')")


def _total_mass(p):
    return p.m_platform + sum(p.m_links) + sum(p.m_sliders)


@pytest.mark.parametrize("p", [P, P.replace(m_platform=0.5, m_links=(0.1, 0.2, 0.3), m_sliders=(0.01, 0.02, 0.03))])
def test_the_masses_in_the_file_sum_to_the_parameters_total(p):
    root = ET.fromstring(to_mjcf("1R2T", params=p))
    masses = [float(e.get("mass")) for e in root.iter("inertial")]
    assert sum(masses) == pytest.approx(_total_mass(p), rel=1e-12)
    body = {b.get("name"): float(b.find("inertial").get("mass")) for b in root.iter("body")}
    assert body["platform"] == p.m_platform and body["link3"] == p.m_links[2] and body["slider2"] == p.m_sliders[1]


def test_names_actuators_and_structure_in_mujoco():
    mj = _mujoco()
    m = mj.MjModel.from_xml_string(to_mjcf("2R1T"))
    assert [m.joint(i).name for i in range(m.njnt)] == list(JOINTS)
    assert m.nq == m.nv == 9 and m.nu == 4 and m.body_mass.sum() == pytest.approx(_total_mass(P), rel=1e-12)
    for i, j in enumerate(ACTUATED):
        a = m.actuator(f"f{i + 1}")
        assert m.joint(a.trnid[0]).name == j and a.gear[0] == 1.0 and not a.ctrllimited
    names = [m.equality(k).name for k in range(m.neq)]
    assert names == ["loop1", "loop2", "lock_1R2T", "lock_2R1T"]
    assert list(m.eq_active0) == [1, 1, 0, 1]
    assert m.opt.timestep == MujocoSettings().timestep and m.opt.gravity[2] == -P.g


def _forward(mj, m, qpos):
    d = mj.MjData(m)
    d.qpos[:] = qpos
    mj.mj_forward(m, d)
    return d


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_mjcf_state_is_assembled_and_puts_the_platform_at_the_pose(mode, rng):
    mj = _mujoco()
    p = P.replace(a=0.08, L=0.35)  # not the defaults, so a value baked in anywhere would show
    m = mj.MjModel.from_xml_string(to_mjcf(mode, params=p))
    mech = rc.Mechanism(mode, p)
    poses = random_poses(mode, rng, 8)
    qpos = mjcf_state(mech, poses)
    assert qpos.shape == (8, 9) and np.array_equal(mjcf_state(mech, poses[0]), qpos[0])
    site = m.site("platform").id
    for q, x in zip(poses, qpos, strict=True):
        d = _forward(mj, m, x)
        assert np.abs(d.efc_pos[:d.ne]).max() < 1e-9          # both closures and the active lock
        ref = bodies(q4_of(mode, q), p.a, p.L)
        np.testing.assert_allclose(d.site_xpos[site], ref["o"], atol=1e-12)
        np.testing.assert_allclose(d.site_xmat[site].reshape(3, 3), ref["R"], atol=1e-12)
        # Each actuated coordinate is the toolkit's d_i, and moves its slider along its axis.
        np.testing.assert_allclose(x[[JOINTS.index(j) for j in ACTUATED]], ref["d"], atol=1e-12)
        for k in range(3):
            np.testing.assert_allclose(d.xpos[m.body(f"slider{k + 1}").id], ref["P"][k], atol=1e-12)
            tip = d.site_xpos[m.site(f"platform_B{k + 1}").id]
            np.testing.assert_allclose(tip, ref["B"][k], atol=1e-12)


def test_the_state_of_the_other_branch_breaks_the_lock(rng):
    """The 1R2T model's lock holds at 1R2T poses; a 2R1T pose violates it (the check can fail)."""
    mj = _mujoco()
    m = mj.MjModel.from_xml_string(to_mjcf("1R2T"))
    d = _forward(mj, m, mjcf_state("2R1T", [0.1, 0.1, 0.24]))
    lock = m.equality("lock_1R2T").id
    assert np.abs(d.efc_pos[:d.ne]).max() > 1e-3 and d.eq_active[lock]


def test_keyframes_are_the_paper_poses_with_the_static_forces():
    mj = _mujoco()
    for mode in ("1R2T", "2R1T"):
        mech = rc.Mechanism(mode)
        m = mj.MjModel.from_xml_string(to_mjcf(mech))
        assert m.nkey == 3
        for k, (name, q) in enumerate(keyframe_poses(mech)):
            assert m.key(k).name == name
            d = mj.MjData(m)
            mj.mj_resetDataKeyframe(m, d, k)
            mj.mj_forward(m, d)
            ref = bodies(q4_of(mode, q), P.a, P.L)
            np.testing.assert_allclose(d.site_xpos[m.site("platform").id], ref["o"], atol=1e-12)
            np.testing.assert_allclose(d.ctrl, mech.forces(q, np.zeros(3), np.zeros(3)), rtol=1e-12, atol=1e-12)
    start = keyframe_poses(rc.Mechanism("1R2T"))[0][1]
    np.testing.assert_allclose(start, [10 * np.pi / 180, -0.030, 0.250])


def test_the_4dof_export_has_no_lock_and_one_key():
    root = ET.fromstring(to_mjcf("4DOF"))
    assert [e.get("active") for e in root.iter("joint") if e.get("joint1")] == ["false", "false"]
    assert [k.get("name") for k in root.iter("key")] == ["reference"]


def test_settings_are_checked_and_written():
    with pytest.raises(InputError, match="twice the time step"):
        MujocoSettings(timestep=1e-3, solref=(1e-3, 1.0))
    with pytest.raises(InputError, match="integrator"):
        MujocoSettings(integrator="leapfrog")
    with pytest.raises(InputError, match="solimp"):
        MujocoSettings(solimp=(0.9, 1.5, 0.001, 0.5, 2))
    s = MujocoSettings(timestep=1e-3)
    assert s.solref == (2e-3, 1.0)
    root = ET.fromstring(to_mjcf("1R2T", settings=s))
    assert root.find("option").get("timestep") == "0.001"
    assert {c.get("solref") for c in root.iter("connect")} == {"0.002 1.0"}


def test_mjcf_state_refuses_poses_out_of_reach():
    with pytest.raises(WorkspaceError):
        mjcf_state("1R2T", [0.0, 0.0, 0.5])
    with pytest.raises(InputError):
        mjcf_state("1R2T", [0.0, 0.0])


def test_the_export_needs_no_mujoco():
    code = ("import sys\nsys.modules['mujoco'] = None\n"
            "import rpm_casadi as rc\nassert '<mujoco' in rc.to_mjcf('1R2T')\nprint('ok')")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, PYTHONPATH=root, RPM_CASADI_COMPILE="0"))
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def test_cli_export_mjcf(tmp_path, capsys):
    out = tmp_path / "rpm.xml"
    assert main(["export", "--format", "mjcf", "--mode", "2r1t", "--out", str(out), "--timestep", "0.001"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    assert out.read_text() == to_mjcf("2R1T", settings=MujocoSettings(timestep=1e-3))
    params = tmp_path / "p.toml"
    params.write_text("m_platform = 0.5\n")
    assert main(["export", "--mode", "1R2T", "--params", str(params), "--out", str(out)]) == 0
    root = ET.fromstring(out.read_text())
    assert sum(float(e.get("mass")) for e in root.iter("inertial")) == pytest.approx(_total_mass(P) - 0.254 + 0.5)


def test_cli_export_refuses_bad_input(tmp_path, capsys):
    assert main(["export", "--mode", "4DOF", "--out", str(tmp_path / "a.xml")]) == 2
    assert main(["export", "--mode", "1R2T", "--format", "urdf", "--out", "-"]) == 2
    assert main(["export", "--mode", "1R2T", "--format", "urdf", "--timestep", "0.001",
                 "--out", str(tmp_path / "a.urdf")]) == 2
    assert main(["export", "--mode", "1R2T", "--timestep", "-1", "--out", str(tmp_path / "a.xml")]) == 2
    err = capsys.readouterr().err
    assert "--mode" in err and "sidecar" in err and "MuJoCo settings" in err and "timestep" in err
    assert not list(tmp_path.iterdir())
