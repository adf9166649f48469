"""rc.retime: the fastest continuation of a time-optimal motion from a new path position and speed."""

import numpy as np
import pytest

import rpm_casadi as rc
from rpm_casadi import ForceSplit, InputError, Mechanism, MotionLike
from rpm_casadi.topp import ActuatorAcceleration, ActuatorSpeed, EndSpeedError, RetimedMotion, actuator_accelerations
from rpm_casadi.trajectories import SplinePath

PATH = SplinePath([[0.17, -0.03, 0.25], [0.10, -0.01, 0.245], [0.0, 0.0, 0.23]], mode="1R2T")
SPLIT = ForceSplit("exact", fmin=-3.0, fmax=3.0)
GRID = 100
AMAX, VMAX = 6.0, 0.4


@pytest.fixture(scope="module")
def mech():
    return Mechanism("1R2T")


@pytest.fixture(scope="module")
def plan(mech):
    """Ends moving, with an acceleration bound (rows with u) and a speed bound (rows on x alone)."""
    return rc.time_optimal(PATH, mech, split=SPLIT, grid=GRID, sd_end=1.0,
                           constraints=[ActuatorAcceleration(AMAX), ActuatorSpeed(VMAX)])


def on_plan(plan, s):
    """The plan's time, sdot at path position s, from its gridpoint data (x linear in s on an interval)."""
    g, x = plan.gridpoints, plan.x
    k = min(int(np.searchsorted(g, s, side="right")) - 1, len(g) - 2)
    xs = x[k] + (x[k + 1] - x[k]) * (s - g[k]) / (g[k + 1] - g[k])
    t = plan.times[k] + 2 * (s - g[k]) / (np.sqrt(x[k]) + np.sqrt(xs))
    return plan.t0 + t, float(np.sqrt(xs)), k


def within_bounds(mech, traj, tol=1e-9):
    d = mech.distribute(traj.q, traj.qd, traj.qdd, split=SPLIT)
    acc = actuator_accelerations(mech, traj.q, qd=traj.qd, qdd=traj.qdd)
    speed = np.einsum("nij,nj->ni", mech.state(traj.q, traj.qd, traj.qdd, base=False).J, traj.qd)
    return (bool(d.all_feasible) and np.abs(d.F).max() <= 3.0 * (1 + tol) and np.abs(acc).max() <= AMAX * (1 + tol)
            and np.abs(speed).max() <= VMAX * (1 + tol))


def test_the_plan_uses_both_constraints(mech, plan):
    assert plan.active(plan.constraints[0]).any() and plan.active(plan.constraints[1]).any()


def test_from_a_gridpoint_on_the_plan_the_remainder_is_reproduced(plan):
    for k in (0, 17, 60, GRID - 2):
        t_k = plan.t0 + plan.times[k]
        r = rc.retime(plan, t_k, s=plan.gridpoints[k], sd=plan.sdot_grid[k])
        # The same stages and controllable sets and the same forward pass from the same x: identical.
        assert np.array_equal(r.gridpoints, plan.gridpoints[k:])
        assert np.allclose(r.x, plan.x[k:], rtol=1e-12, atol=0)
        assert np.allclose(r.times, plan.times[k:] - plan.times[k], rtol=0, atol=1e-12 * plan.duration)
        assert r.t0 == t_k and r.t_end == pytest.approx(plan.t_end, rel=1e-12)


def test_from_between_gridpoints_on_the_plan_it_is_never_slower_and_close(plan, rng):
    """The plan's own remainder is a feasible continuation (its rows hold at s up to the verification's
    1e-9), and the forward pass gives the fastest, pointwise largest profile: never slower. It differs
    from the plan only in the first stage's start rows (at s, not at the gridpoint before): at most a
    first-order grid effect of one stage, bounded here by 0.1 / K of the remainder; the duration's
    own discretisation error over all K stages is about that (docs/time_optimal.md, grid convergence)."""
    for s in rng.uniform(0.0, 0.99, 8):
        t_s, sd, k = on_plan(plan, s)
        r = rc.retime(plan, t_s, s=float(s), sd=sd)
        rest = plan.t_end - t_s
        assert r.duration <= rest * (1 + 1e-9)
        assert r.duration >= rest * (1 - 0.1 / GRID)
        assert np.all(r.x[1:] >= plan.x[k + 1:] * (1 - 1e-9))
        q, qd, _ = r.evaluate(t_s)
        assert np.allclose(q[0], PATH.q(s), atol=1e-15) and np.allclose(qd[0], PATH.dq(s) * sd, rtol=1e-12)


@pytest.mark.parametrize("factor", [0.0, 0.3, 0.8])
def test_after_a_disturbance_it_is_feasible_at_20_khz_and_ends_at_the_end_speed(mech, plan, factor):
    s = 0.43
    t_s, sd, _ = on_plan(plan, s)
    r = rc.retime(plan, t_s + 0.01, s=s, sd=factor * sd)
    assert isinstance(r, RetimedMotion) and isinstance(r, MotionLike)
    assert r.t0 == t_s + 0.01 and r.s(r.t0) == pytest.approx(s) and r.s(r.t_end) == pytest.approx(1.0)
    assert r.sdot(r.t0) == pytest.approx(factor * sd) and r.sd_end == pytest.approx(1.0, rel=1e-12)
    assert r.duration > plan.t_end - t_s  # slower now than the plan there: it takes longer
    traj = r.sample(20000.0)
    assert within_bounds(mech, traj)
    assert np.allclose(traj.qd[-1], PATH.dq(1.0) * 1.0, rtol=1e-9)
    dt = traj.t[-1] - traj.t[-2]
    fd = (3 * traj.q[-1] - 4 * traj.q[-2] + traj.q[-3]) / (2 * dt)
    assert np.abs(fd - traj.qd[-1]).max() < 1e-4 * np.abs(traj.qd[-1]).max()
    # Re-timing the continuation continues the plan.
    again = rc.retime(r, t_s + 0.02, s=0.7, sd=3.0)
    direct = rc.retime(plan, t_s + 0.02, s=0.7, sd=3.0)
    assert np.array_equal(again.x, direct.x) and again.parent is plan
    # It is split as the plan is: its mechanism and split give the forces within the bounds.
    assert r.mechanism is plan.mechanism and r.split == plan.split and r.planned_split == plan.planned_split
    F = r.mechanism.distribute(traj.q, traj.qd, traj.qdd, split=r.split).F
    assert np.all(F >= r.split.lower - 1e-9) and np.all(F <= r.split.upper + 1e-9)


def test_too_fast_raises_with_the_largest_feasible_speed(mech, plan):
    for s in (0.43, plan.gridpoints[70]):
        t_s, sd, _ = on_plan(plan, s)
        with pytest.raises(EndSpeedError) as exc:
            rc.retime(plan, t_s, s=float(s), sd=3 * sd)
        e = exc.value
        assert e.end == "start" and e.s == pytest.approx(s) and sd * (1 - 1e-6) <= e.largest < 3 * sd
        assert "slow down" in str(e) and e.excess == pytest.approx(3 * sd - e.largest)
        ok = rc.retime(plan, t_s, s=float(s), sd=e.largest * (1 - 1e-12))
        assert ok.sd_end == pytest.approx(1.0) and within_bounds(mech, ok.sample(20000.0))
        with pytest.raises(EndSpeedError):
            rc.retime(plan, t_s, s=float(s), sd=e.largest * (1 + 1e-6))


def test_bad_input(plan):
    quintic = rc.QuinticMotion("1R2T", PATH.start, PATH.end, duration=1.0)
    nan, inf = float("nan"), float("inf")
    cases = [(quintic, 0.0, 0.5, 1.0, "TimeOptimalMotion"), (plan, nan, 0.5, 1.0, "t_now"),
             (plan, 0.0, 1.0, 1.0, "s must"), (plan, 0.0, -0.1, 1.0, "s must"), (plan, 0.0, nan, 1.0, "s must"),
             (plan, 0.0, 0.5, -1.0, "sd"), (plan, 0.0, 0.5, inf, "sd")]
    for motion, t, s, sd, what in cases:
        with pytest.raises(InputError, match=what):
            rc.retime(motion, t, s=s, sd=sd)


def test_one_point_dynamics_and_force_rows_equal_the_generic_ones(mech, plan, rng, monkeypatch):
    """point_dynamics (the one-sample model calls) and point_force_rows (no batch code) against path_dynamics and
    ForceConstraint.rows (the batched model and zonotope code) at random path positions."""
    from rpm_casadi.topp.dynamics import PathDynamics, path_dynamics, point_dynamics
    from rpm_casadi.topp.retime import point_force_rows

    force = plan.retime_data.force
    fields = ("A", "alpha", "beta", "centre", "half_width", "static")
    for s in rng.uniform(0.0, 1.0, 12):
        fast, ref = point_dynamics(PATH, mech, s), path_dynamics(PATH, mech, np.array([s]))
        for name in ("s", "q", "dq", "ddq", "a", "b", "c", "J"):
            v, w = getattr(fast, name), getattr(ref, name)
            assert v.shape == w.shape
            np.testing.assert_allclose(v, w, rtol=1e-12, atol=1e-12 * np.abs(w).max())
        rows, gen = point_force_rows(force, fast), force.rows(ref)
        for name in fields:
            v, w = getattr(rows, name), getattr(gen, name)
            assert v.shape == w.shape == ((1, 12, 3) if name == "A" else (1, 12))
            np.testing.assert_allclose(v, w, rtol=1e-12, atol=1e-12 * np.abs(w).max())
    # Without the one-sample path the generic one decides (the same result).
    monkeypatch.setattr(mech, "_fast", None)
    s = 0.37
    assert np.array_equal(point_dynamics(PATH, mech, s).a, path_dynamics(PATH, mech, np.array([s])).a)
    monkeypatch.undo()
    # A degenerate zonotope (two parallel actuator rows) takes the generic rows.
    d = point_dynamics(PATH, mech, s)
    J = d.J.copy()
    J[0, 1] = 2.0 * J[0, 0]
    flat = PathDynamics(s=d.s, q=d.q, dq=d.dq, ddq=d.ddq, a=d.a, b=d.b, c=d.c, J=J, eval_time=0.0)
    rows, gen = point_force_rows(force, flat), force.rows(flat)
    for name in fields:
        np.testing.assert_array_equal(getattr(rows, name), getattr(gen, name))
