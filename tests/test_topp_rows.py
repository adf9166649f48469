"""The fused path rows (topp/rows.py) against the numpy path: path_dynamics and ForceConstraint.rows."""

import numpy as np
import pytest

from rpm_casadi import ForceSplit, Mechanism, paper_scenario
from rpm_casadi.codegen.build import find_compiler
from rpm_casadi.errors import WorkspaceError
from rpm_casadi.topp.constraints import ForceConstraint
from rpm_casadi.topp.dynamics import path_dynamics
from rpm_casadi.topp.rows import path_rows, path_rows_and_midpoints
from rpm_casadi.trajectories import SegmentPath, SplinePath

#: Poses the random paths wander about (within reach in each mode).
NOMINAL = {"1R2T": (np.asarray(paper_scenario(0.5)[0].start), np.asarray(paper_scenario(0.5)[0].end)),
           "2R1T": (np.array([0.0, 0.0, 0.23]), np.array([0.17, 0.17, 0.25]))}
SCALE = {"1R2T": np.array([0.1, 0.01, 0.01]), "2R1T": np.array([0.05, 0.05, 0.01])}
FIELDS = ("A", "alpha", "beta", "centre", "half_width", "static")


def random_path(rng, mode):
    """A spline through 4 waypoints scattered about the segment between the nominal poses."""
    a, b = NOMINAL[mode]
    t = np.linspace(0.0, 1.0, 4)[:, None]
    return SplinePath(a + t * (b - a) + rng.normal(size=(4, 3)) * SCALE[mode], mode=mode)


def random_split(rng, reserve):
    lo = -rng.uniform(3.0, 80.0, 4) * np.array([1, 1, 1, 0.1])
    hi = rng.uniform(3.0, 80.0, 4) * np.array([1, 1, 1, 0.1])
    return ForceSplit("exact", fmin=lo, fmax=hi).reserved(reserve)


def assert_same(got, want, tol=1e-12):
    """Equal to ``tol`` relative to the array's largest magnitude (entries that cancel are compared to their scale)."""
    for f in ("a", "b", "c", "J", "q", "dq", "ddq") if hasattr(want, "J") else FIELDS:
        x, y = getattr(got, f), getattr(want, f)
        assert x.shape == y.shape, f
        assert np.all(np.abs(x - y) <= tol * max(np.abs(y).max(), 1e-300)), f


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_fused_rows_equal_numpy_rows_on_random_paths(rng, mode):
    """On seeded random paths, bounds and reserves the one evaluation gives path_dynamics and the facet rows of
    ForceConstraint.rows to 1e-12, and gamma(0) and the static margin computed with them are the numpy ones."""
    mech = Mechanism(mode)
    for trial in range(3):
        path, split = random_path(rng, mode), random_split(rng, (0.0, 0.25, 0.6)[trial])
        s = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0.0, 1.0, 30)]))
        force = ForceConstraint(split.lower, split.upper)
        dyn, rows = path_rows(path, mech, s, force=force)
        ref_dyn = path_dynamics(path, mech, s)
        ref = force.rows(ref_dyn)
        assert_same(dyn, ref_dyn)
        assert_same(rows, ref)
        assert rows.gamma0 is not None and rows.margin0 is not None
        g = ref.gamma(0.0)
        assert np.all(np.abs(rows.gamma(0.0) - g) <= 1e-12 * np.abs(g).max())
        assert np.allclose(rows.static_margin(0.0), ref.static_margin(0.0), rtol=0, atol=1e-12)
        assert np.array_equal(rows.gamma(0.1), rows.centre + 0.9 * rows.half_width - rows.static)


def test_rows_and_midpoints_in_one_evaluation(rng):
    """The gridpoints' and the midpoints' rows of one evaluation are path_rows at each; where a pose fails the
    screen the gridpoints go alone (their error first) and the midpoints' rows are None."""
    mech = Mechanism("2R1T")
    path, force = random_path(rng, "2R1T"), ForceConstraint([-4, -4, -4, -1], [4, 4, 4, 1])
    s = np.linspace(0.0, 1.0, 9)
    dyn, rows, mid = path_rows_and_midpoints(path, mech, s, force=force)
    ref_dyn, ref = path_rows(path, mech, s, force=force)
    assert_same(dyn, ref_dyn, 0.0)
    assert_same(rows, ref, 0.0)
    assert_same(mid, path_rows(path, mech, 0.5 * (s[:-1] + s[1:]), force=force)[1], 0.0)
    far = SegmentPath(NOMINAL["2R1T"][0], NOMINAL["2R1T"][0] + np.array([0.0, 0.0, 1.0]), mode="2R1T")
    with pytest.raises(WorkspaceError) as got:
        path_rows_and_midpoints(far, mech, s, force=force)
    with pytest.raises(WorkspaceError) as want:
        path_dynamics(far, mech, s)
    assert str(got.value) == str(want.value)


def test_degenerate_facets_as_numpy():
    """A zero force range (fmin = fmax on d4) leaves generator pairs without a facet: those samples take the numpy
    rows (the repeated and flat facets of zonotope.facet_normals)."""
    mech = Mechanism("1R2T")
    a, b = NOMINAL["1R2T"]
    path, s = SegmentPath(a, b, mode="1R2T"), np.linspace(0.0, 1.0, 7)
    for lo, hi in (([-50, -50, -50, 0.0], [50, 50, 50, 0.0]), ([-50, 0, -50, -2], [50, 0, 50, 2])):
        force = ForceConstraint(lo, hi)
        dyn, rows = path_rows(path, mech, s, force=force)
        ref = force.rows(path_dynamics(path, mech, s))
        assert rows.gamma0 is not None  # the fused route, not the generic one
        assert_same(rows, ref)
        assert np.allclose(rows.gamma(0.0), ref.gamma(0.0), rtol=0, atol=1e-12 * np.abs(ref.gamma(0.0)).max())
        assert np.allclose(rows.static_margin(0.0), ref.static_margin(0.0), rtol=0, atol=1e-12)


def test_out_of_reach_same_error_as_path_dynamics():
    """Where the screen fails the generic path decides: the same WorkspaceError (limb, path position)."""
    mech = Mechanism("1R2T")
    a = NOMINAL["1R2T"][0]
    path, s = SegmentPath(a, a + np.array([0.0, 2.0, 0.0]), mode="1R2T"), np.linspace(0.0, 1.0, 11)
    with pytest.raises(WorkspaceError) as want:
        path_dynamics(path, mech, s)
    with pytest.raises(WorkspaceError) as got:
        path_rows(path, mech, s, force=ForceConstraint(-60, 60))
    assert str(got.value) == str(want.value) and "s = " in str(got.value)
    assert got.value.index == want.value.index


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_compiled_rows_equal_numpy_rows(rng):
    """The compiled rows library (one C call for the batch) gives the rows of the SX route's reference."""
    compiled, sx = Mechanism("1R2T", compiled=True), Mechanism("1R2T")
    path, split = random_path(rng, "1R2T"), random_split(rng, 0.1)
    s = np.linspace(0.0, 1.0, 40)
    force = ForceConstraint(split.lower, split.upper)
    dyn, rows = path_rows(path, compiled, s, force=force)
    assert rows.gamma0 is not None
    ref_dyn = path_dynamics(path, sx, s)
    assert_same(dyn, ref_dyn)
    assert_same(rows, force.rows(ref_dyn))
