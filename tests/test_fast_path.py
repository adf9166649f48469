"""The one-sample calls of Mechanism: the same numbers and the same errors for every input form.

A plain list or float array of one sample runs on the bound buffers of the fast path; an object
array of the same numbers, and a batch, run the generic path: they must agree exactly.
"""

import numpy as np
import pytest

import reference as ref
from rpm_casadi import ForceSplit, Mechanism
from rpm_casadi.codegen.build import find_compiler
from rpm_casadi.errors import InputError, RpmError, SingularityError, WorkspaceError

needs_cc = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
CALLS = ("ik", "jacobian", "inverse_dynamics", "forces", "forces_w")


def _call(m, name, q, qd, qdd):
    if name in ("ik", "jacobian"):
        return getattr(m, name)(q)
    if name == "forces_w":
        return m.forces(q, qd, qdd, split=ForceSplit(weights=[1.0, 2.0, 0.5, 1.5]))
    return getattr(m, name)(q, qd, qdd)


def _batched(m, name, q, qd, qdd):
    """The batched path for one sample: a batch of two copies, first row."""
    two = [np.array([x, x]) for x in (q, qd, qdd)]
    return _call(m, name, *two)[0]


def _generic(x):
    """The same numbers as an object array: the generic path's input."""
    return None if x is None else np.array(x, dtype=object)


def _fast_mechanism(mode, compiled):
    m = Mechanism(mode, compiled=compiled)
    if compiled:
        assert m.load_compiled()
        m.forces(np.array([[0.1, 0.0, 0.25]] * 2), np.zeros((2, 3)), np.zeros((2, 3)))  # loads the split core
    assert m.uses_compiled() == compiled
    return m


@pytest.mark.parametrize("compiled", [pytest.param(True, marks=[needs_cc, pytest.mark.slow]), False])
@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_one_sample_equals_the_batch(mode, compiled, rng):
    m = _fast_mechanism(mode, compiled)
    Q = ref.random_poses(mode, rng, 25)
    QD, QDD = rng.normal(size=(25, 3)), rng.normal(size=(25, 3))
    for k in range(25):
        for name in CALLS:
            b = _batched(m, name, Q[k], QD[k], QDD[k])
            for form in (np.asarray, list, _generic):  # arrays and lists: the fast path; objects: the generic one
                a = _call(m, name, form(Q[k]), form(QD[k]), form(QDD[k]))
                assert a.shape == b.shape and np.allclose(a, b, rtol=1e-12, atol=1e-12), (name, k, a, b)
    # and against the SX graphs, which share no buffers with it
    sx = Mechanism(mode, compiled=False)
    for name in CALLS:
        assert np.allclose(_call(m, name, Q[0], QD[0], QDD[0]), _batched(sx, name, Q[0], QD[0], QDD[0]),
                           rtol=1e-10, atol=1e-12)


BAD = [
    ("out of reach", [0.0, 0.0, 0.5], WorkspaceError),
    ("below the base", [0.0, 0.0, -0.01], WorkspaceError),
    ("joint limit", [np.pi / 2, 0.0, 0.23], WorkspaceError),
    ("string", ["0.1", 0, 0.25], InputError),
    ("complex", [0.1 + 1j, 0.0, 0.25], InputError),
    ("None", None, InputError),
    ("nan", [np.nan, 0.0, 0.25], InputError),
    ("inf", [0.1, np.inf, 0.25], InputError),
    ("short", [0.1, 0.0], InputError),
]


@pytest.mark.parametrize("compiled", [pytest.param(True, marks=[needs_cc, pytest.mark.slow]), False])
@pytest.mark.parametrize("what,q,error", BAD, ids=[b[0] for b in BAD])
def test_one_sample_raises_the_errors_of_the_generic_path(what, q, error, compiled):
    m = _fast_mechanism("1R2T", compiled)
    z = np.zeros(3)
    for name in CALLS:
        with pytest.raises(error) as fast:
            _call(m, name, q, z, z)
        if error is WorkspaceError:  # a plain pose: the generic path gives the same error, word for word
            with pytest.raises(RpmError) as generic:
                _call(m, name, _generic(q), z, z)
            assert type(fast.value) is type(generic.value) and str(fast.value) == str(generic.value), name
    if what == "out of reach":
        assert "limb 1" in str(fast.value)
    if what == "below the base":
        assert fast.value.limit == "z"
    if what == "joint limit":
        assert fast.value.limit.startswith("platform_joint")


@pytest.mark.parametrize("compiled", [pytest.param(True, marks=[needs_cc, pytest.mark.slow]), False])
def test_one_sample_near_a_singularity_and_bad_velocity(compiled):
    m = _fast_mechanism("1R2T", compiled)
    q = [0.1, 0.0, 0.25]
    with pytest.raises(InputError, match="qd"):
        m.forces(q, [0.0, np.nan, 0.0], np.zeros(3))
    with pytest.raises(InputError, match="qdd"):
        m.inverse_dynamics(q, np.zeros(3), [0.0, 0.0])
    with pytest.raises(InputError, match="weights"):
        m.forces(q, np.zeros(3), np.zeros(3), split=ForceSplit(weights=[1, 1, 1, -1]))
    # a condition limit the pose exceeds: the same SingularityError as the batch of one
    with pytest.raises(SingularityError) as fast:
        m.forces(q, np.zeros(3), np.zeros(3), split=ForceSplit(cond_max=1.5))
    with pytest.raises(SingularityError) as batch:
        m.forces(np.array([q]), np.zeros((1, 3)), np.zeros((1, 3)), split=ForceSplit(cond_max=1.5))
    assert fast.value.condition_number == pytest.approx(batch.value.condition_number, rel=1e-9)


def test_closed_form_condition_numbers_match_numpy(rng):
    """The batch's closed-form condition numbers of J^T W^-1 J against np.linalg.cond (an SVD)."""
    from rpm_casadi.distribution.closed_form import condition_numbers, weighted_gram

    J = rng.normal(size=(500, 4, 3))
    J[:50, :, 2] = J[:50, :, 1] + 1e-3 * rng.normal(size=(50, 4))  # ill-conditioned: handed to eigvalsh
    G = weighted_gram(J, rng.uniform(0.5, 2.0, 4))
    G[50], G[51], G[52], G[53] = 0.0, np.diag([1.0, 1.0, -1.0]), np.nan, np.eye(3)
    got = condition_numbers(G)
    want = np.linalg.cond(np.nan_to_num(G, nan=0.0))
    want[[50, 51, 52]] = np.inf
    fin = np.isfinite(want)
    assert np.array_equal(np.isfinite(got), fin)
    assert np.all(want[:50] > 1e4)
    assert np.allclose(got[fin], want[fin], rtol=1e-6)  # eigvalsh of a Gram matrix: ~1e-16 cond relative
    assert np.allclose(got[54:], want[54:], rtol=1e-10)
    assert got[53] == 1.0


REACH_BOUNDARY = [0.0, 0.0, 0.33]  # theta = x = 0: every radicand of Eq. (6) is exactly 0 at z = 0.33 m


@pytest.mark.parametrize("compiled", [pytest.param(True, marks=[needs_cc, pytest.mark.slow]), False])
def test_reach_boundary_is_a_workspace_error(compiled):
    """Issue 18.9: exactly at the reach boundary the one-sample calls raised a bare ValueError (fsum)."""
    m = _fast_mechanism("1R2T", compiled)
    z = [0.0, 0.0, 0.0]
    for call in (lambda: m.forces(REACH_BOUNDARY, z, z), lambda: m.jacobian(REACH_BOUNDARY),
                 lambda: m.inverse_dynamics(REACH_BOUNDARY, z, z), lambda: m.ik(REACH_BOUNDARY)):
        with pytest.raises(WorkspaceError):
            call()


@pytest.mark.parametrize("angle", [2 * np.pi + 0.05, -2 * np.pi + 0.05, np.pi + 1e-9])
@pytest.mark.parametrize("mode, index", [("1R2T", 0), ("2R1T", 0), ("2R1T", 1)])
def test_angles_are_not_wrapped(mode, index, angle):
    """Issue 18.17: ik([2 pi + 0.05, 0, 0.24]) equalled ik([0.05, 0, 0.24]); now it is out of the limits."""
    m = Mechanism(mode, compiled=False)
    q = [0.0, 0.0, 0.24]
    q[index] = angle
    z = np.zeros(3)
    name = m.mode.coordinates[index]
    for call in (lambda: m.ik(q), lambda: m.jacobian(q), lambda: m.forces(q, z, z), lambda: m.state(q, z, z),
                 lambda: m.ik(np.array([q, q]))):
        with pytest.raises(WorkspaceError) as exc:
            call()
        assert exc.value.limit == name and name in str(exc.value)
    q[index] = 0.05  # inside: fine
    assert np.all(np.isfinite(m.ik(q)))


def test_masked_arrays_are_refused():
    """Issue 18.18: ik ignored the mask of a masked array."""
    m = Mechanism("1R2T", compiled=False)
    q = np.ma.masked_array([0.1, 0.0, 0.25], mask=[False, True, False])
    z = np.zeros(3)
    for call in (lambda: m.ik(q), lambda: m.jacobian(q), lambda: m.forces(q, z, z), lambda: m.state(q, z, z),
                 lambda: m.inverse_dynamics([0.1, 0.0, 0.25], q, z), lambda: m.mass_matrix(q),
                 lambda: m.check_reach(q), lambda: m.to_q4(q)):
        with pytest.raises(InputError, match="masked"):
            call()


def test_unknown_mode_lists_the_operation_modes():
    with pytest.raises(InputError, match="1R2T and 2R1T") as exc:
        Mechanism(1)
    assert "4DOF" not in str(exc.value)  # accepted, documented in docs/model.md, not offered (issue 18)
