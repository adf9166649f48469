"""The two forms of the distribution call, the single-sample Mechanism.distribute, and uses_compiled()."""

import os

import numpy as np
import pytest

from rpm_casadi import ForceSplit, InputError, Mechanism, Parameters, distribute, distribute_state
from rpm_casadi.backend import select
from rpm_casadi.distribution import available_qp_solvers

#: The fields of a ForceDistribution with one entry per sample.
PER_SAMPLE = ("F", "feasible", "s", "margin", "reaction", "condition_number", "solver_status")

Q, QD, QDD = [0.1, 0.1, 0.24], [0.2, 0.1, 0.0], [1.0, 0.0, 0.0]


def test_each_form_refuses_the_other_input():
    mech = Mechanism("1R2T", compiled=False)
    st = mech.state(Q, QD, QDD)
    with pytest.raises(InputError, match="distribute_state"):
        distribute(st, None)
    with pytest.raises(InputError, match=r"distribute\(J, tau\)"):
        distribute_state(st.J)
    a = distribute(st.J, st.tau, split=ForceSplit("exact", fmin=-3, fmax=3), compiled=False)
    b = distribute_state(st, split=ForceSplit("exact", fmin=-3, fmax=3), compiled=False)
    assert np.array_equal(a.F, b.F) and a.reaction is None and b.reaction is not None


@pytest.mark.parametrize("method", ["exact"] + [f"qp:{s}" for s in available_qp_solvers()[:1]])
def test_single_sample_drops_the_sample_axis_on_every_field(method):
    mech = Mechanism("1R2T", compiled=False)
    split = ForceSplit(method, fmin=-3, fmax=3)
    one = mech.distribute(Q, QD, QDD, split=split)
    many = mech.distribute(np.array([Q, Q]), np.array([QD, QD]), np.array([QDD, QDD]), split=split)
    assert one.F.shape == (4,)
    for name in PER_SAMPLE:
        a, b = getattr(one, name), getattr(many, name)
        if b is None:
            assert a is None, name
            continue
        assert np.ndim(a) == np.ndim(b) - 1 and np.array_equal(a, b[0]), name
    assert (one.solver_status is not None) == method.startswith("qp:")


def test_uses_compiled_does_not_compile(tmp_path, monkeypatch):
    monkeypatch.setenv("RPM_CASADI_CACHE", str(tmp_path))

    def no_build(*args):
        raise AssertionError("uses_compiled() must not load or build a library")

    monkeypatch.setattr(select, "model_core", no_build)
    monkeypatch.setattr(select, "split_core", no_build)
    mech = Mechanism("1R2T", Parameters(m_platform=0.2542), compiled=True)  # compiled by no other test
    assert not mech.uses_compiled()
    assert [n for n in os.listdir(tmp_path) if n != "model"] == []  # model/: the serialised SX Functions
    with pytest.raises(AssertionError, match="must not"):
        mech.load_compiled()  # the explicit form does load
    assert not Mechanism("1R2T", compiled=False).load_compiled()


# -- one rule for one sample, one result type --------------------------------------------------------------------


def test_one_sample_state_and_distribute_state_drop_the_sample_axis():
    """Issue 17.1: distribute_state was always batched; now one sample drops the leading axis everywhere."""
    mech = Mechanism("1R2T", compiled=False)
    st = mech.state(Q, QD, QDD)
    assert st.J.shape == (4, 3) and st.tau.shape == (3,) and st.J4.shape == (4, 4) and len(st) == 1
    one = distribute_state(st, split="exact")
    assert one.F.shape == (4,) and np.ndim(one.s) == 0 and np.ndim(one.reaction) == 0
    two = distribute_state(mech.state(np.array([Q, Q]), np.array([QD, QD]), np.array([QDD, QDD])), split="exact")
    assert two.F.shape == (2, 4) and np.array_equal(two.F[1], one.F) and two.reaction[0] == one.reaction
    batch_of_one = mech.distribute(np.array([Q]), np.array([QD]), np.array([QDD]))
    assert batch_of_one.F.shape == (1, 4)


def test_controller_batch_is_a_force_distribution_like_mechanism_distribute(rng):
    """Issue 17.3: batch() returned (F, tau) or (F, feasible) depending on the method."""
    from rpm_casadi import ForceController, ForceDistribution

    split = ForceSplit("exact", fmin=-3, fmax=3)
    mech = Mechanism("2R1T", compiled=False)
    ctrl = ForceController(mech, split)
    Qs = np.array([[0.05, 0.02, 0.24], [0.0, 0.1, 0.25], [-0.05, 0.0, 0.23]])
    Z = rng.normal(scale=0.1, size=(3, 3))
    got, want = ctrl.batch(Qs, Z, Z), mech.distribute(Qs, Z, Z, split=split)
    assert isinstance(got, ForceDistribution) and got.split == split
    for name in PER_SAMPLE:
        a, b = getattr(got, name), getattr(want, name)
        assert (a is None and b is None) or np.array_equal(a, b), name
    for k in range(3):  # the one-sample call agrees with the batch
        assert np.allclose(ctrl(Qs[k], Z[k], Z[k]), got.F[k], rtol=1e-12, atol=1e-12)
    assert ForceController("1R2T").mechanism.mode.name == "1R2T"  # a mode name builds the Mechanism
    with pytest.raises(InputError, match="controller"):
        ForceController("1R2T", "qp:osqp")


def test_controller_check_limits():
    from rpm_casadi import ForceController, WorkspaceError

    q = [np.pi / 2, 0.0, 0.23]  # within reach, beyond the platform joints' range limit
    with pytest.raises(WorkspaceError):
        Mechanism("1R2T", compiled=False).ik(q)
    assert np.all(np.isfinite(ForceController("1R2T")(q, [0, 0, 0], [0, 0, 0])))
    with pytest.raises(WorkspaceError, match="limit"):
        ForceController("1R2T", check_limits=True)(q, [0, 0, 0], [0, 0, 0])


def test_force_solution_has_one_spelling_of_the_forces():
    from rpm_casadi import ForceDistribution, paper_motion, solve_trajectory

    tr = paper_motion("1R2T", 1.0).sample(50)
    sol = solve_trajectory("1R2T", tr, split=ForceSplit("exact", fmin=-3, fmax=3))
    assert isinstance(sol, ForceDistribution) and not hasattr(sol, "distribution")
    assert sol.F.shape == (51, 4) and sol.feasible.shape == (51,) and sol.method == "exact"
    F = Mechanism("1R2T").forces(tr.q, tr.qd, tr.qdd, split=sol.split)
    assert np.allclose(sol.F, F, rtol=1e-12, atol=1e-12)
    with pytest.raises(InputError, match="mode"):
        solve_trajectory("2R1T", tr)


# -- min_duration and compare_methods ------------------------------------------------------------------------------


def _pinv_numpy(J, tau, w):
    """F = W^-1 J (J^T W^-1 J)^-1 tau by numpy, per sample (independent of the CasADi graphs)."""
    Wi = np.diag(1.0 / np.asarray(w, dtype=float))
    return np.array([Wi @ Jk @ np.linalg.solve(Jk.T @ Wi @ Jk, tk) for Jk, tk in zip(J, tau, strict=True)])


def test_min_duration_touches_the_bound_and_one_percent_less_breaks_it():
    import rpm_casadi as rc

    start, end = (0.2, -0.04, 0.26), (-0.2, 0.04, 0.26)  # the static peak is about 2.2 N
    bound, rate = 3.0, 400.0
    split = ForceSplit("pinv", fmin=-bound, fmax=bound)

    def build(td):
        return rc.QuinticMotion("1R2T", start, end, duration=td)

    found = rc.min_duration(build, split=split, rate=rate, start=1.0)
    mech = Mechanism("1R2T", compiled=False)

    def peak(td):
        tr = build(td).sample(rate)
        return np.max(np.abs(_pinv_numpy(mech.jacobian(tr.q), mech.inverse_dynamics(tr.q, tr.qd, tr.qdd), np.ones(4))))

    assert peak(found.duration) <= bound * (1 + 1e-9)
    assert peak(found.duration) > bound * 0.98  # the forces touch the bound (1 ms resolution)
    assert peak(found.duration * 0.99) > bound  # 1 % faster breaks it
    assert found.solutions[0].trajectory.t[-1] == pytest.approx(found.duration)
    assert round(found.duration / found.resolution) * found.resolution == pytest.approx(found.duration)
    with pytest.raises(rc.InfeasibleError, match="static load"):  # gravity alone needs more than 2 N
        rc.min_duration(build, split=ForceSplit("pinv", fmin=-2.0, fmax=2.0), rate=rate)
    with pytest.raises(InputError, match="bounds"):
        rc.min_duration(build, split="pinv")


def test_compare_methods_against_an_independent_pinv():
    import rpm_casadi as rc

    trajs = rc.paper_scenario(1.0).sample(100)
    split = ForceSplit(weights=[1, 2, 1, 1], fmin=-2.4, fmax=2.4)
    rows = rc.compare_methods(trajs, split=split, methods=["pinv", "exact", "zero-reaction", "max-margin"])
    by = {r.method: r for r in rows}
    assert list(by) == ["pinv", "exact", "zero-reaction", "max-margin"]
    F = np.vstack([_pinv_numpy(Mechanism(t.mode).jacobian(t.q), Mechanism(t.mode).inverse_dynamics(t.q, t.qd, t.qdd),
                               [0.5, 1, 0.5, 0.5]) for t in trajs])
    assert np.allclose(by["pinv"].peaks, np.max(np.abs(F), axis=0), rtol=1e-10)
    assert by["pinv"].infeasible == int(np.sum(np.any(np.abs(F) > 2.4 * (1 + 1e-9), axis=1)))
    assert by["exact"].infeasible <= by["pinv"].infeasible and by["zero-reaction"].peak_reaction == 0.0
    assert np.all(by["exact"].peaks <= 2.4 * (1 + 1e-9)) or by["exact"].infeasible > 0
    assert "max-margin" not in {r.method for r in rc.compare_methods(trajs, methods=["max-margin"])}  # unbounded
