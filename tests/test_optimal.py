"""Optimal motions (rc.optimize, rc.OptimalProblem): replayed through the model, against the time-optimal law, local
optimality of the effort, the switch configuration, the mechanism limits, an open problem with a user's constraint and
cost, the motion protocol, progress, errors."""

import contextlib
import dataclasses
import inspect
import math

import casadi as ca
import numpy as np
import pytest

import rpm_casadi as rc
from rpm_casadi import ForceSplit, InfeasibleError, InputError, Mechanism, WorkspaceError
from rpm_casadi.description.workspace import LIMIT_NAMES, limit_bounds
from rpm_casadi.model.batch import evaluate
from rpm_casadi.optimal import IpoptOptions, OptimalProblem, Refinement, check_switch, is_switch, optimize
from rpm_casadi.optimal.problem import DEFAULT_LIMITS
from rpm_casadi.trajectories import (
    PAPER_DURATION,
    PAPER_POSES,
    MotionLike,
    Scenario,
    SegmentPath,
    Trajectory,
    paper_motion,
)

FMIN, FMAX = -5.0, 5.0
SPLIT = rc.ForceSplit("exact", fmin=FMIN, fmax=FMAX)
START, END = PAPER_POSES["1R2T"]
END2 = PAPER_POSES["2R1T"][1]


def _exact(traj: Trajectory, bounded: bool = True, params=None):
    """The model's bounded exact split of a sampled motion (independent of the NLP)."""
    kw = {"fmin": FMIN, "fmax": FMAX} if bounded else {}
    return rc.solve_trajectory(traj.mode, traj, params=params, split=rc.ForceSplit("exact", **kw))


def _effort(traj: Trajectory, bounded: bool = False) -> float:
    """Integral of F^T F [N^2 s] with the exact split, trapezoidal on the samples (independent of the NLP's sum)."""
    F = _exact(traj, bounded).F
    return float(np.trapezoid(np.sum(F**2, axis=1), traj.t))


@pytest.fixture(scope="module")
def effort():
    return optimize("1R2T", START, END, objective="effort", duration=PAPER_DURATION, split=SPLIT, intervals=30)


@pytest.fixture(scope="module")
def fastest():
    return optimize("1R2T", START, END, objective="time", split=SPLIT, intervals=30)


@pytest.fixture(scope="module")
def reconfiguration():
    # (10 intervals per phase: its tests check the switch's continuity, rest and bounds, which hold on any grid,
    # and a duration 40 % shorter than the paper's switch gives, far more than the 1 % between 10 and 20 intervals)
    return optimize(None, START, END2, objective="time", split=SPLIT, intervals=10)


@pytest.mark.parametrize("which", ["effort", pytest.param("fastest", marks=pytest.mark.slow)])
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
    sol = _exact(traj)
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


@pytest.mark.slow
def test_time_on_the_segment_is_the_time_optimal_law(fastest):
    # (25 intervals: 0.3 % above the law's duration on 1000 points, well within the 1 % checked)
    seg = optimize("1R2T", START, END, objective="time", split=SPLIT, intervals=25, segment=True)
    topp = rc.time_optimal(SegmentPath(START, END, mode="1R2T"), "1R2T", split=SPLIT, grid=1000)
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
    e_opt = _effort(effort.sample(200.0)[0], bounded=True)
    e_quintic = _effort(quintic, bounded=True)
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


@pytest.mark.slow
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
        assert _exact(tr).all_feasible


@pytest.mark.slow
def test_free_switch_beats_the_papers(reconfiguration):
    # (6 intervals per phase: through the paper's switch the motion takes about 0.21 s, 40 % longer than the free
    # one's 0.148 s, far more than the 1 % between 6 and 10 intervals, or between 10 and 20)
    fixed = optimize(None, START, END2, objective="time", split=SPLIT, intervals=6, switch=(0.0, 0.230))
    np.testing.assert_allclose(fixed.switch_pose, [0, 0, 0, 0.23], atol=1e-12)
    np.testing.assert_allclose(fixed.phases[0].q[-1], [0, 0, 0.23], atol=1e-9)
    assert reconfiguration.duration < fixed.duration


def _limit_values(traj: Trajectory, params=None) -> np.ndarray:
    """The limited quantities (K, 11) of every sample, from the model's limits graph (not the NLP's)."""
    mech = Mechanism(traj.mode.name, params)
    return evaluate(mech.functions["limits"], len(traj.q), traj.q)[0]


@pytest.mark.slow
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
    m = optimize("1R2T", START, END, objective="time", split=SPLIT, intervals=30, params=p)
    for rate in (997.0, 5000.0 / m.duration):
        traj = m.sample(rate)[0]
        v = _limit_values(traj, p)
        assert np.all(v >= lo) and np.all(v <= hi), LIMIT_NAMES[int(np.argmax(np.maximum(lo - v, v - hi).max(0)))]
        assert v[:, i4].max() > hi[i4] - 1e-3  # (the limit is what shapes the motion: it is reached)
        # And the motion is still one within the force bounds, through the API with the same parameters.
        assert _exact(traj, params=p).all_feasible
    assert m.duration > fastest.duration  # a constraint more: no faster
    assert v[:, i1].min() >= lo[i1]


def test_end_poses_outside_the_mechanism_limits():
    p = dataclasses.replace(rc.DEFAULT_PARAMETERS, d4_range=(-0.05, 0.05))  # START has d4 = -0.119 rad
    with pytest.raises(WorkspaceError, match="start pose breaks the mechanism limit d4.*d4_range") as info:
        optimize("1R2T", START, END, split=SPLIT, params=p)
    assert info.value.limit == "d4" and info.value.limb == 3 and info.value.value < -0.05
    p = dataclasses.replace(rc.DEFAULT_PARAMETERS, z_min=0.24)  # END has z = 230 mm
    with pytest.raises(WorkspaceError, match="end pose breaks the mechanism limit z") as info:
        optimize("1R2T", START, END, split=SPLIT, params=p)
    assert info.value.limit == "z"
    # The fixed switch configuration too.
    p = dataclasses.replace(rc.DEFAULT_PARAMETERS, d2_range=(0.0, 0.3))
    with pytest.raises(WorkspaceError, match="switch pose breaks the mechanism limit d2"):
        optimize(None, (0.0, 0.0, 0.28), (0.0, 0.0, 0.28), split=SPLIT, switch=(0.0, 0.23), params=p)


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
    ({"split": "exact"}, "needs finite fmin and fmax"),
    ({"margin": -1.0}, "margin"),
    ({"intervals": 1}, "intervals"),
    ({"switch": (0.0, 0.23)}, "reconfiguration"),
    ({"params": dataclasses.replace(rc.DEFAULT_PARAMETERS, g=9.8), "mech": Mechanism("1R2T")}, "its own parameters"),
    ({"mech": "4DOF"}, "1R2T or 2R1T"),
    ({"ipopt": {"max_iter": 3}}, "IpoptOptions"),
    ({"coarse": 1}, "coarse"), ({"coarse": 100}, "coarse"), ({"coarse": True}, "coarse"),
])
def test_bad_input(kw, match):
    args = {"mech": "1R2T", "objective": "time", "split": SPLIT, **kw}
    mech = args.pop("mech")
    with pytest.raises(InputError, match=match):
        optimize(mech, START, END, **args)


@pytest.mark.parametrize("kw, match", [
    ({"tol": 0.0}, "tol"), ({"max_iter": 0}, "max_iter"), ({"max_iter": 2.5}, "max_iter"),
    ({"print_level": 13}, "print_level"), ({"mu_strategy": "fast"}, "mu_strategy"), ({"extra": {1: 2}}, "extra"),
    ({"mu_init": 0.0}, "mu_init"), ({"mu_init": math.inf}, "mu_init"),
])
def test_bad_ipopt_options(kw, match):
    with pytest.raises(InputError, match=match):
        IpoptOptions(**kw)


@pytest.mark.parametrize("kw, match", [
    ({"max_solves": 0}, "max_solves"), ({"points": 0}, "points"), ({"tolerance": -1.0}, "tolerance"),
    ({"tolerance": math.nan}, "tolerance"), ({"start_shrink": -1e-9}, "start_shrink"),
    ({"start_shrink": 0.5}, "start_shrink"),
])
def test_bad_refinement(kw, match):
    with pytest.raises(InputError, match=match):
        Refinement(**kw)


@pytest.mark.slow
def test_coarse_start():
    """The coarse start (the same problem on 4 intervals first): the result of the 16 intervals is still the
    verified one (within the bounds between the nodes, through the model's own split), and it is an optimum as good
    as the one from the quintic's guess (the least effort, recomputed from samples, to 1 %)."""
    kw = {"objective": "effort", "duration": 1.0, "split": SPLIT, "intervals": 16}
    m = optimize("2R1T", *PAPER_POSES["2R1T"], coarse=4, **kw)
    assert m.timings["coarse"] > 0 and m.max_violation <= 1e-9 and m.shrink >= 1e-8
    traj = m.sample(400.0)[0]
    assert _exact(traj).all_feasible
    cold = optimize("2R1T", *PAPER_POSES["2R1T"], coarse=0, **kw)
    assert cold.timings["coarse"] == 0
    assert _effort(traj, bounded=True) <= _effort(cold.sample(400.0)[0], bounded=True) * 1.01


def test_weights_need_a_split_that_uses_them():
    with pytest.raises(InputError, match="does not use weights"):
        optimize("1R2T", START, END, split=rc.ForceSplit("zero-reaction", weights=[1, 2, 3, 4], fmin=-5, fmax=5))


def test_identical_poses_are_refused():
    """Issue 18 item 7: the same start and end pose is no motion (it gave a 1 ms 'motion'), as in SegmentPath."""
    with pytest.raises(InputError, match="same pose"):
        optimize("1R2T", START, START, split=SPLIT, intervals=10)
    with pytest.raises(InputError, match="same pose"):
        OptimalProblem("2R1T", END2, list(END2), objective="effort", duration=1.0, intervals=10)
    # A reconfiguration whose fixed switch is its start (or end): one phase would not move.
    with pytest.raises(InputError, match="start pose is the fixed switch configuration.*2R1T"):
        optimize(None, (0.0, 0.0, 0.23), END2, split=SPLIT, switch=(0.0, 0.23), intervals=10)
    with pytest.raises(InputError, match="end pose is the fixed switch configuration.*1R2T"):
        optimize(None, START, (0.0, 0.0, 0.23), split=SPLIT, switch=(0.0, 0.23), intervals=10)


def test_signature_keywords_only():
    """At most three positional parameters (mechanism, start, end); every option keyword-only."""
    for f in (optimize, OptimalProblem):
        params = list(inspect.signature(f).parameters.values())
        positional = [p.name for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
        assert positional == ["mech", "start", "end"]
    with pytest.raises(TypeError):
        optimize(START, END, "1R2T", "effort", 1.0, -5, 5)  # the old positional form


def test_unreachable_and_infeasible():
    with pytest.raises(WorkspaceError, match="start pose is unreachable.*limb"):
        optimize("1R2T", (0.0, 0.0, 0.5), END, split=SPLIT)
    with pytest.raises(WorkspaceError, match="margin"):
        optimize("1R2T", START, END, split=SPLIT, margin=0.3)
    with pytest.raises(InputError, match="outside the pose limits"):
        optimize("1R2T", START, (0.0, 0.0, 0.12), split=SPLIT)
    with pytest.raises(InfeasibleError, match="static load"):
        optimize("1R2T", START, END, split=rc.ForceSplit("exact", fmin=-0.5, fmax=0.5))


@pytest.mark.slow
def test_too_short_is_infeasible():
    # Feasible at rest, but 20 ms is too short for the bounds (the time objective finds about 90 ms) on any grid:
    # on 4 intervals IPOPT proves it in a quarter of the time it takes on 10.
    with pytest.raises(InfeasibleError, match="Infeasible_Problem_Detected"):
        optimize("1R2T", START, END, objective="effort", duration=0.02, split=SPLIT, intervals=4)


def test_not_converging_is_a_convergence_error():
    with pytest.raises(rc.ConvergenceError, match="Maximum_Iterations_Exceeded after 3 iterations") as info:
        optimize("1R2T", START, END, split=SPLIT, intervals=10, ipopt=IpoptOptions(max_iter=3))
    assert info.value.iterations == 3 and isinstance(info.value, rc.SolverError)


def test_effort_without_force_bounds():
    """Unbounded actuators: the least-effort motion exists (the static check must not demand finite bounds),
    and its forces still balance the model's generalised forces."""
    q0, q1 = PAPER_POSES["1R2T"]
    m = optimize(Mechanism("1R2T"), q0, q1, objective="effort", duration=1.0, intervals=10)
    traj = m.sample(200.0)[0]
    mech = Mechanism("1R2T")
    st = mech.state(traj.q, traj.qd, traj.qdd)
    F = rc.distribute_state(st, split="pinv").F
    assert np.allclose(np.einsum("nij,ni->nj", st.J, F), st.tau, atol=1e-9)
    assert m.duration == pytest.approx(1.0)


# -- the open problem -------------------------------------------------------------------------------------------------
ZMAX = 0.26  # [m]: the least-effort motion over 5 s climbs to z = 300 mm (the pose limit); this keeps it lower
THETA_COST = 20.0  # weight of the added cost THETA_COST * integral theta^2 dt [N^2 s / rad^2 s]


def _capped(points: int | None, cost: bool) -> rc.OptimalMotion:
    prob = OptimalProblem("1R2T", START, END, objective="effort", duration=PAPER_DURATION, split=SPLIT, intervals=20)
    ph = prob.phases[0]
    assert ph.q.shape == (3, 21) and ph.qd.shape == (3, 21) and ph.qdd.shape == (3, 20) and ph.F.shape == (4, 40)
    prob.subject_to(ph.q[2, :] <= ZMAX)  # at every node
    if points is not None:  # and at `points` + 1 instants of every interval
        prob.subject_to(ph.between(points)[0][2, :] <= ZMAX)
    if cost:
        prob.add_cost(THETA_COST * ph.h * ca.sumsqr(ph.q[0, :]))
    return prob.solve()


@pytest.fixture(scope="module")
def capped():
    return {"nodes": _capped(None, False), "between": _capped(4, False), "cost": _capped(4, True)}


def test_open_problem_constraint_holds_between_the_nodes(capped, effort):
    """A user's constraint z <= 260 mm: the unconstrained optimum breaks it; with it at the nodes only, the motion
    between the nodes still does (by more than IPOPT's tolerance); at 5 points per interval too, every output sample
    at 5 kHz honours it. The motions are still within the force bounds, between the nodes too."""
    z_nodes = capped["nodes"].sample(5000.0)[0].q[:, 2]
    assert z_nodes.max() > ZMAX + 1e-6
    assert np.max(capped["nodes"].phases[0].q[:, 2]) <= ZMAX + 1e-8
    for name in ("between", "cost"):
        traj = capped[name].sample(5000.0)[0]
        assert traj.q[:, 2].max() <= ZMAX + 1e-7, name
        assert traj.q[:, 2].max() > ZMAX - 1e-4, name  # (active: it shapes the motion)
        assert _exact(traj).all_feasible
    # (without it, the least effort climbs above ZMAX)
    assert effort.sample(1000.0)[0].q[:, 2].max() > ZMAX + 0.02


def test_open_problem_cost_is_honoured(capped):
    """The added cost trades effort for less tilt: recomputed from 5 kHz samples with the model's split (not the
    NLP's sums), the tilt integral falls, the effort rises, and the sum of both is lower than without the cost."""
    base, tilted = capped["between"], capped["cost"]
    tr0, tr1 = base.sample(5000.0)[0], tilted.sample(5000.0)[0]
    th0, th1 = (float(np.trapezoid(tr.q[:, 0] ** 2, tr.t)) for tr in (tr0, tr1))
    e0, e1 = _effort(tr0, bounded=True), _effort(tr1, bounded=True)
    assert th1 < 0.7 * th0
    assert e1 >= e0 * (1 - 1e-3)
    assert e1 + THETA_COST * th1 < e0 + THETA_COST * th0
    # The result reports the objective and the added cost apart, each as the NLP sums it.
    ph = tilted.phases[0]
    h = ph.duration / ph.intervals
    assert tilted.added_cost == pytest.approx(THETA_COST * h * np.sum(ph.q[:, 0] ** 2), rel=1e-9)
    assert base.added_cost == 0.0
    assert tilted.objective_value == pytest.approx(e1, rel=2e-2)


@pytest.fixture(scope="module")
def two_phases():
    """A reconfiguration through the paper's switch, least effort, with a user's constraint tying the phases:
    the 2R1T phase ends where the 1R2T phase's theta at its middle node is, mirrored (a constraint across phases)."""
    prob = OptimalProblem(None, START, END2, objective="effort", duration=1.0, split=SPLIT, intervals=8,
                          switch=(0.0, 0.23))
    assert [ph.mode for ph in prob.phases] == ["1R2T", "2R1T"]
    p1, p2 = prob.phases
    assert float(ca.evalf(p2.t0)) == pytest.approx(1.0)  # (fixed durations: t0 is a number)
    prob.subject_to(p2.q[2, 4] >= p1.q[2, 4] + 0.01)
    with pytest.raises(InputError, match="scalar"):
        prob.add_cost(p1.q)
    return prob.solve()


def test_open_problem_across_phases(two_phases):
    p1, p2 = two_phases.phases
    assert p2.q[4, 2] >= p1.q[4, 2] + 0.01 - 1e-8
    assert p2.t0 == pytest.approx(p1.t_end) and p1.t_end == pytest.approx(1.0)
    np.testing.assert_allclose(two_phases.switch_pose, [0, 0, 0, 0.23], atol=1e-12)


def test_result_is_a_scenario_of_motions(two_phases, effort):
    """The motion protocol: an OptimalMotion is a Scenario; each phase is a MotionLike; sample gives a list."""
    reconfiguration = two_phases
    for m in (reconfiguration, effort):
        assert isinstance(m, Scenario) and len(m) == len(m.phases)
        for ph in m:
            assert isinstance(ph, MotionLike)
            traj = ph.sample(200.0)
            assert isinstance(traj, Trajectory) and traj.t[0] == pytest.approx(ph.t0)
            assert traj.t[-1] == pytest.approx(ph.t_end)
        trajs = m.sample(200.0)
        assert isinstance(trajs, list) and [t.mode.name for t in trajs] == m.modes
        assert m.duration == pytest.approx(sum(ph.duration for ph in m.phases))
    # evaluate over the whole scenario: the phase that holds the times (the start of the 2R1T phase is its)
    p1, p2 = reconfiguration.phases
    q, qd, _ = reconfiguration.evaluate([p2.t0, p2.t_end])
    np.testing.assert_allclose(q[1], END2, atol=1e-9)
    np.testing.assert_allclose(q[0], p2.q[0], atol=1e-12)


def test_progress_counts_ipopt_iterations(monkeypatch):
    """progress=True advances a bar once per IPOPT iteration, over all solves; without it no bar is asked for."""
    import rpm_casadi.optimal.solve as solve_module

    counts: list[float] = []

    class Bar:
        def update(self, n: float = 1) -> None:
            counts.append(n)

        def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
            pass

    @contextlib.contextmanager
    def fake_bar(total, *, desc, progress=False, unit="it"):
        assert desc == "optimize"
        yield Bar()

    monkeypatch.setattr(solve_module, "progress_bar", fake_bar)
    monkeypatch.setattr(solve_module, "shows_progress", lambda progress: progress)
    m = optimize("1R2T", START, END, objective="effort", duration=1.0, split=SPLIT, intervals=10, progress=True)
    assert sum(counts) == m.iterations > 0
    counts.clear()
    optimize("1R2T", START, END, objective="effort", duration=1.0, split=SPLIT, intervals=10)
    assert counts == []


def test_progress_is_silent_off_a_terminal(capsys):
    optimize("1R2T", START, END, objective="effort", duration=1.0, split=SPLIT, intervals=10, progress=True)
    out, err = capsys.readouterr()
    assert out == "" and err == ""
