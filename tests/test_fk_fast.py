"""The fast path of Mechanism.fk (rpm_fk_<m> on bound buffers, screened): the poses of the general path,
its errors word for word, and taken whenever it applies."""

import numpy as np
import pytest

import reference as ref
import rpm_casadi as rc
from rpm_casadi import Mechanism, RpmError
from rpm_casadi.codegen.build import find_compiler
from rpm_casadi.mechanism import mechanism as mechanism_module
from rpm_casadi.model.forward_kinematics import forward_kinematics

needs_cc = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
BACKENDS = [pytest.param(True, marks=[needs_cc, pytest.mark.slow], id="compiled"), pytest.param(False, id="sx")]


def _mechanism(mode, compiled, params=None):
    m = Mechanism(mode, params, compiled=compiled)
    if compiled:  # the one-sample fast paths use the compiled core once both cores are loaded
        assert m.load_compiled()
        m.forces(np.array([[0.1, 0.0, 0.25]] * 2), np.zeros((2, 3)), np.zeros((2, 3)))  # loads the split core
    assert m.uses_compiled() == compiled
    return m


def _unlimited():
    free = (-np.inf, np.inf)
    return rc.Parameters(z_min=-np.inf, d1_range=free, d2_range=free, d3_range=free, d4_range=free,
                         base_joint_range=(free,) * 3, platform_joint_range=(free,) * 3)


@pytest.fixture
def general_only(monkeypatch):
    """Mechanism.fk without its general path: a call that falls back fails loudly."""
    def refuse(*args, **kw):
        raise AssertionError("the general path was taken")
    monkeypatch.setattr(mechanism_module, "forward_kinematics", refuse)


@pytest.mark.parametrize("compiled", BACKENDS)
@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_fast_path_gives_the_pose_and_the_general_path_result(mode, compiled, rng):
    m = _mechanism(mode, compiled)
    Q = ref.random_poses(mode, rng, 40)
    D = np.array([ref.actuators(ref.q4_of(mode, q), m.params.a, m.params.L) for q in Q])  # numpy IK
    fast_one = np.array([m.fk(d) for d in D])
    fast_guess = np.array([m.fk(list(d), list(q + 0.005)) for d, q in zip(D, Q, strict=True)])
    fast_batch = m.fk(D)
    general = forward_kinematics(m, D)
    for got in (fast_one, fast_guess, fast_batch):
        assert got.shape == Q.shape
        assert np.max(np.abs(got - Q)) < 1e-12
        assert np.max(np.abs(got - general)) < 1e-12


@pytest.mark.parametrize("compiled", BACKENDS)
def test_fast_path_is_taken(compiled, rng, monkeypatch, general_only):
    m = _mechanism("2R1T", compiled)
    Q = ref.random_poses("2R1T", rng, 5)
    D = m.ik(Q)
    assert np.max(np.abs(m.fk(D[0]) - Q[0])) < 1e-12  # one sample
    assert np.max(np.abs(m.fk(D, Q[0]) - Q)) < 1e-12  # a batch, one guess
    fk = m._fast._bound().fk.fk.fn
    assert fk.is_a("External") == compiled  # the compiled rpm_fk_2r1t when the core is in use


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_inconsistent_d_gives_the_least_squares_pose(mode, rng):
    """d off every pose (encoder noise) with a larger tol: the least-squares pose, as the general path,
    where the gradient J^T r of |r|^2 / 2 vanishes (r from the numpy IK of the reference)."""
    m = _mechanism(mode, False)
    Q = ref.random_poses(mode, rng, 10)
    D = m.ik(Q) + rng.normal(scale=1e-5, size=(10, 4))
    fast = np.array([m.fk(d, tol=1e-3) for d in D])
    assert np.max(np.abs(fast - forward_kinematics(m, D, tol=1e-3))) < 1e-12
    assert np.max(np.abs(m.fk(D, tol=1e-3) - fast)) < 1e-12
    for q, d in zip(fast, D, strict=True):
        r = ref.actuators(ref.q4_of(mode, q), m.params.a, m.params.L) - d
        assert np.max(np.abs(m.jacobian(q).T @ r)) < 1e-12


def test_general_path_converges_at_a_flat_least_squares_pose():
    """At an inconsistent d |r| is flat at its minimum to rounding: the general path used to crawl there,
    refusing the full step that only rounding made look uphill, and ran out of iterations."""
    m = Mechanism("2R1T", _unlimited(), compiled=False)
    d = np.array([0.05336094126447834, 0.614796377113047, 0.30733205059288626, 1.1322951154159369])
    q = forward_kinematics(m, d, tol=1e-2)
    r = ref.actuators(ref.q4_of("2R1T", q), m.params.a, m.params.L) - d
    assert np.max(np.abs(m.jacobian(q).T @ r)) < 1e-12


def _bad_cases():
    m = Mechanism("1R2T", compiled=False)
    q = np.array([0.1, -0.02, 0.25])
    d = m.ik(q)
    U = np.linalg.svd(m.jacobian(q))[0]
    below = np.array([0.1, -0.02, -0.25])
    free = _unlimited()
    d_free = Mechanism("1R2T", free).ik(q)
    return [
        ("out of reach", None, [1.0, 1.0, 1.0, 0.0], None, {}),
        ("not a pose", None, d + 1e-4 * U[:, 3], None, {}),
        ("no convergence", None, Mechanism("2R1T").ik([0.15, -0.1, 0.26]), [0.0, 0.0, 0.23], {"max_iter": 1}),
        ("few iterations", None, d, None, {"max_iter": 3}),
        ("guess out of reach", None, d, [0.0, 0.0, 0.0], {}),
        ("far guess", None, d, [1.2, 0.2, 0.1], {}),
        ("another assembly", free, Mechanism("1R2T", free).ik(below), below, {}),
        ("assembly modes meet", free, Mechanism("1R2T", free).ik([0.0, 0.0, 0.33]), None, {}),
        ("limit", rc.Parameters(d1_range=(-0.5, float(d_free[0]) - 1e-3)), d_free, None, {}),
        ("string", None, [0.3, 0.3, "x", 0.0], None, {}),
        ("nan", None, [0.3, 0.3, np.nan, 0.0], None, {}),
        ("shape", None, [0.3, 0.3, 0.3], None, {}),
        ("bad guess", None, d, [0.0, 0.0], {}),
        ("bad tol", None, d, None, {"tol": -1.0}),
        ("int tol", None, d, None, {"tol": 1}),
        ("bad max_iter", None, d, None, {"max_iter": 0}),
        ("batch", None, np.array([d, d, [1.0, 1.0, 1.0, 0.0], d]), None, {}),
        ("batch guesses", None, np.array([d, d]), np.array([q, q, q]), {}),
    ]


BAD = _bad_cases()


@pytest.mark.parametrize("compiled", BACKENDS)
@pytest.mark.parametrize("what, params, d, guess, kw", BAD, ids=[b[0] for b in BAD])
def test_errors_and_results_are_those_of_the_general_path(what, params, d, guess, kw, compiled):
    if compiled and params is not None:
        pytest.skip("a compiled core per parameter set costs a build; the screen is the same on SX")
    m = _mechanism("1R2T", compiled, params)
    try:
        want = forward_kinematics(m, d, guess, **kw)
    except RpmError as exc:
        with pytest.raises(RpmError) as got:
            m.fk(d, guess, **kw)
        assert type(got.value) is type(exc) and str(got.value) == str(exc)
        assert getattr(got.value, "index", None) == getattr(exc, "index", None)
    else:  # the case is one the general path solves (a far guess, a few iterations): the same pose
        assert np.max(np.abs(m.fk(d, guess, **kw) - want)) < 1e-12


def test_a_batch_mixes_both_paths(rng):
    """Samples the screen leaves to the general path (a far guess) take it; the others stay fast."""
    m = _mechanism("1R2T", False)
    Q = ref.random_poses("1R2T", rng, 6)
    G = Q + 0.002
    G[2] = [1.2, 0.2, 0.1]  # far: the screen leaves it to the general path
    got = m.fk(m.ik(Q), G)
    assert np.max(np.abs(got - forward_kinematics(m, m.ik(Q), G))) < 1e-12
