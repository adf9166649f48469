"""The full-coordinate multibody model against the project model, and its own consistency.

Every expectation comes from another computation (the CasADi model, the formula of docs/model.md
of the mode constraint, finite differences of energies, a deliberately wrong model),
never from this model's own output.
"""

import numpy as np
import pytest

import reference as ref
import rpm_casadi as rc
from rpm_casadi import ForceSplit
from rpm_casadi.verification import FullCoordinateModel
from rpm_casadi.verification.harness.model_forces import zero_reaction_forces
from rpm_casadi.verification.harness.protocol import adams_protocol

FC = FullCoordinateModel()


def _tol(F):
    return 1e-6 * np.max(np.abs(F))


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
@pytest.mark.parametrize("td", [5.0, 0.5])
def test_paper_motions_match_model(mode, td):
    tr = rc.paper_motion(mode, td).sample(200.0)
    res = FC.solve(mode, tr.q, tr.qd, tr.qdd)
    Fm = rc.Mechanism(mode).forces(tr.q, tr.qd, tr.qdd)
    switch = res.dof == 4
    # Only the switch sample (last of 1R2T, first of 2R1T) has 4 DOF.
    assert list(np.flatnonzero(switch)) == ([len(tr.t) - 1] if mode == "1R2T" else [0])
    assert np.max(np.abs(res.F - Fm)[~switch]) < _tol(Fm)
    # There the rigid mechanism's forces are the zero-reaction ones.
    Fz = zero_reaction_forces(mode, tr.q[switch], tr.qd[switch], tr.qdd[switch])
    assert np.max(np.abs(res.F[switch] - Fz)) < _tol(Fm)


def test_last_samples_before_switch_match_model():
    """1 ms before the switch at td = 5 s, |grad g| is 2.4e-11: the hardest samples."""
    motion = rc.paper_motion("1R2T", 5.0)
    q, qd, qdd = motion.evaluate(5.0 - np.array([3e-3, 2e-3, 1e-3]))
    res = FC.solve("1R2T", q, qd, qdd)
    Fm = rc.Mechanism("1R2T").forces(q, qd, qdd)
    assert np.all(res.dof == 3)
    assert np.max(np.abs(res.F - Fm)) < 1e-6 * 2.4


def test_weights_and_zero_reaction_method():
    w = [1.0, 2.0, 0.5, 3.0]
    tr = rc.paper_motion("2R1T", 0.5).sample(100.0)
    sl = slice(1, None)
    res = FC.solve("2R1T", tr.q[sl], tr.qd[sl], tr.qdd[sl], weights=w)
    F = rc.Mechanism("2R1T").forces(tr.q[sl], tr.qd[sl], tr.qdd[sl], split=ForceSplit(weights=w))
    assert np.max(np.abs(res.F - F)) < 3e-6
    zr = FC.solve("2R1T", tr.q, tr.qd, tr.qdd, method="zero-reaction")
    Fz = zero_reaction_forces("2R1T", tr.q, tr.qd, tr.qdd)
    assert np.max(np.abs(zr.F - Fz)) < 3e-6
    assert np.max(np.abs(zr.mu)) < 1e-6 * np.max(np.abs(res.mu))


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_random_quintic_motions(mode, rng):
    mech = rc.Mechanism(mode)
    for _ in range(4):
        a, b = ref.random_poses(mode, rng, 2)
        motion = rc.QuinticMotion(mode, a, b, duration=float(rng.uniform(0.3, 3.0)))
        tr = motion.sample(40.0)
        res = FC.solve(mode, tr.q, tr.qd, tr.qdd)
        Fm = mech.forces(tr.q, tr.qd, tr.qdd)
        assert np.all(res.dof == 3)
        assert np.max(np.abs(res.F - Fm)) < _tol(Fm)


def test_wrong_inertia_is_caught_by_the_fast_motion(params):
    """The check can fail: a 10 % heavier platform shows at td = 0.5 s."""
    tr = rc.paper_motion("2R1T", 0.5).sample(100.0)
    heavy = FullCoordinateModel(rc.Parameters(m_platform=params.m_platform * 1.1))
    Fm = rc.Mechanism("2R1T").forces(tr.q, tr.qd, tr.qdd)
    assert np.max(np.abs(heavy.solve("2R1T", tr.q, tr.qd, tr.qdd).F - Fm)) > 1e3 * _tol(Fm)


def test_constraint_residuals_and_mode_constraint(rng, params):
    for mode in ("1R2T", "2R1T", "4DOF"):
        Q = ref.random_poses(mode, rng, 30)
        qd, qdd = rng.normal(size=Q.shape), rng.normal(size=Q.shape)
        km = FC.kinematics(mode, Q, qd, qdd)
        # Closed-form positions satisfy every joint (in 4DOF all but U3's w . v = 0);
        # solved velocities and accelerations too.
        if mode != "4DOF":
            assert np.max(km.position_residual) < 1e-14
            assert np.max(km.velocity_residual) < 1e-12 * (1 + np.max(np.abs(qd)))
            assert np.max(km.acceleration_residual) < 1e-11 * (1 + np.max(np.abs(qdd)) + np.max(qd**2))
        # c = grad of sin(phi) sin(theta - d4) (docs/model.md), by central differences of that formula.
        q4 = km.motion.q4
        h = 1e-6

        def g(x):
            d4 = ref.actuators(x, params.a, params.L)[3]
            return np.sin(x[1]) * np.sin(x[0] - d4)

        for k in range(5):
            fd = np.array([(g(q4[k] + h * e) - g(q4[k] - h * e)) / (2 * h) for e in np.eye(4)])
            assert np.allclose(km.grad_g[k], fd, rtol=1e-6, atol=1e-9)


def test_redundant_reactions_only_in_limbs_1_and_2(rng):
    """The two self-equilibrated reaction patterns live in P1, P2, R1, R2, U1, U2 only."""
    q = ref.random_poses("1R2T", rng, 1)
    km = FC.kinematics("1R2T", q, np.zeros_like(q), np.zeros_like(q))
    w = np.linalg.svd(km.A[0][FC._keep], full_matrices=True)
    Y = w[0][:, -2:]                       # left null space of the 46 rows without U3's w . v
    assert np.max(w[1][-2:]) < 1e-12 * w[1][0] and w[1][-3] > 1e-3 * w[1][0]
    Yfull = np.zeros((FC.constraints.size, 2))
    Yfull[FC._keep] = Y
    Y = Yfull
    sl = FC.constraints.slices
    limb3 = np.r_[sl["P3"], sl["R4"], sl["Rw"], sl["U3"]]
    assert np.max(np.abs(Y[limb3])) < 1e-10


def test_power_balance_against_energy_differences():
    """F . dd/dt = d(T + U)/dt with the energy of every body differentiated in time."""
    motion = rc.paper_motion("1R2T", 0.5)
    t = np.linspace(0.05, 0.45, 9)
    h = 1e-5
    q, qd, qdd = motion.evaluate(t)
    res = FC.solve("1R2T", q, qd, qdd)
    E = []
    for s in (-h, h):
        qs, qds, _ = motion.evaluate(t + s)
        T, U = FC.energy("1R2T", qs, qds)
        E.append(T + U)
    dE = (E[1] - E[0]) / (2 * h)
    assert np.allclose(res.power, dE, rtol=1e-5, atol=1e-7 * np.max(np.abs(dE)))
    # The project model's energies agree body by body.
    T_m, U_m = rc.Mechanism("1R2T").energy(q, qd)
    T_f, U_f = FC.energy("1R2T", q, qd)
    assert np.allclose(T_m, T_f, rtol=1e-12) and np.allclose(U_m, U_f, rtol=1e-12)


def test_reaction_grows_as_the_motion_nears_the_switch():
    motion = rc.paper_motion("1R2T", 0.5)
    q, qd, qdd = motion.evaluate(0.5 - np.array([1e-2, 1e-3, 1e-4]))
    res = FC.solve("1R2T", q, qd, qdd)
    s = np.array([np.sin(x[0] - np.arctan2(x[1], x[2])) for x in q])
    # mu ~ 1/sin(theta - d4) in 1R2T (docs/model.md): mu * sin(theta - d4) settles to the load.
    prod = res.mu * s
    assert np.all(np.abs(res.mu[1:]) > 10 * np.abs(res.mu[:-1]))
    assert abs(prod[2] / prod[1] - 1) < 0.05


def test_protocol_recovers_f1_f3():
    for mode in ("1R2T", "2R1T"):
        tr = rc.paper_motion(mode, 0.5).sample(20.0)
        sl = slice(1, 8)  # away from the switch, where the protocol is well posed
        Fm = rc.Mechanism(mode).forces(tr.q[sl], tr.qd[sl], tr.qdd[sl])
        pr = adams_protocol(FC, mode, tr.q[sl], tr.qd[sl], tr.qdd[sl], Fm)
        assert np.max(pr.pose_error) < 1e-10
        assert np.max(np.abs(pr.F - Fm)) < _tol(Fm)
        # A wrong f4 gives wrong f1-f3.
        bad = Fm.copy()
        bad[:, 3] += 0.01
        wrong = adams_protocol(FC, mode, tr.q[sl], tr.qd[sl], tr.qdd[sl], bad).F
        assert np.max(np.abs(wrong[:, :3] - Fm[:, :3])) > 1e-4


def test_protocol_pose_solve_converges_at_a_coarse_rate_through_the_switch():
    # 2R1T starts at the switch configuration, where the constraint gradient vanishes and Newton
    # converges only linearly; as `verify --rate 20` samples it (every PROTOCOL_STRIDE-th sample and
    # the last: t = 0 and 0.5 s), the neighbouring sample that seeds the solve is the far end.
    tr = rc.paper_motion("2R1T", 0.5).sample(20.0)
    k = [0, len(tr.t) - 1]
    Fm = rc.Mechanism("2R1T").forces(tr.q[k], tr.qd[k], tr.qdd[k])
    pr = adams_protocol(FC, "2R1T", tr.q[k], tr.qd[k], tr.qdd[k], Fm)
    assert pr.pose_error[0] < 1e-5  # at the switch the residual fixes the pose only to about its sqrt
    assert pr.pose_error[1] < 1e-10
    assert pr.condition_number[1] < 1e4 and np.max(np.abs(pr.F - Fm)[1, :3]) < _tol(Fm)


def test_bad_input_is_an_error():
    with pytest.raises(rc.InputError, match="non-finite"):
        FC.solve("1R2T", [0.0, 0.0, np.nan], [0, 0, 0], [0, 0, 0])
    with pytest.raises(rc.InputError, match="'min-max'.*pinv, zero-reaction"):
        FC.solve("1R2T", [0.0, 0.0, 0.25], [0, 0, 0], [0, 0, 0], method="min-max")
    with pytest.raises(rc.WorkspaceError, match="limb 1") as ei:
        FC.solve("1R2T", [0.0, 0.0, 0.40], [0, 0, 0], [0, 0, 0])
    assert ei.value.limb == 1 and ei.value.shortfall == pytest.approx(0.40 - FC.params.L)
