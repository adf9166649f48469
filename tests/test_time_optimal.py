"""Time-optimal motion along a path: feasibility between gridpoints, optimality, convergence, errors."""

import numpy as np
import pytest
from scipy.optimize import linprog

from rpm_casadi import ForceSplit, InfeasibleError, InputError, Mechanism
from rpm_casadi.topp import ActuatorSpeed, path_dynamics, time_optimal
from rpm_casadi.trajectories import PAPER_POSES, Motion, QuinticLaw, SegmentPath, SplinePath, TimeLaw

FMIN, FMAX = -5.0, 5.0
SPLIT = ForceSplit("exact", fmin=FMIN, fmax=FMAX)


def bounds(lo, hi):
    return ForceSplit("exact", fmin=lo, fmax=hi)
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
    return time_optimal(SEG, mech, split=SPLIT, grid=300)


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
    wide = bounds([-4, -4, -4, -1], [4, 4, 4, 1])
    m = topp if case == "segment" else time_optimal(SPLINE, mech2, split=wide, grid=250)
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
    T = {n: time_optimal(SEG, mech, split=SPLIT, grid=n, verify=False).duration for n in (250, 500, 1000, 2000)}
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
        time_optimal(SEG, mech, split=bounds(lo, hi), grid=200)
    assert exc.value.s == pytest.approx(s[k]) and np.allclose(exc.value.pose, SEG(s[k]))
    assert "static load" in str(exc.value) and "s = " in str(exc.value)


def test_tight_bounds_fail_at_the_start(mech):
    """Bounds just around the static split at the start: the first gridpoints are infeasible."""
    J, G = mech.jacobian(SEG(0.0)), mech.gravity(SEG(0.0))
    F = np.linalg.lstsq(J.T, G, rcond=None)[0]
    with pytest.raises(InfeasibleError) as exc:
        time_optimal(SEG, mech, split=bounds(F - 1e-12, F + 1e-12), grid=50, verify=False)
    assert exc.value.s <= 1 / 49 + 1e-12


def test_cannot_leave_from_rest(mech):
    """A row that allows no acceleration at all (u <= 0 everywhere, rest admissible): the motion cannot start,
    reported at s = 0 with the pose, as an InfeasibleError at every grid."""
    from rpm_casadi.topp import PathConstraint

    def no_push(s, q, dq, ddq):
        return np.ones(len(s)), np.zeros(len(s)), np.zeros(len(s))

    for grid in (3, 11, 200):
        with pytest.raises(InfeasibleError, match="cannot be left from rest") as exc:
            time_optimal(SEG, mech, split=SPLIT, constraints=[PathConstraint(no_push)], grid=grid)
        assert exc.value.s == 0 and np.allclose(exc.value.pose, SEG(0.0))


def test_speed_bound(mech):
    free = time_optimal(SEG, mech, split=SPLIT, grid=200)
    traj = free.sample(2000)
    v_free = np.abs(np.einsum("nij,nj->ni", mech.jacobian(traj.q), traj.qd)).max(axis=0)
    vmax = 0.5 * v_free
    m = time_optimal(SEG, mech, split=SPLIT, constraints=[ActuatorSpeed(vmax)], grid=200)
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
        raw = time_optimal(SPLINE, mech2, split=bounds(lo, hi), grid=25, scheme=scheme, verify=False)
        traj = raw.sample(20 * 25 / raw.duration)
        assert not exact_feasible(mech2, traj, raw.fmin, raw.fmax).all_feasible
        m = time_optimal(SPLINE, mech2, split=bounds(lo, hi), grid=25, scheme=scheme)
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
    assert time_optimal(SEG, mech, split=SPLIT, grid=g).duration == pytest.approx(m.duration, rel=1e-3)
    with pytest.raises(InputError, match="finite"):
        time_optimal(SEG, mech, split=bounds(-np.inf, 5.0), grid=50)
    with pytest.raises(InputError, match="mode"):
        time_optimal(SEG, "2R1T", split=SPLIT, grid=50)
    with pytest.raises(InputError):
        time_optimal(SEG, mech, split=SPLIT, grid=1)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_closed_form_lps_against_linprog(seed):
    """Each stage's 2-variable LPs (largest x of the controllable set, largest u forward) against linprog,
    on random rows with the static point (u, x) = (0, 0) feasible, one row bounding x alone and one
    with a tiny alpha."""
    from rpm_casadi.topp.reachability import StageRows, backward_pass, forward_pass, static_bounds

    rng = np.random.default_rng(seed)
    K, m = 30, 6  # (every stage has the special rows: 90 stages over the seeds, 270 LPs against linprog)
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
    S = static_bounds(rows, ds, np.full(K, np.inf), x_cap=cap)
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


# -- composable constraints ------------------------------------------------------------------------

def second_difference(y, dt):
    """Central second differences of samples y (N, m) at spacing dt: (N - 2, m)."""
    return (y[2:] - 2 * y[1:-1] + y[:-2]) / dt**2


@pytest.fixture(scope="module")
def free_200(mech):
    return time_optimal(SEG, mech, split=SPLIT, grid=200)


def test_actuator_acceleration_resampled_at_20_khz(mech, free_200):
    """|d_i''| <= amax_i checked at 20 kHz by finite differences of the inverse kinematics (not the model's
    Jacobian), with a bound that the unconstrained motion breaks."""
    from rpm_casadi.topp import ActuatorAcceleration

    rate = 20_000.0
    tr = free_200.sample(rate)
    acc_free = np.abs(second_difference(mech.ik(tr.q), np.diff(tr.t)[0])).max(axis=0)
    amax = 0.4 * acc_free
    m = time_optimal(SEG, mech, split=SPLIT, constraints=[ActuatorAcceleration(amax)], grid=200)
    tr = m.sample(rate)
    dt = np.diff(tr.t)
    assert np.allclose(dt, dt[0], rtol=1e-9)
    acc = np.abs(second_difference(mech.ik(tr.q), dt[0]))
    assert np.all(acc <= amax * (1 + 1e-3))  # the differences' own error is far below 1e-3
    assert np.any(acc.max(axis=0) >= amax * (1 - 1e-2))  # active: the bound is what limits the motion
    assert m.duration > free_200.duration
    assert exact_feasible(mech, tr, FMIN, FMAX).all_feasible


def test_path_constraint_reproducing_actuator_speed_gives_the_same_duration(mech, free_200):
    from rpm_casadi.topp import PathConstraint

    tr = free_200.sample(5000)
    vmax = 0.5 * np.abs(np.einsum("nij,nj->ni", mech.jacobian(tr.q), tr.qd)).max(axis=0)

    def speed_rows(s, q, dq, ddq):  # (J q')_i^2 x <= vmax_i^2, from the model's Jacobian at the given poses
        v = np.einsum("nij,nj->ni", mech.jacobian(q), dq)
        return np.zeros_like(v), v * v, np.broadcast_to(vmax**2, v.shape)

    a = time_optimal(SEG, mech, split=SPLIT, constraints=[ActuatorSpeed(vmax)], grid=200)
    b = time_optimal(SEG, mech, split=SPLIT, constraints=[PathConstraint(speed_rows, name="my speed")], grid=200)
    assert b.duration == pytest.approx(a.duration, rel=1e-9)
    assert a.duration > free_200.duration


def test_platform_speed_met_with_equality_and_never_exceeded(mech, free_200):
    from rpm_casadi.topp import PlatformSpeed

    tr = free_200.sample(5000)
    vmax = 0.6 * np.abs(tr.qd).max(axis=0)
    c = PlatformSpeed(vmax)
    m = time_optimal(SEG, mech, split=SPLIT, constraints=[c], grid=300)
    tr = m.sample(20_000)
    qd = np.abs(tr.qd)
    assert np.all(qd <= vmax * (1 + 1e-9))
    assert np.any(np.isclose(qd.max(axis=0), vmax, rtol=1e-6))  # equality somewhere
    # mean rates from the sampled poses agree: the motion, not only its derivative, keeps to the bound
    assert np.all(np.abs(np.diff(tr.q, axis=0) / np.diff(tr.t)[:, None]) <= vmax * (1 + 1e-6))
    assert m.active(c).any() and m.duration > free_200.duration


def test_general_rows_acceleration_and_speed_coupled(mech, free_200):
    """A user's row with u and x in it: |sddot| <= k and a speed-dependent row sddot + x <= c."""
    from rpm_casadi.topp import PathConstraint

    umax = 0.3 * np.abs(free_200.u).max()

    def rows(s, q, dq, ddq):
        one, zero = np.ones((len(s), 1)), np.zeros((len(s), 1))
        return np.hstack([one, -one]), np.hstack([zero, zero]), np.hstack([one, one]) * umax

    m = time_optimal(SEG, mech, split=SPLIT, constraints=[PathConstraint(rows)], grid=200)
    t = np.linspace(0, m.duration, 20_001)
    assert np.all(np.abs(m.sddot(t)) <= umax * (1 + 1e-9))
    assert np.isclose(np.abs(m.u).max(), umax, rtol=1e-9)
    # with only |sddot| <= umax binding (the forces are far from theirs), the law is the bang-bang of a double
    # integrator over s = 0..1: T = 2 / sqrt(umax), to the grid's discretisation
    assert not m.saturated_intervals.any()
    assert m.duration == pytest.approx(2 / np.sqrt(umax), rel=1e-4) and m.duration >= 2 / np.sqrt(umax) * (1 - 1e-12)


def test_constraint_errors(mech):
    from rpm_casadi.topp import ActuatorAcceleration, PathConstraint, PlatformSpeed

    with pytest.raises(InputError, match="Constraint objects"):
        time_optimal(SEG, mech, split=SPLIT, constraints=[object()], grid=20)
    with pytest.raises(InputError, match="positive"):
        ActuatorAcceleration([1.0, -1.0, 1.0, 1.0])
    with pytest.raises(InputError, match="3"):
        PlatformSpeed([1.0, 1.0])
    bad_shape = PathConstraint(lambda s, q, dq, ddq: (np.ones((2, 1)), np.ones((2, 1)), np.ones((2, 1))))
    with pytest.raises(InputError, match="shape"):
        time_optimal(SEG, mech, split=SPLIT, constraints=[bad_shape], grid=20)
    negative = PathConstraint(lambda s, q, dq, ddq: (np.zeros(len(s)), np.zeros(len(s)), s - 0.5), name="late start")
    with pytest.raises(InfeasibleError, match="late start constraint excludes rest") as exc:
        time_optimal(SEG, mech, split=SPLIT, constraints=[negative], grid=21)
    assert exc.value.s == 0.0
    with pytest.raises(InputError, match="finite force bounds"):
        time_optimal(SEG, mech, split="exact", grid=20)
    with pytest.raises(TypeError):
        time_optimal(SEG, mech, FMIN, FMAX)  # type: ignore[misc]


def test_numerically_infinite_bounds_are_refused_clearly(mech):
    with pytest.raises(InputError, match="finite force bounds"):
        time_optimal(SEG, mech, split=bounds(-1e300, 1e300), grid=20)


@pytest.mark.parametrize("method", ["pinv", "zero-reaction"])
def test_a_split_that_ignores_its_bounds_is_refused(mech, method):
    """pinv and zero-reaction forces do not depend on the bounds: a motion planned for some split within
    them would have forces outside (3.7 N against 3 N on the paper segment, seen before the check)."""
    with pytest.raises(InputError, match=f"{method}.*ignores the force bounds"):
        time_optimal(SEG, mech, split=ForceSplit(method, fmin=-3, fmax=3), grid=20)


def test_a_split_with_drives_goes_to_the_drive_planner(mech):
    """time_optimal bounds fmin..fmax only: drives= in the split would be ignored, so it is refused and
    the message names drive_time_optimal, which honours it."""
    from rpm_casadi.drives import example_drives
    from rpm_casadi.topp import drive_time_optimal

    split = ForceSplit("exact", fmin=-1000, fmax=1000, drives=example_drives())
    with pytest.raises(InputError, match="drive_time_optimal"):
        time_optimal(SEG, mech, split=split, grid=20)
    assert drive_time_optimal(SEG, mech, split.drives, split=split, grid=20).motion.duration > 0


# -- grids -----------------------------------------------------------------------------------------

def test_grid_range_is_checked_before_work(mech):
    from rpm_casadi.topp import MAX_GRID, MIN_GRID

    assert MIN_GRID == 3
    with pytest.raises(InputError, match="at least 3 gridpoints"):
        time_optimal(SEG, mech, split=SPLIT, grid=2)
    with pytest.raises(InputError, match=f"at most {MAX_GRID}"):
        time_optimal(SEG, mech, split=SPLIT, grid=100_000_000)  # refused at once, nothing allocated
    with pytest.raises(InputError, match="at least 3"):
        time_optimal(SEG, mech, split=SPLIT, grid=[0.0, 1.0])


@pytest.mark.parametrize("case", ["segment", "spline"])
def test_no_grid_reports_infeasible_what_a_finer_grid_solves(case, mech, mech2):
    """Every grid from the coarsest accepted up gives a motion (or, where shrinking for the excess between
    coarse gridpoints fails, a SolverError that asks for more gridpoints): never an InfeasibleError."""
    from rpm_casadi import SolverError

    path, m, split = (SEG, mech, bounds(-3, 3)) if case == "segment" else (
        SPLINE, mech2, bounds([-4, -4, -4, -1], [4, 4, 4, 1]))
    fine = time_optimal(path, m, split=split, grid=1000)
    solved = 0
    for grid in [*range(3, 16), 20, 30, 50, 80]:
        try:
            r = time_optimal(path, m, split=split, grid=grid)
        except SolverError as exc:
            assert "too coarse" in str(exc) or "more gridpoints" in str(exc)
            continue
        solved += 1
        # a coarse grid is slower than a fine one (its constraints are as strict, its law coarser), never faster
        # by more than the discretisation error
        assert r.duration > 0.98 * fine.duration
    assert solved >= 10


def test_progress_and_motion_protocol(mech):
    import rpm_casadi as rc

    m = time_optimal(SEG, mech, split=SPLIT, grid=50, progress=True, t0=0.5)  # no terminal: no bar, same result
    assert isinstance(m, rc.MotionLike) and m.mode.name == "1R2T" and m.t_end == pytest.approx(0.5 + m.duration)
    assert m.split == SPLIT and m.split.method == "exact"
    tr = m.sample(2000.0)
    assert isinstance(tr, rc.Trajectory) and tr.t[0] == 0.5 and tr.t[-1] == pytest.approx(m.t_end)
    q, qd, qdd = m.evaluate([0.5, m.t_end])
    assert np.allclose(q, SEG(np.array([0.0, 1.0]))) and np.allclose(qd, 0)
    second = time_optimal(SplinePath([[0.0, 0.0, 0.23], [0.1, 0.1, 0.25]], mode="2R1T"), "2R1T", split=SPLIT,
                          grid=50, t0=m.t_end)
    sc = rc.Scenario([m, second])
    assert sc.modes == ["1R2T", "2R1T"] and sc.duration == pytest.approx(m.duration + second.duration)
    assert [t.mode.name for t in sc.sample(500.0)] == ["1R2T", "2R1T"]
