"""The mechanical energy objective of ``optimize`` (Simpson's rule with the midpoints, one slack per power), checked
with independent code: the motion resampled at 20 kHz with the forces carried between the nodes (the end forces
interpolated and corrected onto J^T F = tau, by pinv here), its energy against the optimiser's and against the
formulation before issue 19 (two slacks, the trapezoidal rule), and the bounds between the nodes."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

import rpm_casadi as rc
import rpm_casadi.optimal.options as options
import rpm_casadi.optimal.problem as problem
from rpm_casadi.optimal import OptimalMotion, optimize
from rpm_casadi.trajectories import PAPER_POSES

START, END = PAPER_POSES["1R2T"]
SPLIT = rc.ForceSplit("exact", fmin=-5, fmax=5)
#: A small case: 10 intervals of 0.05 s.
CASE = {"objective": "energy", "duration": 0.5, "split": SPLIT, "intervals": 10}


@pytest.fixture(scope="module")
def motion() -> Iterator[OptimalMotion]:
    yield optimize("1R2T", START, END, **CASE)


def _reference_energy(m: OptimalMotion, rate: float = 20000.0) -> float:
    """``integral of sum_i |F_i d_i'| dt`` [J] of the motion resampled at ``rate``: at every sample the optimiser's end
    forces interpolated linearly in time and moved onto ``J^T F = tau`` by the least-norm correction (pinv);
    trapezoidal rule."""
    ph = m[0]
    mech = rc.Mechanism("1R2T")
    N, h = ph.intervals, ph.duration / ph.intervals
    k = int(np.ceil(rate * h))
    total = 0.0
    for i in range(N):
        tau_s = np.linspace(0.0, h, k + 1)
        q = ph.q[i] + tau_s[:, None] * ph.qd[i] + 0.5 * tau_s[:, None] ** 2 * ph.qdd[i]
        qd = ph.qd[i] + tau_s[:, None] * ph.qdd[i]
        st = mech.state(q, qd, np.repeat(ph.qdd[i][None], k + 1, axis=0), base=False).batched()
        J, tau = np.asarray(st.J), np.asarray(st.tau)
        a = (tau_s / h)[:, None]
        Fl = (1 - a) * ph.F[i] + a * ph.F[N + i]
        JT = np.transpose(J, (0, 2, 1))
        F = Fl + np.einsum("kij,kj->ki", np.linalg.pinv(JT), tau - np.einsum("kij,kj->ki", JT, Fl))
        p = np.abs(F * np.einsum("kij,kj->ki", J, qd)).sum(axis=1)
        total += float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(tau_s)))
    return total


def test_energy_check_against_an_independent_resampling(motion: OptimalMotion) -> None:
    """The energy check is the 20 kHz resampling computed here, and the optimiser's energy is within 3 % of it."""
    ref = _reference_energy(motion)
    assert motion.energy_check == pytest.approx(ref, rel=1e-6)
    assert motion.objective_value == pytest.approx(ref, rel=0.03)


def test_energy_bounds_hold_between_the_nodes(motion: OptimalMotion) -> None:
    """The forces split by the bounded exact split at 2 kHz are within -5..5 N everywhere."""
    (traj,) = motion.sample(rate=2000.0)
    sol = rc.solve_trajectory(traj.mode, traj, split=SPLIT)
    assert motion.max_violation <= 1e-9
    assert sol.all_feasible and np.max(np.abs(sol.F)) <= 5 + 1e-9


def test_energy_no_larger_than_the_previous_formulation(motion: OptimalMotion, monkeypatch: pytest.MonkeyPatch) -> None:
    """The true (resampled) energy of the optimum is no larger than the one the formulation before issue 19 found
    (two slacks, the trapezoidal rule on the force columns), within 0.1 %; the old objective underestimated its own
    motion's energy, the new one does not."""
    monkeypatch.setitem(problem.ENERGY_FORM, "slacks", 2)
    monkeypatch.setitem(problem.ENERGY_FORM, "simpson", False)
    monkeypatch.delitem(options.OBJECTIVE_OPTIONS, "energy")
    old = optimize("1R2T", START, END, **CASE)
    assert old.energy_check is not None and motion.energy_check is not None
    assert motion.energy_check <= old.energy_check * (1 + 1e-3)
    assert abs(motion.objective_value - motion.energy_check) < abs(old.objective_value - old.energy_check)


@pytest.mark.slow
def test_null_space_form_same_optimum(motion: OptimalMotion, monkeypatch: pytest.MonkeyPatch) -> None:
    """The null-space form (forces ``F_p + n lambda``, no ``J^T F = tau`` constraints) reaches the reference's optimum:
    its resampled energy within 0.5 % of the reference's, its forces on ``J^T F = tau`` at the force columns
    (checked with the numeric model) and within the bounds between the nodes."""
    monkeypatch.setitem(problem.ENERGY_FORM, "null", not problem.ENERGY_FORM["null"])
    other = optimize("1R2T", START, END, **CASE)
    assert other.energy_check is not None and motion.energy_check is not None
    assert other.energy_check == pytest.approx(motion.energy_check, rel=5e-3)
    assert other.max_violation <= 1e-9
    ph, mech = other[0], rc.Mechanism("1R2T")
    N = ph.intervals
    q = np.vstack([ph.q[:-1], ph.q[1:]])
    qd = np.vstack([ph.qd[:-1], ph.qd[1:]])
    st = mech.state(q, qd, np.vstack([ph.qdd, ph.qdd]), base=False).batched()
    residual = np.einsum("kij,ki->kj", np.asarray(st.J), ph.F) - np.asarray(st.tau)
    assert ph.F.shape == (2 * N, 4)
    assert np.max(np.abs(residual)) <= 1e-6 * max(1.0, float(np.max(np.abs(st.tau))))
