"""Bounded splits on seeded random problems, against brute force over s and QP solvers."""

import numpy as np
import pytest

from rpm_casadi import ForceSplit, InputError, distribute
from rpm_casadi.distribution import available_qp_solvers, check_bounds
from rpm_casadi.distribution.qp import EXTRA_FOR, INFEASIBLE, QP_SETTINGS, SOLVED, solve_qp_batch

N_PROBLEMS = 300

#: Solvers that certify infeasibility on every infeasible problem of the set. ProxQP
#: sometimes stops at its iteration limit instead (status "failed"), so for it only
#: "solved exactly when feasible" is asserted.
CERTIFYING = {"osqp", "clarabel", "piqp", "daqp", "quadprog"}


def _qp_solvers():
    """Every QP solver rpm-casadi knows; those not installed here are reported as skipped."""
    installed = set(available_qp_solvers())
    return [pytest.param(s, marks=pytest.mark.skipif(
        s not in installed, reason=f"QP solver {s!r} is not installed"
        + (f" (pip install 'rpm-casadi[{EXTRA_FOR[s]}]')" if s in EXTRA_FOR else "")))
        for s in QP_SETTINGS]


def _problems(seed=7, n=N_PROBLEMS):
    """Random J, tau, w and boxes: some bounds active, some problems infeasible."""
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(n, 4, 3))
    tau = rng.normal(scale=3.0, size=(n, 3))
    w = rng.uniform(0.5, 2.0, size=4)
    F0 = np.empty((n, 4))
    nul = np.empty((n, 4))
    for k in range(n):
        Wi = np.diag(1 / w)
        F0[k] = Wi @ J[k] @ np.linalg.solve(J[k].T @ Wi @ J[k], tau[k])
        nul[k] = np.linalg.svd(J[k].T)[2][-1]
    scale = 1 + np.linalg.norm(F0, axis=1, keepdims=True)
    centre = F0 + rng.normal(scale=1.0, size=(n, 1)) * scale * nul + rng.normal(scale=0.25, size=(n, 4)) * scale
    half = rng.uniform(0.1, 0.8, size=(n, 4)) * scale
    return J, tau, w, centre - half, centre + half, F0, nul


def _line(F0, n, fmin, fmax, w):
    """Brute-force helpers on the line F(s) = F0 + s n, from the test's own F0 and n."""
    r = fmax - fmin
    reach = np.max(np.abs(np.concatenate([fmin - F0, fmax - F0])) / np.maximum(np.abs(np.concatenate([n, n])), 1e-3))
    S = 2 * reach + 1
    grid = np.linspace(-S, S, 20_001)
    Fg = F0[None] + grid[:, None] * n[None]
    phi = np.min(np.minimum(Fg - fmin, fmax - Fg) / r, axis=1)  # relative margin
    return grid, Fg, phi, r


def _margin(F, fmin, fmax, r):
    return np.min(np.minimum(F - fmin, fmax - F) / r)


def _on_line(F0, n, f):
    """The function s -> f(F0 + s n) along the line of exact solutions."""
    return lambda s: f(F0 + s * n)


def _margin_on_line(F0, n, fmin, fmax, r):
    """The relative margin of F0 + s n, as a function of s."""
    return _on_line(F0, n, lambda F: _margin(F, fmin, fmax, r))


def _ternary(f, a, b, maximise=False, iters=100):
    """Extremum of a unimodal function on [a, b] by ternary search (robust on kinks). 100 steps shrink the
    interval by (2/3)**100 = 2.5e-18: to rounding, on the intervals of these problems (|s| < 1e3)."""
    sign = -1.0 if maximise else 1.0
    for _ in range(iters):
        m1, m2 = a + (b - a) / 3, b - (b - a) / 3
        if sign * f(m1) <= sign * f(m2):
            b = m2
        else:
            a = m1
    return f(0.5 * (a + b))


def _feasible_interval(grid, phi, F0, n, fmin, fmax, r):
    """Ends of {s : F(s) within the bounds}, refined by bisection on the predicate (convex set)."""
    idx = np.flatnonzero(phi >= 0)
    margin = _margin_on_line(F0, n, fmin, fmax, r)

    def edge(a, b):  # a inside, b outside
        for _ in range(200):
            m = 0.5 * (a + b)
            if m in (a, b):  # a and b adjacent doubles: later steps change nothing
                break
            a, b = (m, b) if margin(m) >= 0 else (a, m)
        return a

    return edge(grid[idx[0]], grid[idx[0] - 1]), edge(grid[idx[-1]], grid[idx[-1] + 1])


@pytest.fixture(scope="module")
def problems():
    return _problems()


@pytest.fixture(scope="module")
def exact(problems):
    J, tau, w, lo_all, hi_all, *_ = problems
    return [distribute(J[k], tau[k], split=ForceSplit("exact", weights=w, fmin=lo_all[k], fmax=hi_all[k]))
            for k in range(len(J))]


def test_problem_set_is_mixed(exact):
    feas = np.array([e.feasible for e in exact])
    assert 0.2 < feas.mean() < 0.9, feas.mean()
    active = [e for e in exact if e.feasible and abs(e.s) > 1e-9]
    assert len(active) > 30  # bounds push s away from the unbounded optimum


def test_exact_against_brute_force(problems, exact):
    J, tau, w, fmin, fmax, F0, nul = problems
    W = np.diag(w)
    for k, e in enumerate(exact):
        grid, Fg, phi, r = _line(F0[k], nul[k], fmin[k], fmax[k], w)
        ok = phi >= 0
        assert np.allclose(J[k].T @ e.F, tau[k], atol=1e-10)
        if not ok.any():
            assert not e.feasible, k
            # Least violation: the best relative margin over the whole line.
            i = int(np.argmax(phi))
            best = _ternary(_margin_on_line(F0[k], nul[k], fmin[k], fmax[k], r),
                            grid[i - 1], grid[i + 1], maximise=True)
            got = _margin(e.F, fmin[k], fmax[k], r)
            assert best - 1e-10 <= got <= best + 1e-10, (k, got, best)
            continue
        assert e.feasible, k
        lo, hi = _feasible_interval(grid, phi, F0[k], nul[k], fmin[k], fmax[k], r)
        best = _ternary(_on_line(F0[k], nul[k], lambda F: F @ W @ F), lo, hi)
        got = e.F @ W @ e.F
        assert best * (1 - 1e-10) - 1e-12 <= got <= best * (1 + 1e-10) + 1e-12, (k, got, best)
        assert np.all(e.F >= fmin[k] - 1e-9) and np.all(e.F <= fmax[k] + 1e-9)


def test_max_margin_against_direct_search(problems):
    J, tau, w, fmin, fmax, F0, nul = problems
    for k in range(0, len(J), 3):
        e = distribute(J[k], tau[k], split=ForceSplit("max-margin", fmin=fmin[k], fmax=fmax[k]))
        grid, Fg, phi, r = _line(F0[k], nul[k], fmin[k], fmax[k], w)
        i = int(np.argmax(phi))
        best = _ternary(_margin_on_line(F0[k], nul[k], fmin[k], fmax[k], r),
                        grid[i - 1], grid[i + 1], maximise=True)
        got = _margin(e.F, fmin[k], fmax[k], r)
        assert best - 1e-10 <= got <= best + 1e-10, (k, got, best)
        assert e.feasible == (best >= -1e-9)
        assert np.allclose(J[k].T @ e.F, tau[k], atol=1e-10)


def test_min_max_against_direct_search(problems):
    J, tau, w, fmin, fmax, F0, nul = problems
    for k in range(0, len(J), 3):
        e = distribute(J[k], tau[k], split=ForceSplit("min-max", weights=w, fmin=fmin[k], fmax=fmax[k]))
        grid, Fg, phi, r = _line(F0[k], nul[k], fmin[k], fmax[k], w)
        if not (phi >= 0).any():
            assert not e.feasible
            continue
        lo, hi = _feasible_interval(grid, phi, F0[k], nul[k], fmin[k], fmax[k], r)
        best = _ternary(_on_line(F0[k], nul[k], lambda F: np.max(w * np.abs(F))), lo, hi)  # convex on [lo, hi]
        got = np.max(w * np.abs(e.F))
        assert best * (1 - 1e-10) - 1e-12 <= got <= best * (1 + 1e-10) + 1e-12, (k, got, best)
        assert e.feasible


def test_min_max_unbounded_equalises_the_largest_forces():
    """Without bounds the min-max optimum equalises the two largest weighted |f_i|.

    max_i w_i |F0_i + s n_i| is a maximum of lines in s; at its minimum (for a generic J,
    no n_i = 0) two lines cross with slopes w_i sign(f_i) n_i of opposite sign.
    """
    rng = np.random.default_rng(3)
    for _ in range(50):
        J, tau, w = rng.normal(size=(4, 3)), rng.normal(size=3), rng.uniform(0.5, 2.0, size=4)
        F = distribute(J, tau, split=ForceSplit("min-max", weights=w)).F
        assert np.allclose(J.T @ F, tau, atol=1e-12)
        n = np.linalg.svd(J.T)[2][-1]
        assert np.min(np.abs(n)) > 1e-6  # generic: every actuator moves along the null line
        wf = w * np.abs(F)
        top2 = np.argsort(wf)[-2:]
        assert wf[top2[0]] == pytest.approx(wf[top2[1]], rel=1e-12)
        slopes = w[top2] * np.sign(F[top2]) * n[top2]
        assert slopes[0] * slopes[1] < 0


def test_min_max_known_split():
    """f2 + f3 = 10 with f1, f4 fixed by tau: min-max takes w2 f2 = w3 f3."""
    J = np.array([[1.0, 0, 0], [0, 1, 0], [0, 1, 0], [0, 0, 1]])
    F = distribute(J, [1.0, 10.0, 0.0], split="min-max").F
    assert F == pytest.approx([1, 5, 5, 0], abs=1e-12)
    F = distribute(J, [1.0, 10.0, 0.0], split=ForceSplit("min-max", weights=[1, 1, 4, 1])).F
    assert F == pytest.approx([1, 8, 2, 0], abs=1e-12)


@pytest.mark.parametrize("solver", _qp_solvers())
def test_qp_backends_agree_with_exact(problems, exact, solver):
    J, tau, w, fmin, fmax, *_ = problems
    # One call per problem: each has its own bounds.
    for k in range(0, len(J), 2):
        q = distribute(J[k], tau[k], split=ForceSplit(f"qp:{solver}", weights=w, fmin=fmin[k], fmax=fmax[k]))
        e = exact[k]
        assert q.feasible == e.feasible, (k, solver)
        if e.feasible:
            assert np.allclose(q.F, e.F, rtol=1e-7, atol=1e-7 * np.max(np.abs(e.F))), (k, solver, q.F, e.F)


@pytest.mark.parametrize("solver", _qp_solvers())
def test_infeasibility_agrees_with_solver_status(problems, exact, solver):
    J, tau, w, fmin, fmax, *_ = problems
    for k in range(1, len(J), 2):
        _, status = solve_qp_batch(solver, J[k:k + 1], tau[k:k + 1], w, fmin[k], fmax[k])
        assert (status[0] == SOLVED) == bool(exact[k].feasible), (k, solver, status)
        if solver in CERTIFYING and not exact[k].feasible:
            assert status[0] == INFEASIBLE, (k, solver, status)


def test_batch_equals_single_samples(problems):
    J, tau, w, fmin, fmax, *_ = problems
    batch = distribute(J[:20], tau[:20], split=ForceSplit("exact", weights=w, fmin=fmin[0], fmax=fmax[0]))
    for k in range(20):
        one = distribute(J[k], tau[k], split=ForceSplit("exact", weights=w, fmin=fmin[0], fmax=fmax[0]))
        assert np.allclose(batch.F[k], one.F, atol=1e-14) and batch.feasible[k] == one.feasible
    assert batch.F.shape == (20, 4) and batch.s.shape == (20,) and batch.solve_time > 0


def test_infinite_bounds_reduce_to_pinv(problems):
    J, tau, w, *_ = problems
    p = distribute(J[:10], tau[:10], split=ForceSplit(weights=w))
    for m in ("exact", "min-max"):
        e = distribute(J[:10], tau[:10], split=ForceSplit(m, weights=w, fmin=[-np.inf, -1e9, -np.inf, -np.inf]))
        assert e.all_feasible
        if m == "exact":
            assert np.allclose(e.F, p.F, atol=1e-12) and np.allclose(e.s, 0, atol=1e-12)
    assert np.all(np.isinf(p.margin)) and p.all_feasible


def test_one_sided_bound_infeasible_least_violation():
    """Only an upper bound on f1, far below what the load needs: infeasible, F is pushed as low as possible."""
    J = np.array([[1.0, 0, 0], [1.0, 0, 0], [0, 1, 0], [0, 0, 1]])
    tau = [10.0, 0, 0]  # f1 + f2 = 10, f3 = f4 = 0
    e = distribute(J, tau, split=ForceSplit("exact", fmax=[-1, np.inf, np.inf, np.inf],
                                                fmin=[-np.inf, -np.inf, -np.inf, -np.inf]))
    assert e.feasible and e.F[0] == pytest.approx(-1) and e.F[1] == pytest.approx(11)
    e = distribute(J, tau, split=ForceSplit("exact", fmax=[-1, 5, np.inf, np.inf]))
    assert not e.feasible
    # Least relative violation: ranges are infinite, so violations are absolute: f1 + 1 = f2 - 5 -> f1 = 2, f2 = 8.
    assert e.F[0] == pytest.approx(2) and e.F[1] == pytest.approx(8)
    assert e.margin == pytest.approx(-3)


@pytest.mark.parametrize("fmin, fmax, text", [
    ([1, 1, 1, 1], [0, 2, 2, 2], "f1"),
    ([np.nan], None, "NaN"),
    ([1, 2], None, "4 numbers"),
    (None, [-np.inf], "-inf"),
])
def test_bad_bounds(fmin, fmax, text):
    with pytest.raises(InputError, match=text):
        check_bounds(fmin, fmax)


def test_max_margin_needs_finite_bounds():
    with pytest.raises(InputError, match="finite"):
        distribute(np.eye(4, 3), [1, 1, 1], split=ForceSplit("max-margin", fmin=-1))


def test_unknown_solver_lists_available_and_extra():
    with pytest.raises(InputError) as ei:
        distribute(np.eye(4, 3), [1, 1, 1], split="qp:gurobi")
    assert "qp:osqp" in str(ei.value) and "not available" in str(ei.value)
