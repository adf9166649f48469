"""The one motion protocol (MotionLike) and Scenario."""

import numpy as np
import pytest

import rpm_casadi as rc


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
