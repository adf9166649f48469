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
    assert os.listdir(tmp_path) == []
    with pytest.raises(AssertionError, match="must not"):
        mech.load_compiled()  # the explicit form does load
    assert not Mechanism("1R2T", compiled=False).load_compiled()
