"""The feasible-force zonotope's facets against an LP feasibility test (scipy linprog, no shared code)."""

import numpy as np
import pytest
from scipy.optimize import linprog

from rpm_casadi import InputError, Mechanism
from rpm_casadi.distribution.zonotope import contains, facet_margin, margin, zonotope_facets


def lp_feasible(J, tau, lo, hi):
    """Some F in [lo, hi] with J^T F = tau (phase-1 LP)."""
    res = linprog(np.zeros(4), A_eq=J.T, b_eq=tau, bounds=list(zip(lo, hi, strict=True)), method="highs")
    return res.status == 0


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_facets_agree_with_lp(mode, rng):
    mech = Mechanism(mode)
    base = np.array([0.05, -0.01, 0.24]) if mode == "1R2T" else np.array([0.05, 0.05, 0.24])
    q = base + rng.uniform(-0.04, 0.04, size=(12, 3)) * np.array([1, 0.5, 0.3])
    J = mech.jacobian(q)
    inside_count = checked = 0
    for n in range(len(q)):
        lo = -rng.uniform(0.5, 5, 4)
        hi = rng.uniform(0.5, 5, 4)
        A, b = zonotope_facets(J[n], lo, hi)
        assert np.allclose(np.linalg.norm(A, axis=1), 1)
        F = rng.uniform(lo, hi, size=(10, 4))
        taus = np.r_[F @ J[n], rng.normal(size=(10, 3)) * np.abs(F @ J[n]).max() * 2]
        for tau in taus:
            m = facet_margin(A, b, tau)
            if abs(m) < 1e-7 * np.abs(b).max():
                continue
            checked += 1
            inside_count += m > 0
            assert (m > 0) == lp_feasible(J[n], tau, lo, hi)
    assert inside_count > 50 and checked - inside_count > 50


def test_margin_is_distance_inside(rng):
    """Inside, the facet margin is the distance to the boundary: tau + m e stays inside for every unit e
    (to first order of the LP), and tau + (m + eps) a_k leaves through the nearest facet."""
    J = Mechanism("1R2T").jacobian([0.05, -0.01, 0.24])
    lo, hi = -np.ones(4) * 2, np.ones(4) * 3
    A, b = zonotope_facets(J, lo, hi)
    tau = (rng.uniform(lo, hi, 4) * 0.3) @ J
    m = margin(J, tau, fmin=lo, fmax=hi)
    assert m > 0
    for e in rng.normal(size=(50, 3)):
        e /= np.linalg.norm(e)
        assert lp_feasible(J, tau + 0.999 * m * e, lo, hi)
    k = np.argmin(b - A @ tau)
    assert not lp_feasible(J, tau + 1.001 * m * A[k], lo, hi)


def test_vectorised_and_contains(rng):
    mech = Mechanism("2R1T")
    q = np.array([0.05, 0.05, 0.24]) + rng.uniform(-0.03, 0.03, size=(40, 3))
    J = mech.jacobian(q)
    lo, hi = -2.0, 2.0
    A, b = zonotope_facets(J, lo, hi)
    assert A.shape == (40, 12, 3) and b.shape == (40, 12)
    tau = rng.normal(size=(40, 3)) * 2
    inside = contains(J, tau, fmin=lo, fmax=hi)
    lp = np.array([lp_feasible(J[n], tau[n], -2 * np.ones(4), 2 * np.ones(4)) for n in range(40)])
    assert inside.any() and (~inside).any()
    assert np.array_equal(inside, lp)


def test_degenerate_generators():
    """Parallel generators and a flat (rank-2) zonotope still give exact facets."""
    J = np.array([[1.0, 0, 0], [2.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]])  # rows 0, 1 parallel
    lo, hi = -np.ones(4), np.ones(4)
    A, b = zonotope_facets(J, lo, hi)
    assert np.all(np.isfinite(A)) and np.all(np.isfinite(b))
    for tau in ([2.9, 0.9, 0.9], [3.1, 0, 0], [0, 1.01, 0], [-2.5, -0.5, 0.99]):
        assert (facet_margin(A, b, np.array(tau)) >= -1e-12) == lp_feasible(J, np.array(tau), lo, hi)
    Jf = np.array([[1.0, 0, 0], [0, 1.0, 0], [1.0, 1.0, 0], [1.0, -2.0, 0]])  # all in the plane z = 0
    A, b = zonotope_facets(Jf, lo, hi)
    assert np.all(np.isfinite(A))
    for tau in ([0.5, 0.5, 0], [0.5, 0.5, 1e-3], [3.0, 0, 0], [4.5, 0, 0], [1, 3.5, 0]):
        t = np.array(tau)
        assert (facet_margin(A, b, t) >= -1e-12) == lp_feasible(Jf, t, lo, hi), tau


def test_bounds_must_be_finite():
    J = Mechanism("1R2T").jacobian([0.05, -0.01, 0.24])
    with pytest.raises(InputError, match="finite"):
        zonotope_facets(J, -np.inf, 1.0)
    with pytest.raises(InputError, match="time-optimal"):
        zonotope_facets(J, None, 1.0)
    with pytest.raises(InputError):
        zonotope_facets(J, [1, 2], 3.0)
    with pytest.raises(InputError):
        zonotope_facets(np.zeros((3, 3)), -1, 1)


@pytest.mark.parametrize("lo,hi", [(-1e300, 1e300), (-1e13, 3.0), (-3.0, [3.0, 3.0, 3.0, 1e200])])
def test_numerically_infinite_bounds_are_refused_not_a_broadcast_error(lo, hi):
    """Bounds of 1e300 used to end in "could not broadcast input array from shape (0,)" in facet_normals."""
    J = Mechanism("1R2T").jacobian([0.1, 0.0, 0.24])
    for call in (lambda: zonotope_facets(J, lo, hi), lambda: contains(J, [0.0, 0.0, 1.0], fmin=lo, fmax=hi)):
        with pytest.raises(InputError, match="numerically infinite"):
            call()
    A, b = zonotope_facets(J, -1e12, 1e12)  # the largest accepted: finite and sound
    assert np.all(np.isfinite(A)) and np.all(np.isfinite(b)) and np.all(b > 0)
