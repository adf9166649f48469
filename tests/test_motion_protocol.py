"""The one motion protocol (MotionLike) and Scenario."""

import numpy as np
import pytest

import rpm_casadi as rc
from rpm_casadi.trajectories import PAPER_POSES


def test_quintic_and_motion_satisfy_the_protocol():
    quintic = rc.paper_motion("1R2T", 0.5)
    path = rc.SegmentPath([0.0, 0.0, 0.24], [0.1, 0.01, 0.25], mode="1R2T")
    motion = rc.Motion(path, rc.QuinticLaw(0.5))
    for m in (quintic, motion):
        assert isinstance(m, rc.MotionLike)
        assert m.mode is not None and m.mode.name == "1R2T"
        traj = m.sample(100.0)
        assert isinstance(traj, rc.Trajectory) and traj.t[0] == m.t0 and traj.t[-1] == pytest.approx(m.t_end)


def test_paper_scenario_is_a_scenario_of_phases():
    s = rc.paper_scenario(0.5)
    assert isinstance(s, rc.Scenario) and len(s) == 2 and s.modes == ["1R2T", "2R1T"]
    assert s.duration == pytest.approx(1.0) and s.t0 == 0.0
    trajs = s.sample(100.0)
    assert [t.mode.name for t in trajs] == ["1R2T", "2R1T"]
    # the phase of a time: the later phase at the shared instant
    assert s.phase_at(0.25) == 0 and s.phase_at(0.5) == 1 and s.phase_at(1.0) == 1
    q, _, _ = s.evaluate([0.6, 0.7])
    q_ref, _, _ = s[1].evaluate([0.6, 0.7])
    np.testing.assert_array_equal(q, q_ref)


def test_scenario_refuses_bad_phases():
    with pytest.raises(rc.InputError, match="at least one"):
        rc.Scenario([])
    with pytest.raises(rc.InputError, match="not a motion"):
        rc.Scenario([object()])  # type: ignore[list-item]
    a, b = rc.paper_motion("1R2T", 0.5), rc.paper_motion("2R1T", 0.5, 0.7)
    with pytest.raises(rc.InputError, match="follow each other"):
        rc.Scenario([a, b])
    s = rc.paper_scenario(0.5)
    with pytest.raises(rc.InputError, match="span phases"):
        s.evaluate([0.2, 0.8])
    with pytest.raises(rc.InputError, match="outside"):
        s.phase_at(1.5)


def test_quintic_motion_options_are_keyword_only():
    a, b = (0.0, 0.0, 0.24), (0.1, 0.01, 0.25)
    with pytest.raises(TypeError):
        rc.QuinticMotion("1R2T", a, b, 1.0)  # type: ignore[misc]
    m = rc.QuinticMotion("1R2T", a, b, duration=1.0, t0=2.0)
    assert isinstance(m, rc.MotionLike) and m.t_end == 3.0
    q, qd, qdd = m.evaluate([2.0, 2.5, 3.0])
    np.testing.assert_allclose(q[[0, 2]], [a, b])
    np.testing.assert_allclose(q[1], np.add(a, b) / 2)  # the quintic is symmetric: half way at half time
    np.testing.assert_allclose(qd[[0, 2]], 0, atol=1e-15)


def test_time_optimal_motions_satisfy_the_protocol_and_make_a_scenario():
    split = rc.ForceSplit("exact", fmin=-3, fmax=3)
    first = rc.time_optimal(rc.SegmentPath(*PAPER_POSES["1R2T"], mode="1R2T"), "1R2T", split=split, grid=40)
    second = rc.time_optimal(rc.SegmentPath(*PAPER_POSES["2R1T"], mode="2R1T"), "2R1T", split=split, grid=40,
                             t0=first.t_end)
    for m in (first, second):
        assert isinstance(m, rc.MotionLike) and m.mode is not None
        traj = m.sample(1000.0)
        assert isinstance(traj, rc.Trajectory) and traj.t[0] == m.t0 and traj.t[-1] == pytest.approx(m.t_end)
        np.testing.assert_allclose(traj.qd[[0, -1]], 0, atol=1e-12)
    s = rc.Scenario([first, second])
    assert s.modes == ["1R2T", "2R1T"] and s.duration == pytest.approx(first.duration + second.duration)
    # the switch configuration joins the phases: the first ends where the second starts
    np.testing.assert_allclose(first.evaluate([first.t_end])[0][0], PAPER_POSES["1R2T"][1])
    np.testing.assert_allclose(second.evaluate([second.t0])[0][0], PAPER_POSES["2R1T"][0])
