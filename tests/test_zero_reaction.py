"""Zero-reaction split, joint reaction and the null vector along the paper's motions."""

import numpy as np
import pytest

import reference as ref
from rpm_casadi import ForceSplit, Mechanism, distribute_state, paper_motion, paper_scenario
from rpm_casadi.distribution import null_vectors


def _q4_motion(mode, q, qd, qdd):
    """q4, qd4, qdd4 by hand-written chain rule (independent of the code's AD)."""
    if mode == "1R2T":
        th, x, z = q.T
        Z = np.zeros_like(th)
        return (np.column_stack([th, Z, x, z]), np.column_stack([qd[:, 0], Z, qd[:, 1], qd[:, 2]]),
                np.column_stack([qdd[:, 0], Z, qdd[:, 1], qdd[:, 2]]))
    th, ph, z = q.T
    thd, phd, zd = qd.T
    thdd, phdd, zdd = qdd.T
    sec2 = 1 / np.cos(th) ** 2
    x = z * np.tan(th)
    xd = zd * np.tan(th) + z * sec2 * thd
    xdd = zdd * np.tan(th) + 2 * zd * sec2 * thd + z * (2 * sec2 * np.tan(th) * thd**2 + sec2 * thdd)
    return (np.column_stack([th, ph, x, z]), np.column_stack([thd, phd, xd, zd]),
            np.column_stack([thdd, phdd, xdd, zdd]))


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
@pytest.mark.parametrize("td", [5.0, 0.5])
def test_zero_reaction_is_the_direct_4dof_solve(mode, td):
    motion = paper_motion(mode, td)
    t = np.linspace(0, td, 200)
    q, qd, qdd = motion.evaluate(t)
    mech = Mechanism(mode)
    res = distribute_state(mech.state(q, qd, qdd), split="zero-reaction")
    q4, qd4, qdd4 = _q4_motion(mode, q, qd, qdd)
    base = Mechanism("4DOF")
    J4, tau4 = base.jacobian(q4), base.inverse_dynamics(q4, qd4, qdd4)
    F = np.linalg.solve(np.transpose(J4, (0, 2, 1)), tau4[:, :, None])[:, :, 0]
    assert np.allclose(res.F, F, rtol=1e-10, atol=1e-12)
    # It is one of the mode's solutions, and it loads the reconfigurable joint with nothing.
    assert np.allclose(np.einsum("nki,nk->ni", mech.jacobian(q), res.F), mech.inverse_dynamics(q, qd, qdd), atol=1e-11)
    assert np.all(res.reaction == 0)


def _g(q4, p):
    d4 = ref.actuators(q4, p.a, p.L)[3]
    return np.sin(q4[1]) * np.sin(q4[0] - d4)


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_reaction_against_independent_residual(mode, params, rng):
    """mu = grad(g) . (tau4 - J4^T F) / |grad g|^2 with grad g by finite differences of docs/model.md's g."""
    q = ref.random_poses(mode, rng, 20)
    qd, qdd = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    mech = Mechanism(mode)
    res = distribute_state(mech.state(q, qd, qdd), split=ForceSplit("pinv", weights=[1, 2, 1, 3]))
    q4, qd4, qdd4 = _q4_motion(mode, q, qd, qdd)
    base = Mechanism("4DOF")
    h = 1e-7
    for k in range(20):
        gg = np.array([(_g(q4[k] + h * e, params) - _g(q4[k] - h * e, params)) / (2 * h) for e in np.eye(4)])
        r = base.inverse_dynamics(q4[k], qd4[k], qdd4[k]) - base.jacobian(q4[k]).T @ res.F[k]
        mu = gg @ r / (gg @ gg)
        assert res.reaction[k] == pytest.approx(mu, rel=1e-6, abs=1e-9)
        # The residual is all along grad(g): the joint supplies it as one constraint force.
        assert np.linalg.norm(r - mu * gg) < 1e-6 * (1 + np.linalg.norm(r))


def test_reaction_grows_near_the_switch_and_is_infinite_there():
    motion = paper_motion("1R2T", 5.0)
    t = 5.0 - np.array([1e-1, 1e-2, 1e-3, 0.0])
    q, qd, qdd = motion.evaluate(t)
    mech = Mechanism("1R2T")
    st = mech.state(q, qd, qdd)
    p = distribute_state(st)
    sin_gap = np.sin(st.q4[:, 0] - st.d[:, 3])
    # mu grows as 1/sin(theta - d4): their product stays put while mu grows by 1e6.
    prod = p.reaction[:3] * sin_gap[:3]
    assert np.ptp(prod) < 1e-3 * np.max(np.abs(prod))
    assert abs(p.reaction[2] / p.reaction[0]) > 1e5 and abs(p.reaction[2]) > 1e8
    assert np.isinf(p.reaction[3])
    z = distribute_state(st, split="zero-reaction")
    assert np.all(z.reaction == 0)


def test_switch_continuity_zero_reaction_and_pinv_jump():
    a, b = paper_scenario(5.0)
    qa, qda, qdda = a.evaluate([5.0])
    qb, qdb, qddb = b.evaluate([5.0])
    sa = Mechanism("1R2T").state(qa, qda, qdda)
    sb = Mechanism("2R1T").state(qb, qdb, qddb)
    za, zb = distribute_state(sa, split="zero-reaction").F[0], distribute_state(sb, split="zero-reaction").F[0]
    pa, pb = distribute_state(sa).F[0], distribute_state(sb).F[0]
    assert np.max(np.abs(za - zb)) < 1e-12
    jump = pb - pa
    # The minimum-norm split redistributes 1/3 N between f3 and the two x-sliders at the switch.
    assert np.max(np.abs(jump)) > 0.3
    assert jump[2] == pytest.approx(-2 * jump[0], rel=1e-6) and jump[0] == pytest.approx(jump[1], rel=1e-6)


def test_cofactor_null_vector_keeps_its_sign_along_the_paper_trajectory():
    for motion in paper_scenario(5.0):
        tr = motion.sample(1000)
        J = Mechanism(motion.mode).jacobian(tr.q)
        n = null_vectors(J)
        assert np.allclose(np.einsum("nki,nk->ni", J, n), 0, atol=1e-13)
        assert np.allclose(np.linalg.norm(n, axis=1), 1, atol=1e-14)
        assert np.all(np.einsum("ni,ni->n", n[1:], n[:-1]) > 0.99)
        # An SVD null vector spans the same line but its sign is arbitrary.
        svd = np.array([np.linalg.svd(Jk.T)[2][-1] for Jk in J[::250]])
        assert np.allclose(np.abs(np.einsum("ni,ni->n", svd, n[::250])), 1, atol=1e-12)


def test_mechanism_distribute_single_sample():
    mech = Mechanism("2R1T")
    r = mech.distribute([0.1, 0.1, 0.24], [0.2, 0.1, 0], [1.0, 0, 0], split=ForceSplit("exact", fmin=-3, fmax=3))
    assert r.F.shape == (4,) and np.ndim(r.s) == 0 and r.feasible
    F = mech.forces([0.1, 0.1, 0.24], [0.2, 0.1, 0], [1.0, 0, 0], split=ForceSplit("exact", fmin=-3, fmax=3))
    assert np.allclose(F, r.F)
