"""Optimal motions (rc.optimize): replayed through the model, against the time-optimal law, local optimality of
the effort, the switch configuration, the mechanism limits, errors."""

import dataclasses
import math

import numpy as np
import pytest

import rpm_casadi as rc
from rpm_casadi import ForceSplit, InfeasibleError, InputError, Mechanism, WorkspaceError
from rpm_casadi.description.workspace import LIMIT_NAMES, limit_bounds
from rpm_casadi.model.batch import evaluate
from rpm_casadi.optimal import check_switch, is_switch, optimize
from rpm_casadi.optimal.problem import DEFAULT_LIMITS
from rpm_casadi.trajectories import PAPER_DURATION, PAPER_POSES, SegmentPath, Trajectory, paper_motion

FMIN, FMAX = -5.0, 5.0
START, END = PAPER_POSES["1R2T"]
END2 = PAPER_POSES["2R1T"][1]


def _effort(traj: Trajectory, **kw) -> float:
    """Integral of F^T F [N^2 s] with the exact split, trapezoidal on the samples (independent of the NLP's sum)."""
    F = rc.solve_trajectory(traj.mode, traj, split=rc.ForceSplit("exact", **kw)).F
    return float(np.trapezoid(np.sum(F**2, axis=1), traj.t))


@pytest.fixture(scope="module")
def effort():
    return optimize(START, END, mode="1R2T", objective="effort", duration=PAPER_DURATION, fmin=FMIN, fmax=FMAX,
                    intervals=30)


@pytest.fixture(scope="module")
def fastest():
    return optimize(START, END, mode="1R2T", objective="time", fmin=FMIN, fmax=FMAX, intervals=30)


@pytest.fixture(scope="module")
def reconfiguration():
    return optimize(START, END2, objective="time", fmin=FMIN, fmax=FMAX, intervals=20)


@pytest.mark.parametrize("which", ["effort", "fastest"])
def test_replayed_forces_are_the_optimisers_and_within_the_bounds(which, request):
    m = request.getfixturevalue(which)
    ph = m.phases[0]
    mech = Mechanism("1R2T")
    # At the nodes: the model's tau (not the NLP's graph) is carried by the optimiser's forces, and the exact split
    # of the replayed motion gives those forces (the regularised/effort NLP picks the least-norm split).
    q, qd, qdd = ph.q[:-1], ph.qd[:-1], ph.qdd
    tau = mech.inverse_dynamics(q, qd, qdd)
    J = mech.jacobian(q)
    F_opt = ph.F[: ph.intervals]
    assert np.max(np.abs(np.einsum("nij,ni->nj", J, F_opt) - tau)) < 1e-6 * np.max(np.abs(tau))
    # (with the bounds the optimiser had: those asked for, tightened by m.shrink of their range)
    lo, hi = FMIN + m.shrink * (FMAX - FMIN), FMAX - m.shrink * (FMAX - FMIN)
    F_exact = mech.distribute(q, qd, qdd, split=ForceSplit("exact", fmin=lo, fmax=hi)).F
    assert np.max(np.abs(F_exact - F_opt)) < 1e-3 * FMAX
    # The sampled motion through solve_trajectory: feasible everywhere, between the nodes too.
    traj = m.sample(2000 / m.duration)[0]
    sol = rc.solve_trajectory(traj.mode, traj, split=rc.ForceSplit("exact", fmin=FMIN, fmax=FMAX))
    assert sol.all_feasible
    assert np.all(sol.F >= FMIN - 1e-9) and np.all(sol.F <= FMAX + 1e-9)
    assert m.max_violation <= 1e-9
    # It starts and ends at the poses, at rest.
    np.testing.assert_allclose(traj.q[0], START, atol=1e-9)
    np.testing.assert_allclose(traj.q[-1], END, atol=1e-9)
    assert np.max(np.abs(traj.qd[[0, -1]])) < 1e-9


def test_samples_follow_the_exact_chain(effort):
    """Velocities and accelerations are the derivatives of the sampled poses (central differences, exact for the
    quadratic pieces: samples whose neighbours straddle a node, where qdd jumps, are left out)."""
    traj = effort.sample(2000.0)[0]
    ph = effort.phases[0]
    k = np.floor(traj.t / (ph.duration / ph.intervals)).astype(int)
    same = k[2:] == k[:-2]
    dt = np.diff(traj.t)
    fd = (traj.q[2:] - traj.q[:-2]) / (dt[1:] + dt[:-1])[:, None]
    assert same.sum() > 0.9 * len(same)
    assert np.max(np.abs(fd - traj.qd[1:-1])[same]) < 1e-9
    fdd = (traj.qd[2:] - traj.qd[:-2]) / (dt[1:] + dt[:-1])[:, None]
    assert np.max(np.abs(fdd - traj.qdd[1:-1])[same]) < 1e-6


def test_time_on_the_segment_is_the_time_optimal_law(fastest):
    seg = optimize(START, END, mode="1R2T", objective="time", fmin=FMIN, fmax=FMAX, intervals=40, segment=True)
    topp = rc.time_optimal(SegmentPath(START, END, mode="1R2T"), "1R2T", FMIN, FMAX, grid=1000)
    assert seg.duration == pytest.approx(topp.duration, rel=1e-2)
    # The path stays on the segment.
    q = seg.sample(1000 / seg.duration)[0].q
    d = np.subtract(END, START)
    off = (q - START) - np.outer((q - START) @ d / (d @ d), d)
    assert np.max(np.abs(off)) < 1e-9
    # With the path free the motion is shorter than along the segment, by more than the discretisation error.
    assert fastest.duration < topp.duration * (1 - 5e-3)


def test_effort_is_below_the_quintics(effort):
    quintic = paper_motion("1R2T", PAPER_DURATION).sample(200.0)
    e_opt = _effort(effort.sample(200.0)[0], fmin=FMIN, fmax=FMAX)
    e_quintic = _effort(quintic, fmin=FMIN, fmax=FMAX)
    assert e_opt < 0.9 * e_quintic
    assert effort.objective_value == pytest.approx(e_opt, rel=2e-2)


def test_effort_is_a_local_optimum(effort, rng):
    """Smooth perturbations vanishing (with their rates) at the ends, kept within the pose limits, raise it."""
    base = effort.sample(200.0)[0]
    e0 = _effort(base)
    T = effort.duration
    u = np.pi * (base.t - base.t[0]) / T
    b = np.sin(u) ** 4
    db = 4 * np.sin(u) ** 3 * np.cos(u) * np.pi / T
    ddb = (12 * np.sin(u) ** 2 * np.cos(u) ** 2 - 4 * np.sin(u) ** 4) * (np.pi / T) ** 2
    lims = [DEFAULT_LIMITS[c] for c in ("theta", "x", "z")]
    size = np.array([math.radians(0.5), 1e-3, 1e-3])
    raised = 0
    for _ in range(6):
        c = rng.normal(size=3) * size
        for i, (lo, hi) in enumerate(lims):  # at a limit, perturb only inwards
            if base.q[:, i].max() > hi - 1e-6:
                c[i] = -abs(c[i])
            if base.q[:, i].min() < lo + 1e-6:
                c[i] = abs(c[i])
        pert = Trajectory(mode="1R2T", t=base.t, q=base.q + np.outer(b, c), qd=base.qd + np.outer(db, c),
                          qdd=base.qdd + np.outer(ddb, c))
        raised += _effort(pert) > e0
    assert raised == 6


def test_switch_configuration(reconfiguration):
    m = reconfiguration
    p1, p2 = m.phases
    assert (p1.mode.name, p2.mode.name) == ("1R2T", "2R1T")
    q4a = Mechanism("1R2T").to_q4(p1.q[-1])
    q4b = Mechanism("2R1T").to_q4(p2.q[0])
    np.testing.assert_allclose(q4a, q4b, atol=1e-9)  # the pose is continuous in q4
    np.testing.assert_allclose(q4a, m.switch_pose, atol=1e-9)
    assert is_switch(q4a, tol=1e-9)  # phi = 0 and x = z tan(theta)
    assert abs(q4a[1]) < 1e-12 and q4a[2] == pytest.approx(q4a[3] * math.tan(q4a[0]), abs=1e-9)
    assert np.max(np.abs(p1.qd[-1])) < 1e-9 and np.max(np.abs(p2.qd[0])) < 1e-9  # at rest there
    trajs = m.sample(500.0)
    assert trajs[1].t[0] == pytest.approx(trajs[0].t[-1])  # t runs on over the switch
    assert m.duration == pytest.approx(p1.duration + p2.duration)
    for tr in trajs:
        assert rc.solve_trajectory(tr.mode, tr, split=rc.ForceSplit("exact", fmin=FMIN, fmax=FMAX)).all_feasible


def test_free_switch_beats_the_papers(reconfiguration):
    fixed = optimize(START, END2, objective="time", fmin=FMIN, fmax=FMAX, intervals=20, switch=(0.0, 0.230))
    np.testing.assert_allclose(fixed.switch_pose, [0, 0, 0, 0.23], atol=1e-12)
    np.testing.assert_allclose(fixed.phases[0].q[-1], [0, 0, 0.23], atol=1e-9)
    assert reconfiguration.duration < fixed.duration


def _limit_values(traj: Trajectory, params=None) -> np.ndarray:
    """The limited quantities (K, 11) of every sample, from the model's limits graph (not the NLP's)."""
    mech = Mechanism(traj.mode.name, params)
    return evaluate(mech.functions["limits"], len(traj.q), traj.q)[0]


def test_stays_within_the_mechanism_limits(fastest):
    """Tightened limits of the parameters (d4 and d1's stroke) that the default optimum breaks between its ends
    hold at every output sample of the optimum with them (at a rate not tied to the nodes)."""
    p = dataclasses.replace(rc.DEFAULT_PARAMETERS, d4_range=(-0.15, 0.005), d1_range=(0.314, 0.5))
    lo, hi = limit_bounds(p)
    i4, i1 = LIMIT_NAMES.index("d4"), LIMIT_NAMES.index("d1")
    # Start and end are within them ...
    ends = _limit_values(Trajectory(mode="1R2T", t=np.array([0.0, 1.0]), q=np.array([START, END]),
                                    qd=np.zeros((2, 3)), qdd=np.zeros((2, 3))))
    assert np.all(ends >= lo) and np.all(ends <= hi)
    # ... the optimum without them is not (d4 overshoots the end's d4 = 0 by more than 5 mrad).
    free = _limit_values(fastest.sample(997.0)[0])
    assert free[:, i4].max() > hi[i4] + 1e-3
    m = optimize(START, END, mode="1R2T", objective="time", fmin=FMIN, fmax=FMAX, intervals=30, params=p)
    for rate in (997.0, 5000.0 / m.duration):
        traj = m.sample(rate)[0]
        v = _limit_values(traj, p)
        assert np.all(v >= lo) and np.all(v <= hi), LIMIT_NAMES[int(np.argmax(np.maximum(lo - v, v - hi).max(0)))]
        assert v[:, i4].max() > hi[i4] - 1e-3  # (the limit is what shapes the motion: it is reached)
        # And the motion is still one within the force bounds, through the API with the same parameters.
        split = rc.ForceSplit("exact", fmin=FMIN, fmax=FMAX)
        assert rc.solve_trajectory(traj.mode, traj, params=p, split=split).all_feasible
    assert m.duration > fastest.duration  # a constraint more: no faster
    assert v[:, i1].min() >= lo[i1]


def test_end_poses_outside_the_mechanism_limits():
    p = dataclasses.replace(rc.DEFAULT_PARAMETERS, d4_range=(-0.05, 0.05))  # START has d4 = -0.119 rad
    with pytest.raises(WorkspaceError, match="start pose breaks the mechanism limit d4.*d4_range") as info:
        optimize(START, END, mode="1R2T", fmin=FMIN, fmax=FMAX, params=p)
    assert info.value.limit == "d4" and info.value.limb == 3 and info.value.value < -0.05
    p = dataclasses.replace(rc.DEFAULT_PARAMETERS, z_min=0.24)  # END has z = 230 mm
    with pytest.raises(WorkspaceError, match="end pose breaks the mechanism limit z") as info:
        optimize(START, END, mode="1R2T", fmin=FMIN, fmax=FMAX, params=p)
    assert info.value.limit == "z"
    # The fixed switch configuration too.
    p = dataclasses.replace(rc.DEFAULT_PARAMETERS, d2_range=(0.0, 0.3))
    with pytest.raises(WorkspaceError, match="switch pose breaks the mechanism limit d2"):
        optimize((0.0, 0.0, 0.28), (0.0, 0.0, 0.28), fmin=FMIN, fmax=FMAX, switch=(0.0, 0.23), params=p)


def test_check_switch():
    assert check_switch({"theta": 0.1, "z": 0.2}) == (0.1, 0.2)
    assert check_switch((0.1, 0.0, 0.2 * math.tan(0.1), 0.2)) == pytest.approx((0.1, 0.2))
    with pytest.raises(InputError, match="not a switch configuration"):
        check_switch({"theta": 0.1, "x": 0.0, "z": 0.2})
    with pytest.raises(InputError, match="not a switch configuration"):
        check_switch((0.0, 0.1, 0.0, 0.2))


@pytest.mark.parametrize("kw, match", [
    ({"objective": "fastest"}, "unknown objective"),
    ({"objective": "effort"}, "needs a duration"),
    ({"objective": "time", "duration": 1.0}, "do not give a duration"),
    ({"fmin": 5.0, "fmax": -5.0}, "greater than fmax"),
    ({"fmin": None, "fmax": None}, "needs finite fmin and fmax"),
    ({"margin": -1.0}, "margin"),
    ({"intervals": 1}, "intervals"),
    ({"switch": (0.0, 0.23)}, "reconfiguration"),
])
def test_bad_input(kw, match):
    args = {"mode": "1R2T", "objective": "time", "fmin": FMIN, "fmax": FMAX, **kw}
    with pytest.raises(InputError, match=match):
        optimize(START, END, **args)


def test_unreachable_and_infeasible():
    with pytest.raises(WorkspaceError, match="start pose is unreachable.*limb"):
        optimize((0.0, 0.0, 0.5), END, mode="1R2T", fmin=FMIN, fmax=FMAX)
    with pytest.raises(WorkspaceError, match="margin"):
        optimize(START, END, mode="1R2T", fmin=FMIN, fmax=FMAX, margin=0.3)
    with pytest.raises(InputError, match="outside the pose limits"):
        optimize(START, (0.0, 0.0, 0.12), mode="1R2T", fmin=FMIN, fmax=FMAX)
    with pytest.raises(InfeasibleError, match="static load"):
        optimize(START, END, mode="1R2T", fmin=-0.5, fmax=0.5)
    # Feasible at rest, but 20 ms is too short for the bounds (the time objective finds about 90 ms).
    with pytest.raises(InfeasibleError, match="Infeasible_Problem_Detected"):
        optimize(START, END, mode="1R2T", objective="effort", duration=0.02, fmin=FMIN, fmax=FMAX, intervals=10)


def test_not_converging_is_a_convergence_error():
    with pytest.raises(rc.ConvergenceError, match="Maximum_Iterations_Exceeded after 3 iterations") as info:
        optimize(START, END, mode="1R2T", fmin=FMIN, fmax=FMAX, intervals=10, ipopt_options={"max_iter": 3})
    assert info.value.iterations == 3 and isinstance(info.value, rc.SolverError)


def test_effort_without_force_bounds():
    """Unbounded actuators: the least-effort motion exists (the static check must not demand finite bounds),
    and its forces still balance the model's generalised forces."""
    q0, q1 = PAPER_POSES["1R2T"]
    m = optimize(q0, q1, mode="1R2T", objective="effort", duration=1.0, intervals=10)
    traj = m.sample(200.0)[0]
    mech = Mechanism("1R2T")
    st = mech.state(traj.q, traj.qd, traj.qdd)
    F = rc.distribute_state(st, split="pinv").F
    assert np.allclose(np.einsum("nij,ni->nj", st.J, F), st.tau, atol=1e-9)
    assert m.duration == pytest.approx(1.0)
