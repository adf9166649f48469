"""Forward kinematics: fk(ik(q)) = q on random reachable poses, and clear errors where no pose fits."""

import numpy as np
import pytest

import rpm_casadi as rc
from reference import actuators, q4_of
from rpm_casadi import ConvergenceError, InputError, Mechanism, RpmError, WorkspaceError
from rpm_casadi.model import forward_kinematics

# Ranges inside the reachable workspace of the default parameters (the paper's workspace and more).
RANGES = {
    "1R2T": [(-0.35, 0.35), (-0.05, 0.05), (0.18, 0.30)],
    "2R1T": [(-0.35, 0.35), (-0.35, 0.35), (0.18, 0.30)],
    "4DOF": [(-0.3, 0.3), (-0.3, 0.3), (-0.04, 0.04), (0.18, 0.28)],
}


def random_poses(mode, rng, n):
    """n poses drawn uniformly from RANGES[mode], keeping those within reach."""
    m, out = Mechanism(mode), []
    while len(out) < n:
        q = np.array([rng.uniform(lo, hi) for lo, hi in RANGES[mode]])
        try:
            m.check_reach(q)
        except WorkspaceError:
            continue
        out.append(q)
    return np.array(out)


@pytest.mark.parametrize("mode", ["1R2T", "2R1T", "4DOF"])
def test_fk_inverts_ik_on_random_poses(mode, rng):
    m = Mechanism(mode)
    q = random_poses(mode, rng, 300)
    q_fk = m.fk(m.ik(q))
    assert q_fk.shape == q.shape
    assert np.max(np.abs(q_fk - q)) < 1e-10
    # One sample at a time gives the same poses, with the (n,) shape.
    for k in range(3):
        qk = forward_kinematics(m, m.ik(q[k]))
        assert qk.shape == (m.dof,) and np.max(np.abs(qk - q[k])) < 1e-10


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_fk_from_a_given_guess(mode, rng):
    m = Mechanism(mode)
    q = random_poses(mode, rng, 50)
    d = m.ik(q)
    switch = np.array([0.0, 0.0, 0.23])
    # A guess per sample, 10 % of the way to the switch configuration (so still within reach).
    assert np.max(np.abs(m.fk(d, 0.9 * q + 0.1 * switch) - q)) < 1e-10
    # One guess for the whole batch: the switch configuration.
    assert np.max(np.abs(m.fk(d, switch) - q)) < 1e-10


def test_fk_along_the_paper_motion():
    from rpm_casadi import paper_motion

    for mode in ("1R2T", "2R1T"):
        m = Mechanism(mode)
        q = paper_motion(mode).sample(100).q
        assert np.max(np.abs(m.fk(m.ik(q)) - q)) < 1e-10


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_exported_fk_in_a_real_time_loop(mode, rng):
    """rpm_fk_<m> (the C package's forward kinematics, here its SX graph) along the fast paper motion
    at 1 kHz, each call started from the previous sample's result, as a loop reading encoders would:
    the poses to 1e-10 with a residual below 1e-12; d moved off every pose (the left null space of J)
    shows as that residual; from starts far away the residual is honest: d(q) of the result (numpy
    IK of the package's reference) is within it of d, or it is NaN or inf (not the paper's assembly)."""
    from rpm_casadi import paper_motion
    from rpm_casadi.codegen.functions import export_functions
    from rpm_casadi.description import DEFAULT_PARAMETERS

    fk = next(f for f in export_functions(DEFAULT_PARAMETERS) if f.name() == f"rpm_fk_{mode.lower()}")
    m = Mechanism(mode)
    q = paper_motion(mode, duration=0.5).sample(1000.0).q
    d = m.ik(q)
    prev, worst, worst_res = q[0] + 2e-3, 0.0, 0.0
    for k in range(len(q)):
        qk, res = (np.asarray(v).ravel() for v in fk(d[k], prev))
        worst, worst_res, prev = max(worst, np.max(np.abs(qk - q[k]))), max(worst_res, float(res[0])), qk
    assert worst < 1e-10 and worst_res < 1e-12
    U = np.linalg.svd(m.jacobian(q[100]))[0]
    _, res = fk(d[100] + 1e-4 * U[:, 3], q[100])
    assert abs(float(res) - 1e-4 * np.max(np.abs(U[:, 3]))) < 1e-9
    far = q[::10] + rng.normal(scale=0.1, size=q[::10].shape)
    qs, res = (np.asarray(v).T for v in fk.map(len(far))(d[::10].T, far.T))
    res = res.ravel()
    found = np.isfinite(res)
    assert 0 < found.sum() < len(res)
    dq = np.array([actuators(q4_of(mode, qk), DEFAULT_PARAMETERS.a, DEFAULT_PARAMETERS.L)
                   for qk in qs[found]]) - d[::10][found]
    dq[:, 3] = np.angle(np.exp(1j * dq[:, 3]))
    assert np.all(np.max(np.abs(dq), axis=1) <= res[found] + 1e-12)
    assert np.all(np.abs(qs[found][:, 0]) < np.pi / 2) and np.all(qs[found][:, 2] > 0)


def test_inconsistent_d_names_the_residual():
    m = Mechanism("1R2T")
    q = np.array([0.1, -0.02, 0.25])
    # Move d along the direction no pose change can produce (the left null space of J):
    # the closest pose stays q and the residual is exactly that move.
    U = np.linalg.svd(m.jacobian(q))[0]
    move = 1e-4 * U[:, 3]
    with pytest.raises(InputError, match="residual") as exc:
        m.fk(m.ik(q) + move)
    assert f"{np.max(np.abs(move)):.3g}" in str(exc.value)
    assert not isinstance(exc.value, WorkspaceError)
    # Within tol the same d is accepted, and fk returns the closest pose.
    assert np.max(np.abs(m.fk(m.ik(q) + move, tol=1e-3) - q)) < 1e-9


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_unreachable_d_is_a_workspace_error(mode):
    m = Mechanism(mode)
    # Every slider 1 m out: the links (0.33 m) cannot reach the platform.
    with pytest.raises(WorkspaceError, match="out of reach") as exc:
        m.fk([1.0, 1.0, 1.0, 0.0])
    assert exc.value.limb in (1, 2, 3)


def test_batch_error_names_the_sample(rng):
    m = Mechanism("1R2T")
    d = m.ik(random_poses("1R2T", rng, 5))
    d[3] = [1.0, 1.0, 1.0, 0.0]
    with pytest.raises(WorkspaceError, match=r"sample 3") as exc:
        m.fk(d)
    assert exc.value.index == 3


def test_max_iter_1_does_not_converge(rng):
    m = Mechanism("2R1T")
    q = np.array([0.15, -0.1, 0.26])
    with pytest.raises(ConvergenceError, match="did not converge in 1 iteration") as exc:
        m.fk(m.ik(q), [0.0, 0.0, 0.23], max_iter=1)
    assert exc.value.iterations == 1 and exc.value.residual > 1e-9
    assert np.max(np.abs(m.fk(m.ik(q), [0.0, 0.0, 0.23], max_iter=8) - q)) < 1e-10


def _unlimited():
    """The default parameters without range limits (to reach the geometric edge cases)."""
    free = (-np.inf, np.inf)
    return rc.Parameters(z_min=-np.inf, d1_range=free, d2_range=free, d3_range=free, d4_range=free,
                         base_joint_range=(free,) * 3, platform_joint_range=(free,) * 3)


def test_other_assembly_mode_is_rejected():
    below = np.array([0.1, -0.02, -0.25])  # the platform mirrored below the base
    with pytest.raises(WorkspaceError, match="limit z") as exc:  # the default limits reject it
        Mechanism("1R2T").ik(below)
    assert exc.value.limit == "z" and exc.value.limb is None
    m = Mechanism("1R2T", _unlimited())  # without limits ik accepts it, and fk names the assembly mode
    with pytest.raises(ConvergenceError, match="another assembly mode"):
        m.fk(m.ik(below), below)


def test_boundary_of_two_assembly_modes_is_an_error():
    m = Mechanism("1R2T", _unlimited())
    # z = L: links 1 and 2 stand normal to their slider axes, where the "+" and "-" roots meet.
    with pytest.raises(WorkspaceError, match="assembly modes"):
        m.fk(m.ik([0.0, 0.0, 0.33]))


@pytest.mark.parametrize("kw, match", [
    ({"d": [0.3, 0.3, "x", 0.0]}, "d must be real"),
    ({"d": [0.3, 0.3, np.nan, 0.0]}, "finite"),
    ({"d": [0.3, 0.3, 0.3]}, "shape"),
    ({"guess": [0.0, 0.0]}, "guess"),
    ({"guess": [0.0, 0.0, 0.0]}, "limb 3"),  # a guess out of reach names the limb
    ({"max_iter": 0}, "max_iter"),
    ({"tol": -1.0}, "tol"),
])
def test_bad_arguments(kw, match):
    m = Mechanism("1R2T")
    args = {"d": m.ik([0.1, -0.02, 0.25]), **kw}
    with pytest.raises(RpmError, match=match):
        forward_kinematics(m, **args)


def test_a_step_stopped_at_the_reach_is_not_out_of_reach():
    # A pose near the edge: the first full step from the default start crosses limb 2's reach
    # and is halved. Stopped by max_iter there, the sample has not converged, it is not out of reach.
    m = Mechanism("1R2T")
    q = np.array([-0.33327783, -0.04344368, 0.29573536])
    d = m.ik(q)
    with pytest.raises(ConvergenceError, match="crossed the reach of limb 2"):
        m.fk(d, max_iter=1)
    for k in range(2, 8):
        try:
            assert np.max(np.abs(m.fk(d, max_iter=k) - q)) < 1e-10
            break
        except ConvergenceError:
            continue
    else:
        pytest.fail("no convergence in 7 iterations")
