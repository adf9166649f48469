"""The one-sample fast path's screen and the batch's single evaluation (issue 19, target 2).

The screen's condition test is checked against numpy's SVD-based condition number, its reach and
limit decisions against the generic path's (which raises), and the fast path against the
environment (it reads none) and the batch against its evaluations (one per call)."""

from __future__ import annotations

import numpy as np
import pytest

import reference as ref
from rpm_casadi import DEFAULT_PARAMETERS, Mechanism
from rpm_casadi.backend import select
from rpm_casadi.backend.screen import condition_function, screen_function
from rpm_casadi.errors import RpmError
from rpm_casadi.mechanism import mechanism as mech_module


def test_condition_screen_against_numpy(rng):
    fn = condition_function()
    J = rng.normal(size=(200, 4, 3))
    J[:40, :, 2] = J[:40, :, 1] + 10.0 ** rng.uniform(-6, -1, size=(40, 1)) * rng.normal(size=(40, 4))
    w = rng.uniform(0.5, 2.0, size=(200, 4))
    thr = 10.0 ** rng.uniform(0, 8, size=200)
    cond = np.array([np.linalg.cond(Jk.T @ np.diag(1 / wk) @ Jk) for Jk, wk in zip(J, w, strict=True)])
    ok = np.array([float(fn(Jk.T.ravel(), wk, t)) for Jk, wk, t in zip(J, w, thr, strict=True)])
    clear = np.abs(np.log(cond / thr)) > 1e-6  # away from the threshold: the decision is numpy's
    assert clear.sum() > 190
    assert np.array_equal(ok[clear] == 1.0, (cond <= thr)[clear])
    assert float(fn(np.zeros(12), np.ones(4), 1e8)) == 0.0  # singular: screened out
    assert float(fn(np.full(12, np.nan), np.ones(4), 1e8)) == 0.0


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_screen_accepts_exactly_what_the_generic_path_accepts(mode, rng):
    """Poses in and out of reach and limits: the screen's ik flag is 1 where the generic path returns."""
    m = Mechanism(mode, compiled=False)
    kin = m.functions["kinematics"]
    screen = screen_function(DEFAULT_PARAMETERS, mode)
    Q = ref.random_poses(mode, rng, 30) * rng.uniform(0.5, 2.5, size=(30, 1))  # many out of reach or limits
    Q[::6, 0] = np.pi + 0.1  # angles beyond pi: refused, never wrapped
    z = np.zeros(3)
    verdicts = []
    for q in Q:
        rad, q4, _d, J, tau, lim = (np.asarray(v).ravel(order="F") for v in kin(q, z, z))
        ok = np.asarray(screen(q, z, z, rad, q4, J, tau, lim)).ravel()
        try:
            m._kinematics(np.array(q, dtype=object))  # the generic path's decision
            accepted = True
        except RpmError:
            accepted = False
        assert (ok[0] == 1.0) == accepted, q
        assert ok[0] >= ok[1] >= ok[2]
        verdicts.append(accepted)
    assert 5 < sum(verdicts) < 25  # both kinds were tried


def test_the_single_path_reads_no_environment(monkeypatch):
    m = Mechanism("1R2T")  # compiled=None: the environment's choice, read once
    q, z = [0.1, -0.02, 0.25], [0.0, 0.0, 0.0]
    first = [m.ik(q), m.jacobian(q), m.inverse_dynamics(q, z, z), m.forces(q, z, z)]

    def no(*_a, **_k):
        raise AssertionError("the one-sample path read the environment")

    monkeypatch.setattr(select, "compile_enabled", no)
    again = [m.ik(q), m.jacobian(q), m.inverse_dynamics(q, z, z), m.forces(q, z, z)]
    for a, b in zip(first, again, strict=True):
        assert np.array_equal(a, b)


def test_a_batch_is_one_evaluation(monkeypatch, rng):
    m = Mechanism("1R2T", compiled=False)
    Q = ref.random_poses("1R2T", rng, 50)
    V, A = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    calls = []
    real = mech_module.evaluate

    def counting(fn, n, *args, **kw):
        calls.append(fn.name())
        return real(fn, n, *args, **kw)

    monkeypatch.setattr(mech_module, "evaluate", counting)
    tau = m.inverse_dynamics(Q, V, A)
    d, J = m.ik(Q), m.jacobian(Q)
    tau_one = m.inverse_dynamics(Q, V[0], A[0])  # one velocity for all: shared, not repeated
    assert len(calls) == 4
    monkeypatch.setattr(mech_module, "evaluate", real)
    for k in (0, 17, 49):
        assert np.allclose(tau[k], m.inverse_dynamics(Q[k], V[k], A[k]), rtol=1e-12, atol=1e-12)
        assert np.allclose(tau_one[k], m.inverse_dynamics(Q[k], V[0], A[0]), rtol=1e-12, atol=1e-12)
        assert np.allclose(d[k], ref.actuators(ref.q4_of("1R2T", Q[k]), DEFAULT_PARAMETERS.a, DEFAULT_PARAMETERS.L),
                           atol=1e-12)
        assert np.allclose(J[k], m.jacobian(Q[k]), rtol=1e-12, atol=1e-12)
