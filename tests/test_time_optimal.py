"""Time-optimal motion along a path: feasibility between gridpoints, optimality, convergence, errors."""

import numpy as np
import pytest
from scipy.optimize import linprog

from rpm_casadi import ForceSplit, InfeasibleError, InputError, Mechanism
from rpm_casadi.topp import path_dynamics, time_optimal
from rpm_casadi.trajectories import PAPER_POSES, Motion, QuinticLaw, SegmentPath, SplinePath, TimeLaw

FMIN, FMAX = -5.0, 5.0
SEG = SegmentPath(*PAPER_POSES["1R2T"], mode="1R2T")
SPLINE = SplinePath([[0.0, 0.0, 0.23], [0.08, 0.06, 0.24], [0.17, 0.17, 0.25]], mode="2R1T")


@pytest.fixture(scope="module")
def mech():
    return Mechanism("1R2T")


@pytest.fixture(scope="module")
def mech2():
    return Mechanism("2R1T")


@pytest.fixture(scope="module")
def topp(mech):
    return time_optimal(SEG, mech, FMIN, FMAX, grid=300)


def exact_feasible(mech, traj, lo, hi):
    d = mech.distribute(traj.q, traj.qd, traj.qdd, split=ForceSplit("exact", fmin=lo, fmax=hi))
    return d


def null_interval(J, tau, lo, hi):
    """Width of the segment of splits J^T F = tau inside the box, by SVD (no shared code): (N,)."""
    F0 = np.einsum("nij,nj->ni", np.linalg.pinv(J.transpose(0, 2, 1)), tau)
    n = np.linalg.svd(J.transpose(0, 2, 1))[2][:, -1]  # (N, 4) unit null vectors of J^T
    with np.errstate(divide="ignore", invalid="ignore"):
        a, b = (lo - F0) / n, (hi - F0) / n
    s_lo = np.nanmax(np.minimum(a, b), axis=1)
    s_hi = np.nanmin(np.maximum(a, b), axis=1)
    return s_hi - s_lo


@pytest.mark.parametrize("case", ["segment", "spline"])
def test_output_is_feasible_between_gridpoints(case, mech, mech2, topp):
    m = topp if case == "segment" else time_optimal(SPLINE, mech2, [-4, -4, -4, -1], [4, 4, 4, 1], grid=250)
    rate = 7 * len(m.gridpoints) / m.duration  # ~7 samples per grid interval, off the gridpoints
    traj = m.sample(rate)
    d = exact_feasible(m.mechanism, traj, m.fmin, m.fmax)
    assert d.all_feasible
    assert np.all(d.F >= m.fmin - 1e-9) and np.all(d.F <= m.fmax + 1e-9)
    assert traj.t[0] == 0 and abs(traj.t[-1] - m.duration) < 1e-12
    assert np.allclose(traj.qd[[0, -1]], 0, atol=1e-12)  # rest to rest
    # the forces use their range: some actuator comes close to a bound most of the time
    assert np.mean(np.abs(d.margin) < 0.05 * (FMAX - FMIN)) > 0.8


def test_bang_bang(topp):
    """At every interval a force bound is active at its start or end (to 1e-6 of the force range),
    except at the few switching intervals."""
    m = topp
    dyn = m.dynamics
    lo, hi = m.fmin, m.fmax
    u = m.u
    x = m.x
    tau_start = dyn.a[:-1] * u[:, None] + dyn.b[:-1] * x[:-1, None] + dyn.c[:-1]
    tau_end = dyn.a[1:] * u[:, None] + dyn.b[1:] * x[1:, None] + dyn.c[1:]
    w0 = null_interval(dyn.J[:-1], tau_start, lo, hi)
    w1 = null_interval(dyn.J[1:], tau_end, lo, hi)
    rng = 10.0
    assert np.all(np.minimum(w0, w1) > -1e-6 * rng)  # feasible at both ends
    active = np.minimum(w0, w1) < 1e-6 * rng
    assert np.sum(~active) <= 3, np.flatnonzero(~active)


class PolyLaw(TimeLaw):
    """Rest-to-rest s(u) = sum_i w_i p_i(u), u = t / T, of monotone rest-to-rest shapes: the quintic,
    the cycloid u - sin(2 pi u) / (2 pi) and the septic 35u^4 - 84u^5 + 70u^6 - 20u^7."""

    def __init__(self, w, duration):
        self.w, self.duration = np.asarray(w) / np.sum(w), duration

    def evaluate(self, t):
        T = self.duration
        u = np.clip(np.asarray(t, dtype=float) / T, 0, 1)
        c = 2 * np.pi
        shapes = [(u**3 * (10 - 15 * u + 6 * u**2), 30 * u**2 * (1 - u) ** 2, 60 * u * (1 - u) * (1 - 2 * u)),
                  (u - np.sin(c * u) / c, 1 - np.cos(c * u), c * np.sin(c * u)),
                  (u**4 * (35 - 84 * u + 70 * u**2 - 20 * u**3), 140 * u**3 * (1 - u) ** 3,
                   420 * u**2 * (1 - u) ** 2 * (1 - 2 * u))]
        s = sum(w * p[0] for w, p in zip(self.w, shapes, strict=True))
        ds = sum(w * p[1] for w, p in zip(self.w, shapes, strict=True)) / T
        dds = sum(w * p[2] for w, p in zip(self.w, shapes, strict=True)) / T**2
        return s, ds, dds


def shortest_feasible(mech, path, make_law, lo, hi, samples=400):
    """Bisection on the duration of a law shape: the shortest duration with an exact split at every sample."""
    def ok(T):
        m = Motion(path, make_law(T))
        t = np.linspace(0, T, samples)
        q, qd, qdd = m.evaluate(t)
        return mech.distribute(q, qd, qdd, split=ForceSplit("exact", fmin=lo, fmax=hi)).all_feasible

    a, b = 0.01, 1.0
    assert ok(b) and not ok(a)
    for _ in range(30):
        c = 0.5 * (a + b)
        a, b = (a, c) if ok(c) else (c, b)
    return b


def test_faster_than_quintic_and_random_laws(mech, topp, rng):
    T_quintic = shortest_feasible(mech, SEG, QuinticLaw, FMIN, FMAX)
    assert topp.duration < T_quintic
    for _ in range(4):
        w = rng.uniform(0, 1, 3)
        T = shortest_feasible(mech, SEG, lambda T, w=w: PolyLaw(w, T), FMIN, FMAX)
        assert topp.duration < T
    # and it is substantially faster than the quintic (bang-bang uses the whole force range)
    assert topp.duration < 0.9 * T_quintic


def test_convergence_with_grid(mech):
    T = {n: time_optimal(SEG, mech, FMIN, FMAX, grid=n, verify=False).duration for n in (250, 500, 1000, 2000)}
    d = [abs(T[n] - T[2000]) for n in (250, 500, 1000)]
    assert d[0] > d[1] > d[2]
    assert d[2] < 2e-4 * T[2000]
    assert T[250] >= T[500] >= T[1000] >= T[2000]  # the interpolation scheme is conservative


def test_coefficients(mech):
    """tau = a u + b x + c with a = M q', b = M q'' + C(q, q') q', c = G (the model's separate functions),
    and against finite differences of the generalised forces along a timed motion."""
    s = np.linspace(0, 1, 9)
    dyn = path_dynamics(SPLINE, Mechanism("2R1T"), s)
    m2 = Mechanism("2R1T")
    M = m2.mass_matrix(dyn.q)
    assert np.allclose(dyn.a, np.einsum("nij,nj->ni", M, dyn.dq), atol=1e-12)
    assert np.allclose(dyn.c, m2.gravity(dyn.q), atol=1e-12)
    assert np.allclose(dyn.b, np.einsum("nij,nj->ni", M, dyn.ddq) + m2.coriolis(dyn.q, dyn.dq), atol=1e-12)
    # Finite differences: tau(q, q' sdot, q' u + q'' sdot^2) is affine in u and x = sdot^2
    u, sd = 0.7, 1.3
    tau = m2.inverse_dynamics(dyn.q, dyn.dq * sd, dyn.dq * u + dyn.ddq * sd**2)
    assert np.allclose(tau, dyn.a * u + dyn.b * sd**2 + dyn.c, atol=1e-12)
    h = 1e-5
    for k in (2, 5):
        ds = (m2.inverse_dynamics(SPLINE(s[k]), SPLINE.dq(s[k]) * np.sqrt(1 + h), SPLINE.ddq(s[k]) * (1 + h))
              - m2.inverse_dynamics(SPLINE(s[k]), SPLINE.dq(s[k]) * np.sqrt(1 - h), SPLINE.ddq(s[k]) * (1 - h)))
        assert np.allclose(ds / (2 * h), dyn.b[k], atol=1e-6)


def first_lp_infeasible(mech, path, s, lo, hi):
    q = path(s)
    J, G = mech.jacobian(q), mech.gravity(q)
    for k in range(len(s)):
        res = linprog(np.zeros(4), A_eq=J[k].T, b_eq=G[k], bounds=list(zip(lo, hi, strict=False)), method="highs")
        if res.status != 0:
            return k
    return None


def test_infeasible_static_load(mech):
    lo, hi = np.full(4, -2.31), np.full(4, 5.0)
    s = np.linspace(0, 1, 200)
    k = first_lp_infeasible(mech, SEG, s, lo, hi)
    assert k is not None and 0 < k < 199
    with pytest.raises(InfeasibleError) as exc:
        time_optimal(SEG, mech, lo, hi, grid=200)
    assert exc.value.s == pytest.approx(s[k]) and np.allclose(exc.value.pose, SEG(s[k]))
    assert "static load" in str(exc.value) and "s = " in str(exc.value)


def test_tight_bounds_fail_at_the_start(mech):
    """Bounds just around the static split at the start: the first gridpoints are infeasible."""
    J, G = mech.jacobian(SEG(0.0)), mech.gravity(SEG(0.0))
    F = np.linalg.lstsq(J.T, G, rcond=None)[0]
    with pytest.raises(InfeasibleError) as exc:
        time_optimal(SEG, mech, F - 1e-12, F + 1e-12, grid=50, verify=False)
    assert exc.value.s <= 1 / 49 + 1e-12


def test_cannot_leave_from_rest():
    """Rows that allow no acceleration at all (static load on the boundary, u = 0 forced): the motion
    cannot start, reported at s = 0 with the pose."""
    from rpm_casadi.topp.constraints import ForceRows
    from rpm_casadi.topp.dynamics import PathDynamics
    from rpm_casadi.topp.solve import _solve

    n = 11
    s = np.linspace(0, 1, n)
    q = SEG(s)
    z = np.zeros((n, 12))
    alpha = np.concatenate([np.ones((n, 6)), -np.ones((n, 6))], axis=1)
    rows = ForceRows(A=np.zeros((n, 12, 3)), alpha=alpha, beta=z, centre=z, half_width=z, static=z)
    dyn = PathDynamics(s=s, q=q, dq=q, ddq=q, a=q, b=q, c=q, J=np.zeros((n, 4, 3)), eval_time=0.0)
    with pytest.raises(InfeasibleError, match="cannot be left from rest") as exc:
        _solve(rows, 0.0, np.diff(s), np.full(n, np.inf), "interpolation", 1e12, dyn, Mechanism("1R2T"))
    assert exc.value.s == 0 and np.allclose(exc.value.pose, SEG(0.0))


def test_speed_bound(mech):
    free = time_optimal(SEG, mech, FMIN, FMAX, grid=200)
    traj = free.sample(2000)
    v_free = np.abs(np.einsum("nij,nj->ni", mech.jacobian(traj.q), traj.qd)).max(axis=0)
    vmax = 0.5 * v_free
    m = time_optimal(SEG, mech, FMIN, FMAX, vmax=vmax, grid=200)
    traj = m.sample(7 * 200 / m.duration)
    v = np.abs(np.einsum("nij,nj->ni", mech.jacobian(traj.q), traj.qd))
    assert np.all(v <= vmax * (1 + 1e-9))
    assert m.duration > free.duration
    assert m.speed_saturated.any() and exact_feasible(mech, traj, m.fmin, m.fmax).all_feasible


def test_shrink_keeps_forces_within_bounds(mech2):
    """On a coarse grid the forces between gridpoints exceed the bounds (more so with constraints only at
    interval starts); the solver shrinks the ranges until the exact split exists everywhere, and says so."""
    lo, hi = [-4, -4, -4, -1], [4, 4, 4, 1]
    for scheme in ("collocation", "interpolation"):
        raw = time_optimal(SPLINE, mech2, lo, hi, grid=25, scheme=scheme, verify=False)
        traj = raw.sample(20 * 25 / raw.duration)
        assert not exact_feasible(mech2, traj, raw.fmin, raw.fmax).all_feasible
        m = time_optimal(SPLINE, mech2, lo, hi, grid=25, scheme=scheme)
        assert m.shrink > 0 and m.iterations > 1 and m.max_excess <= 1e-9
        assert m.duration > raw.duration
        traj = m.sample(20 * 25 / m.duration)
        assert exact_feasible(mech2, traj, m.fmin, m.fmax).all_feasible


def test_saturated_actuators_are_at_bounds(topp):
    """Each gridpoint's saturated actuators are at a bound with the sddot of the interval that starts
    there or of the one that ends there (the interpolation scheme binds at either end)."""
    m, dyn = topp, topp.dynamics
    at_bound = np.zeros_like(m.saturated)
    for u in (np.append(m.u, m.u[-1]), np.insert(m.u, 0, m.u[0])):
        tau = dyn.a * u[:, None] + dyn.b * m.x[:, None] + dyn.c
        F = m.mechanism.distribute(dyn.q, dyn.dq * m.sdot_grid[:, None], dyn.dq * u[:, None] + dyn.ddq * m.x[:, None],
                                   split=ForceSplit("exact", fmin=FMIN, fmax=FMAX)).F
        assert np.allclose(np.einsum("nij,ni->nj", dyn.J, F), tau, atol=1e-9)
        at_bound |= np.minimum(np.abs(F - FMIN), np.abs(F - FMAX)) < 1e-4 * (FMAX - FMIN)
    assert m.saturated.any(axis=1).mean() > 0.9
    assert np.all(at_bound[m.saturated])
    spans = m.saturated_spans()
    assert spans and all(0 <= a <= 3 and t0 < t1 for a, t0, t1 in spans)
    # Bang-bang: some actuator is at a bound on (nearly) every interval, so the spans cover the motion.
    covered = np.zeros(len(m.u), dtype=bool)
    for _, t0, t1 in spans:
        covered |= (m.times[:-1] >= t0 - 1e-12) & (m.times[1:] <= t1 + 1e-12)
    assert np.array_equal(covered, m.saturated_intervals.any(axis=1)) and covered.mean() > 0.9
    mvc = m.sdot_mvc
    assert np.all(m.sdot_grid <= mvc * (1 + 1e-9))


def test_api_and_errors(mech, topp):
    import rpm_casadi as rc

    assert rc.time_optimal is time_optimal
    m = topp
    assert m.duration == pytest.approx(m.times[-1]) and m.s(0.0) == 0 and m.s(m.duration) == 1
    assert np.all(np.diff(m.s(np.linspace(0, m.duration, 100))) >= 0)
    assert m.sdot(m.duration / 2) > 0
    # a non-uniform grid (denser at the ends) gives the same duration to the discretisation error
    g = 0.5 - 0.5 * np.cos(np.linspace(0, np.pi, 300))
    assert time_optimal(SEG, mech, FMIN, FMAX, grid=g).duration == pytest.approx(m.duration, rel=1e-3)
    with pytest.raises(InputError, match="finite"):
        time_optimal(SEG, mech, -np.inf, 5.0, grid=50)
    with pytest.raises(InputError, match="mode"):
        time_optimal(SEG, "2R1T", FMIN, FMAX, grid=50)
    with pytest.raises(InputError):
        time_optimal(SEG, mech, FMIN, FMAX, grid=1)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_closed_form_lps_against_linprog(seed):
    """Each stage's 2-variable LPs (largest x of the controllable set, largest u forward) against linprog,
    on random rows with the static point (u, x) = (0, 0) feasible, one row bounding x alone and one
    with a tiny alpha."""
    from rpm_casadi.topp.reachability import StageRows, backward_pass, forward_pass, static_bounds

    rng = np.random.default_rng(seed)
    K, m = 60, 6
    aU, aL = rng.uniform(0.1, 2, (K, m)), -rng.uniform(0.1, 2, (K, m))
    bU, bL = rng.normal(size=(K, m)), rng.normal(size=(K, m))
    gU, gL = rng.uniform(0.0, 3, (K, m)), rng.uniform(0.0, 3, (K, m))
    aU[:, 0] = 0.0  # a bound on x alone
    bU[:, 0] = np.abs(bU[:, 0]) + 0.1
    aL[:, 1] = -1e-13  # nearly a bound on x alone
    idx = np.zeros((K, m), dtype=int)
    rows = StageRows(aU, bU, gU, idx, aL, bL, gL, idx)
    ds = rng.uniform(0.01, 0.05, K)
    cap = 1e3
    S = static_bounds(rows, ds, np.full(K, np.inf), cap)
    hi = backward_pass(rows, ds, S)
    x = forward_pass(rows, ds, hi)
    A_rows = lambda k: np.r_[np.c_[aU[k], bU[k]], np.c_[aL[k], bL[k]]]  # noqa: E731
    b_rows = lambda k: np.r_[gU[k], gL[k]]  # noqa: E731
    for k in range(K):
        # S_k: max x s.t. rows, x + 2 ds u >= 0, 0 <= x <= cap
        A = np.r_[A_rows(k), [[-2 * ds[k], -1.0]]]
        res = linprog([0, -1], A_ub=A, b_ub=np.r_[b_rows(k), 0.0], bounds=[(None, None), (0, cap)], method="highs")
        assert res.status == 0 and -res.fun == pytest.approx(S[k], rel=1e-9, abs=1e-9)
        # hi_k: also x + 2 ds u <= hi_{k+1}
        A2 = np.r_[A, [[2 * ds[k], 1.0]]]
        res = linprog([0, -1], A_ub=A2, b_ub=np.r_[b_rows(k), 0.0, hi[k + 1]], bounds=[(None, None), (0, cap)],
                      method="highs")
        assert res.status == 0 and -res.fun == pytest.approx(hi[k], rel=1e-9, abs=1e-9)
        # forward: largest u at x_k with x_k + 2 ds u in [0, hi_{k+1}]
        res = linprog([-1], A_ub=np.r_[A_rows(k)[:, :1], [[-2 * ds[k]], [2 * ds[k]]]],
                      b_ub=np.r_[b_rows(k) - A_rows(k)[:, 1] * x[k], x[k], hi[k + 1] - x[k]],
                      bounds=[(None, None)], method="highs")
        assert res.status == 0
        assert x[k] + 2 * ds[k] * (-res.fun) == pytest.approx(x[k + 1], rel=1e-9, abs=1e-9)
    assert hi[-1] == 0 and x[-1] == 0 and x[0] == 0
