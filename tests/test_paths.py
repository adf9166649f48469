"""Paths q(s), time laws s(t) and motions: derivatives against finite differences, the quintic's numbers."""

import numpy as np
import pytest

from rpm_casadi import InputError, QuinticMotion
from rpm_casadi.trajectories import Motion, PhasePlaneLaw, QuinticLaw, SegmentPath, SplinePath

WAYPOINTS = np.array([[0.17, -0.03, 0.25], [0.10, -0.01, 0.245], [0.05, 0.01, 0.235], [0.0, 0.0, 0.23]])


def fd(f, s, h=1e-6):
    return (f(s + h) - f(s - h)) / (2 * h)


@pytest.mark.parametrize("path", [SegmentPath([0.1, -0.02, 0.25], [0, 0.01, 0.23], mode="1R2T"),
                                  SplinePath(WAYPOINTS, mode="1R2T"),
                                  SplinePath(WAYPOINTS, bc_type="not-a-knot")])
def test_path_derivatives(path):
    s = np.linspace(1e-3, 1 - 1e-3, 57)
    for order in (1, 2, 3):
        assert np.allclose(path.derivative(s, order), fd(lambda v, o=order: path.derivative(v, o - 1), s),
                           atol=1e-6 * max(1.0, np.abs(path.derivative(s, order - 1)).max()))
    assert np.allclose(path(0.0), path.start) and path(np.array([0.5])).shape == (1, 3)
    assert path(0.3).shape == (3,)


def test_spline_through_waypoints_chord_length_and_c2():
    p = SplinePath(WAYPOINTS)
    chords = np.linalg.norm(np.diff(WAYPOINTS, axis=0), axis=1)
    knots = np.r_[0, np.cumsum(chords)] / chords.sum()
    assert np.allclose(p(knots), WAYPOINTS, atol=1e-14)
    e = 1e-9
    for k in knots[1:-1]:  # q, q', q'' continuous across the knots
        for order in (0, 1, 2):
            assert np.allclose(p.derivative(k - e, order), p.derivative(k + e, order), atol=1e-6)
    assert np.allclose(p.ddq(0.0), 0) and np.allclose(p.ddq(1.0), 0)  # natural ends
    two = SplinePath(WAYPOINTS[[0, -1]])
    seg = SegmentPath(WAYPOINTS[0], WAYPOINTS[-1])
    s = np.linspace(0, 1, 11)
    assert np.allclose(two(s), seg(s), atol=1e-15) and np.allclose(two.dq(s), seg.dq(s), atol=1e-13)


@pytest.mark.parametrize("bad", [WAYPOINTS[:1], np.r_[WAYPOINTS[:2], [[np.nan, 0, 0.2]]],
                                 np.r_[WAYPOINTS[:2], WAYPOINTS[1:2], WAYPOINTS[2:]], np.zeros(3)])
def test_bad_waypoints(bad):
    with pytest.raises(InputError):
        SplinePath(bad)


def test_bad_paths():
    with pytest.raises(InputError):
        SegmentPath([0, 0, 0.2], [0, 0, 0.2])
    with pytest.raises(InputError):
        SegmentPath([0, 0, 0.2], [0, 0])
    with pytest.raises(InputError):
        SegmentPath([0, 0, 0.2], [0, 0, 0.3], mode="4DOF")
    with pytest.raises(InputError):
        SegmentPath([0, 0, 0.2], [0, 0, 0.3])(1.5)


def test_segment_quintic_is_quintic_motion():
    start, end, T = (0.1, -0.02, 0.25), (0.0, 0.01, 0.22), 0.7
    ref = QuinticMotion("1R2T", start, end, duration=T, t0=1.0)
    m = Motion(SegmentPath(start, end, mode="1R2T"), QuinticLaw(T), t0=1.0)
    t = np.linspace(0.9, 1.8, 301)
    for a, b in zip(m.evaluate(t), ref.evaluate(t), strict=True):
        assert np.max(np.abs(a - b)) <= 1e-12
    ta, tb = m.sample(500), ref.sample(500)
    assert np.array_equal(ta.t, tb.t) and np.max(np.abs(ta.qdd - tb.qdd)) <= 1e-12
    assert m.duration == T and m.t_end == ref.t_end


@pytest.mark.parametrize("law", [QuinticLaw(0.8), PhasePlaneLaw(np.linspace(0, 1, 7), [0, 3, 5, 4, 6, 2, 0])])
def test_motion_chain_rule(law):
    m = Motion(SplinePath(WAYPOINTS, mode="1R2T"), law)
    h = 1e-7
    T = law.duration
    t = np.linspace(0.01, 0.99, 40) * T
    if isinstance(law, PhasePlaneLaw):  # keep the finite differences off the gridpoints (sddot jumps there)
        t = t[np.min(np.abs(t[:, None] - law.times[None, :]), axis=1) > 1e-4]
    q, qd, qdd = m.evaluate(t)
    assert np.allclose(qd, fd(lambda v: m.evaluate(v)[0], t, h), atol=1e-6)
    assert np.allclose(qdd, fd(lambda v: m.evaluate(v)[1], t, h), atol=2e-5 * np.abs(qdd).max())
    assert np.allclose(m.sdot(t), fd(m.s, t, h), atol=1e-6)


def test_phase_plane_law_closed_form():
    s = np.sort(np.r_[0, np.random.default_rng(3).uniform(0, 1, 20), 1])
    x = np.r_[0, np.random.default_rng(4).uniform(0.5, 4, 20), 0]
    law = PhasePlaneLaw(s, x)
    # duration = integral ds / sdot, sdot linear in ... x linear in s on each interval: integrate numerically
    T = 0.0
    for k in range(len(s) - 1):
        ss = np.linspace(s[k], s[k + 1], 20001)[1:-1]
        xs = x[k] + (x[k + 1] - x[k]) * (ss - s[k]) / (s[k + 1] - s[k])
        T += np.trapezoid(1 / np.sqrt(xs), ss) if x[k] > 0 and x[k + 1] > 0 else 2 * (s[k + 1] - s[k]) / np.sqrt(
            max(x[k], x[k + 1]))
    assert abs(law.duration - T) < 2e-3 * T
    assert np.allclose(law.s(law.times), s, atol=1e-12) and np.allclose(law.sdot(law.times), np.sqrt(x), atol=1e-9)
    t = np.linspace(0, law.duration, 999)
    xs, _ = law.at_s(law.s(t))
    assert np.allclose(law.sdot(t) ** 2, xs, atol=1e-9)
    assert law.s(-1.0) == 0 and law.s(law.duration + 1) == 1 and law.sddot(law.duration + 1) == 0
    with pytest.raises(InputError):
        PhasePlaneLaw([0, 0.5, 1], [0, 0, 1])
    with pytest.raises(InputError):
        PhasePlaneLaw([0, 0.6, 0.5, 1], [0, 1, 1, 0])


def test_new_trajectory_modules_need_no_casadi():
    """Paths, laws and motions are numpy/scipy only: no casadi and no model import of their own."""
    import ast
    import pathlib

    import rpm_casadi.trajectories as tr

    root = pathlib.Path(tr.__file__).parent
    for name in ("paths.py", "laws.py", "motion.py"):
        tree = ast.parse((root / name).read_text())
        mods = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        mods += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        assert not any("casadi" in m or m.startswith("model") or ".model" in m for m in mods), (name, mods)


@pytest.mark.parametrize("path", [SegmentPath([0.1, -0.01, 0.22], [-0.05, 0.02, 0.27]),
                                  SplinePath([[0.0, 0.0, 0.23], [0.08, 0.06, 0.24], [0.17, 0.17, 0.25],
                                              [0.1, 0.1, 0.26]]),
                                  SplinePath([[0.0, 0.0, 0.23], [0.08, 0.06, 0.24]])])
def test_derivatives_at_once_equal_scipy_one_order_at_a_time(path, rng):
    """``derivatives`` (one check of s, Horner on the spline's pieces) against ``derivative`` of each
    order (scipy's PPoly), at random s, the knots and both ends, for arrays and one float."""
    s = np.concatenate([rng.uniform(0, 1, 200), getattr(path, "knots", []), [0.0, 1.0]])
    for got, order in zip(path.derivatives(s), range(3), strict=True):
        np.testing.assert_allclose(got, path.derivative(s, order), rtol=1e-13, atol=1e-15)
    for got, order in zip(path.derivatives(0.37), range(3), strict=True):
        assert got.shape == (3,)
        np.testing.assert_allclose(got, path.derivative(np.float64(0.37), order), rtol=1e-13, atol=1e-15)
    for bad, match in ((float("nan"), "finite"), (1.5, r"\[0, 1\]"), (-0.1, r"\[0, 1\]")):
        with pytest.raises(InputError, match=match):
            path.derivatives(bad)


def test_phase_plane_law_of_profile_equals_the_checked_law(rng):
    s = np.concatenate([[0.0], np.sort(rng.uniform(0, 1, 50)), [1.0]])
    x = rng.uniform(0.0, 3.0, s.size)
    a, b = PhasePlaneLaw(s, x), PhasePlaneLaw.of_profile(s, x)
    assert a.duration == b.duration and np.array_equal(a.times, b.times) and np.array_equal(a.u, b.u)
    x[5:7] = 0.0
    with pytest.raises(InputError, match="consecutive"):
        PhasePlaneLaw.of_profile(s, x)
    x[5:7] = [-1e-3, 1.0]
    with pytest.raises(InputError, match=">= 0"):
        PhasePlaneLaw.of_profile(s, x)
