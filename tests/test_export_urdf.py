"""URDF export: a valid tree with the parameters' masses and limits; with its loop closures, Pinocchio
gives the toolkit's forces at rest."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import rpm_casadi as rc
from reference import bodies, q4_of, random_poses
from rpm_casadi.cli.main import main
from rpm_casadi.export import ACTUATED, JOINTS, mjcf_state, to_urdf, urdf_loops

P = rc.DEFAULT_PARAMETERS
DEG = math.pi / 180


def _total_mass(p):
    return p.m_platform + sum(p.m_links) + sum(p.m_sliders)


def _tree(text):
    root = ET.fromstring(text)
    joints = {j.get("name"): j for j in root.iter("joint")}
    links = [link.get("name") for link in root.iter("link")]
    return root, joints, links


def test_the_urdf_is_a_tree_rooted_at_the_base():
    root, joints, links = _tree(to_urdf("1R2T"))
    assert root.tag == "robot" and len(set(links)) == len(links)
    children = [j.find("child").get("link") for j in joints.values()]
    parents = {j.find("child").get("link"): j.find("parent").get("link") for j in joints.values()}
    assert len(set(children)) == len(children) and set(links) - set(children) == {"base"}
    for link in links:  # every link reaches the base
        seen = link
        for _ in range(len(links)):
            seen = parents.get(seen, seen)
        assert seen == "base"
    assert [n for n, j in joints.items() if j.get("type") != "fixed"] == list(JOINTS)
    loops = [(e.find("parent").get("link"), e.find("child").get("link")) for e in root.iter("loop_joint")]
    assert loops == [("link1", "platform"), ("link2", "platform")]


@pytest.mark.parametrize("p", [P, P.replace(m_platform=0.4, m_links=(0.2, 0.25, 0.3), d1_range=(0.1, 0.45),
                                            d4_range=(-0.5, 0.7), base_joint_range=((0.1, 1.4),) * 3)])
def test_masses_and_limits_match_the_parameters(p):
    root, joints, _ = _tree(to_urdf("2R1T", params=p))
    assert sum(float(e.get("value")) for e in root.iter("mass")) == pytest.approx(_total_mass(p), rel=1e-12)
    lim = {n: (float(j.find("limit").get("lower")), float(j.find("limit").get("upper")))
           for n, j in joints.items() if j.find("limit") is not None}
    for i, name in enumerate(ACTUATED):
        assert lim[name] == p.d_range(i)
    (b1, b2, b3) = p.base_joint_range
    # The angle between link 1 and its slider axis (+x) is 90 deg - r1 (link along Ry(r1) e_z).
    assert lim["r1"] == pytest.approx((math.pi / 2 - b1[1], math.pi / 2 - b1[0]))
    assert lim["r2"] == pytest.approx((b2[0] - math.pi / 2, b2[1] - math.pi / 2))
    assert lim["u3_lower"] == pytest.approx((math.pi / 2 - b3[1], math.pi / 2 - b3[0]))


def test_the_sidecar_lists_the_loop_closures_of_the_urdf():
    text = urdf_loops("2R1T", urdf_file="rpm.urdf")
    root = ET.fromstring(to_urdf("2R1T"))
    assert "urdf: rpm.urdf" in text and "mode: 2R1T" in text and "mode_lock: u3_upper_v = 0" in text
    for e in root.iter("loop_joint"):
        assert f"- name: {e.get('name')}" in text
        assert f"link1: {e.find('parent').get('link')}" in text
        xyz = e.find("child/origin").get("xyz").split()
        assert f"point2: [{', '.join(xyz)}]" in text


def _pin():
    return pytest.importorskip("pinocchio", reason="Pinocchio is not installed (pip install 'rpm-casadi[verify]')")


def _closures(pin, model, urdf_text):
    """RigidConstraintModels (CONTACT_3D) of the <loop_joint> elements of the file."""
    out = []
    for e in ET.fromstring(urdf_text).iter("loop_joint"):
        ends = []
        for tag in ("parent", "child"):
            f = model.frames[model.getFrameId(e.find(tag).get("link"))]
            point = np.array([float(v) for v in e.find(f"{tag}/origin").get("xyz").split()])
            ends.append((f.parentJoint, f.placement * pin.SE3(np.eye(3), point)))
        (j1, p1), (j2, p2) = ends
        out.append(pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, model, j1, p1, j2, p2,
                                            pin.ReferenceFrame.LOCAL))
    return out


def _rest_forces(pin, model, urdf_text, qpos):
    """F at rest from Pinocchio: (S Nc)^T F = Nc^T g, minimum-norm (the toolkit's default pinv split)."""
    data = model.createData()
    q = np.zeros(model.nq)
    for k, name in enumerate(JOINTS):
        q[model.joints[model.getJointId(name)].idx_q] = qpos[k]
    cons = _closures(pin, model, urdf_text)
    datas = [c.createData() for c in cons]
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    for c, cd in zip(cons, datas, strict=True):
        c.calc(model, data, cd)
    residual = max(np.abs(cd.c1Mc2.translation).max() for cd in datas)
    Jc = pin.getConstraintsJacobian(model, data, cons, datas)
    g = pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv))
    S = np.zeros((4, model.nv))
    for i, name in enumerate(ACTUATED):
        S[i, model.joints[model.getJointId(name)].idx_v] = 1.0
    Nc = np.linalg.svd(Jc)[2][6:].T                        # the 3 admissible motions
    F = np.linalg.lstsq((S @ Nc).T, Nc.T @ g, rcond=None)[0]
    o = data.oMf[model.getFrameId("platform")]
    return F, residual, o


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_pinocchio_with_the_loop_closures_gives_the_toolkits_forces_at_rest(mode, rng):
    pin = _pin()
    p = P.replace(a=0.085, m_platform=0.3)
    text = to_urdf(mode, params=p)
    model = pin.buildModelFromXML(text)
    assert model.nq == model.nv == 9
    assert sum(model.inertias[i].mass for i in range(model.njoints)) == pytest.approx(_total_mass(p), rel=1e-12)
    for i, name in enumerate(ACTUATED):
        jid = model.getJointId(name)
        lo, hi = p.d_range(i)
        assert model.lowerPositionLimit[model.joints[jid].idx_q] == lo
        assert model.upperPositionLimit[model.joints[jid].idx_q] == hi
    mech = rc.Mechanism(mode, p)
    wrong = pin.buildModelFromXML(to_urdf(mode, params=p.replace(m_platform=0.36)))
    for q in random_poses(mode, rng, 4):
        F, residual, o = _rest_forces(pin, model, text, mjcf_state(mech, q))
        assert residual < 1e-12
        ref = bodies(q4_of(mode, q), p.a, p.L)
        np.testing.assert_allclose(o.translation, ref["o"], atol=1e-12)
        np.testing.assert_allclose(o.rotation, ref["R"], atol=1e-12)
        F_model = mech.forces(q, np.zeros(3), np.zeros(3))
        np.testing.assert_allclose(F, F_model, rtol=1e-9, atol=1e-9)
        F_wrong = _rest_forces(pin, wrong, text, mjcf_state(mech, q))[0]
        assert np.abs(F_wrong - F_model).max() > 0.05 * np.abs(F_model).max()


def test_cli_export_urdf_writes_the_file_and_its_sidecar(tmp_path, capsys):
    out = tmp_path / "robot.urdf"
    assert main(["export", "--mode", "1R2T", "--out", str(out)]) == 0   # format from the extension
    side = tmp_path / "robot.loops.yaml"
    assert f"wrote {out} and {side}" in capsys.readouterr().out
    assert out.read_text() == to_urdf("1R2T", loops_file="robot.loops.yaml")
    assert side.read_text() == urdf_loops("1R2T", urdf_file="robot.urdf")
