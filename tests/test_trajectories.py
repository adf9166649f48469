import numpy as np
import pytest

from rpm_casadi import InputError, QuinticMotion, paper_motion, paper_scenario, quintic
from rpm_casadi.trajectories import sample_times

DEG = np.pi / 180


def test_quintic_values_and_derivatives():
    s, ds, dds = quintic([0.0, 0.5, 1.0])
    assert np.allclose(s, [0, 0.5, 1]) and np.allclose(ds[[0, 2]], 0) and np.allclose(dds[[0, 2]], 0)
    u = np.linspace(0.01, 0.99, 97)
    h = 1e-6
    assert np.allclose(quintic(u)[1], (quintic(u + h)[0] - quintic(u - h)[0]) / (2 * h), atol=1e-8)
    assert np.allclose(quintic(u)[2], (quintic(u + h)[1] - quintic(u - h)[1]) / (2 * h), atol=1e-7)
    assert np.allclose(quintic(u)[0], 6 * u**5 - 15 * u**4 + 10 * u**3, atol=1e-15)


def test_paper_motions_are_eq_37_and_38():
    td = 5.0
    t = np.linspace(0, td, 11)
    s = 6 * (t / td) ** 5 - 15 * (t / td) ** 4 + 10 * (t / td) ** 3
    q, _, _ = paper_motion("1R2T", td).evaluate(t)
    assert np.allclose(q[:, 0], (10 * np.pi - 10 * np.pi * s) / 180)
    assert np.allclose(q[:, 1], (-30 + 30 * s) * 1e-3)
    assert np.allclose(q[:, 2], (250 - 20 * s) * 1e-3)
    q, _, _ = paper_motion("2r1t", td).evaluate(t)
    assert np.allclose(q[:, 0], 10 * np.pi * s / 180) and np.allclose(q[:, 1], 10 * np.pi * s / 180)
    assert np.allclose(q[:, 2], (230 + 20 * s) * 1e-3)


def test_velocity_and_acceleration_are_derivatives():
    m = QuinticMotion("1R2T", (0.1, -0.02, 0.25), (0.0, 0.01, 0.22), duration=0.7, t0=1.0)
    t = np.linspace(1.01, 1.69, 30)
    h = 1e-6
    q, qd, qdd = m.evaluate(t)
    assert np.allclose(qd, (m.evaluate(t + h)[0] - m.evaluate(t - h)[0]) / (2 * h), atol=1e-7)
    assert np.allclose(qdd, (m.evaluate(t + h)[1] - m.evaluate(t - h)[1]) / (2 * h), atol=1e-6)


def test_scenario_continuous_at_switch():
    a, b = paper_scenario(5.0)
    assert a.t_end == b.t0 == 5.0
    from rpm_casadi import Mechanism

    q4a = Mechanism("1R2T").to_q4(a.evaluate(5.0)[0][0])
    q4b = Mechanism("2R1T").to_q4(b.evaluate(5.0)[0][0])
    assert np.allclose(q4a, [0, 0, 0, 0.23], atol=1e-15) and np.allclose(q4a, q4b, atol=1e-15)


def test_sample_counts():
    assert len(sample_times(0, 5, 1000)) == 5001
    assert len(sample_times(0, 0.5, 1000)) == 501
    t = sample_times(0, 1.0, 3.3)
    assert t[0] == 0 and t[-1] == 1.0 and len(t) == 5
    assert len(paper_motion("1R2T").sample(100)) == 501


@pytest.mark.parametrize("kwargs, text", [
    (dict(duration=0), "duration"), (dict(duration=-1), "duration"), (dict(duration=float("nan")), "duration"),
    (dict(start=(0, 0)), "start pose must be 3 finite"), (dict(end=(0, np.nan, 0)), "end pose must be 3 finite"),
])
def test_bad_motion(kwargs, text):
    base = dict(mode="1R2T", start=(0, 0, 0.23), end=(0, 0, 0.24), duration=1.0)
    base.update(kwargs)
    with pytest.raises(InputError, match=text):
        QuinticMotion(**base)
