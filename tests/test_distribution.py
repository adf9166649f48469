"""The closed-form split: J^T F = tau and minimal F^T W F over all solutions."""

import numpy as np
import pytest

import reference as ref
from rpm_casadi import ForceSplit, InputError, Mechanism, SingularityError, distribute
from rpm_casadi.distribution import pinv_sx


def _null(J):
    """Unit vector spanning the null space of J^T (4,) by SVD (independent of the code)."""
    return np.linalg.svd(J.T)[2][-1]


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
@pytest.mark.parametrize("weights", [None, (1.0, 2.0, 0.5, 10.0)])
def test_equilibrium_and_minimum_weighted_norm(mode, weights, rng):
    mech = Mechanism(mode)
    Q = ref.random_poses(mode, rng, 50)
    qd, qdd = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    J = mech.jacobian(Q)
    tau = mech.inverse_dynamics(Q, qd, qdd)
    res = distribute(J, tau, split=ForceSplit(weights=weights))
    W = np.diag(np.ones(4) if weights is None else weights)
    for Jk, tk, Fk in zip(J, tau, res.F, strict=True):
        assert np.allclose(Jk.T @ Fk, tk, rtol=1e-12, atol=1e-12)
        n = _null(Jk)
        assert np.allclose(Jk.T @ n, 0, atol=1e-12)
        base = Fk @ W @ Fk
        # Optimality: F^T W n = 0, and every other solution F + s n costs more.
        assert abs(Fk @ W @ n) < 1e-10 * (1 + np.linalg.norm(Fk))
        for s in rng.normal(scale=np.linalg.norm(Fk) + 1e-3, size=8):
            other = Fk + s * n
            assert other @ W @ other > base


def test_known_value_by_hand():
    """For J = [I; 0] the split is F = (tau, 0); with J^T = [1 1 ...] it divides evenly."""
    J = np.vstack([np.eye(3), np.zeros((1, 3))])
    assert np.allclose(distribute(J, [1.0, 2.0, 3.0]).F, [1, 2, 3, 0])
    J = np.array([[1.0, 0, 0], [1.0, 0, 0], [0, 1, 0], [0, 0, 1]])
    assert np.allclose(distribute(J, [2.0, 1.0, 1.0]).F, [1, 1, 1, 1])
    # W = diag(1, 3): the cheap actuator carries three quarters of the load.
    assert np.allclose(distribute(J, [4.0, 0, 0], split=ForceSplit(weights=[1, 3, 1, 1])).F, [3, 1, 0, 0])


def test_mechanism_forces_equal_distribute(rng):
    mech = Mechanism("2R1T")
    Q = ref.random_poses("2R1T", rng, 5)
    z = np.zeros((5, 3))
    F = mech.forces(Q, z, z, split=ForceSplit(weights=[1, 1, 2, 2]))
    want = distribute(mech.jacobian(Q), mech.gravity(Q), split=ForceSplit(weights=[1, 1, 2, 2])).F
    assert np.allclose(F, want, atol=1e-14)


def test_sx_expression_matches_numpy(rng):
    import casadi as ca

    J = ca.SX.sym("J", 4, 3)
    tau = ca.SX.sym("tau", 3)
    w = ca.SX.sym("w", 4)
    f = ca.Function("f", [J, tau, w], [pinv_sx(J, tau, w)])
    Jn, tn, wn = rng.normal(size=(4, 3)), rng.normal(size=3), rng.uniform(0.5, 2, size=4)
    got = distribute(Jn, tn, split=ForceSplit(weights=wn)).F
    assert np.allclose(np.asarray(f(Jn, tn, wn)).ravel(), got, atol=1e-12)


@pytest.mark.parametrize("w", [[1, 1, 1, 0], [1, 1, 1, -1], [1, 1, 1], [1, np.nan, 1, 1]])
def test_bad_weights(w):
    with pytest.raises(InputError, match="weights"):
        distribute(np.eye(4, 3), [1, 1, 1], split=ForceSplit(weights=w))


def test_singular_jacobian_names_condition_number():
    J = np.array([[1.0, 2.0, 0], [2.0, 4.0, 0], [0, 0, 1], [0, 0, 1]])
    with pytest.raises(SingularityError) as ei:
        distribute(J, [1, 1, 1])
    assert ei.value.condition_number > 1e8
    assert "condition number" in str(ei.value)


def test_unknown_method():
    with pytest.raises(InputError, match="unknown method"):
        distribute(np.eye(4, 3), [1, 1, 1], split="magic")


@pytest.mark.parametrize("scale", [1e-150, 1e150, 1e160, 1e200, 1e300])
def test_a_common_scale_of_the_weights_changes_nothing(scale, rng):
    """Issue 18.3: weights all scaled by 1e150 or more gave NaN or -inf; the split is scale invariant.

    Checked against the unit-weight split (and a non-uniform W against the same W unscaled), on every
    path: rc.distribute, Mechanism.forces (one sample and a batch), a bounded method, the controller.
    """
    from rpm_casadi import ForceController

    mech = Mechanism("1R2T", compiled=False)
    Q = ref.random_poses("1R2T", rng, 6)
    qd, qdd = rng.normal(size=(6, 3)), rng.normal(size=(6, 3))
    J, tau = mech.jacobian(Q), mech.inverse_dynamics(Q, qd, qdd)
    unit = distribute(J, tau).F
    base_w = np.array([1.0, 2.0, 0.5, 3.0])
    shaped = distribute(J, tau, split=ForceSplit(weights=base_w)).F
    same = ForceSplit(weights=[scale] * 4)
    assert np.allclose(distribute(J, tau, split=same).F, unit, rtol=1e-12, atol=1e-12)
    assert np.allclose(distribute(J, tau, split=ForceSplit(weights=base_w * scale)).F, shaped, rtol=1e-12,
                       atol=1e-12)
    assert np.allclose(mech.forces(Q, qd, qdd, split=same), unit, rtol=1e-12, atol=1e-12)
    assert np.allclose(mech.forces(Q[0], qd[0], qdd[0], split=same), unit[0], rtol=1e-12, atol=1e-12)
    bounded = distribute(J, tau, split=ForceSplit("min-max", weights=[scale] * 4, fmin=-50, fmax=50)).F
    assert np.allclose(bounded, distribute(J, tau, split=ForceSplit("min-max", fmin=-50, fmax=50)).F, atol=1e-12)
    ctrl = ForceController(mech, same)
    assert np.allclose(ctrl(Q[0], qd[0], qdd[0]), unit[0], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("cond_max", [float("nan"), -1.0, 0.5, float("inf")])
def test_a_bad_cond_max_is_an_input_error(cond_max):
    """Issue 18.10: cond_max = nan or -1 raised SingularityError 'limit nan'."""
    with pytest.raises(InputError, match="cond_max"):
        distribute(np.eye(4, 3), [1, 1, 1], split=ForceSplit(cond_max=cond_max))


def test_zero_reaction_refuses_weights():
    """Issue 18.16: weights with zero-reaction have no effect, so they are refused."""
    with pytest.raises(InputError, match="weights"):
        ForceSplit("zero-reaction", weights=[1, 2, 1, 1])
