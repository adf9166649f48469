"""The compiled reachability kernel against the numpy passes, and the verification between gridpoints."""

import numpy as np
import pytest

from rpm_casadi import ForceSplit, Mechanism
from rpm_casadi.codegen.build import find_compiler
from rpm_casadi.topp import time_optimal
from rpm_casadi.topp.constraints import ForceConstraint
from rpm_casadi.topp.kernel import reach_kernel, solve_force, solve_stages
from rpm_casadi.topp.reachability import stage_rows
from rpm_casadi.topp.solve import _force_excess, _quadratic_min
from rpm_casadi.trajectories import SplinePath
from rpm_casadi.trajectories.laws import PhasePlaneLaw

SPLINE = SplinePath([[0.0, 0.0, 0.23], [0.08, 0.06, 0.24], [0.17, 0.17, 0.25]], mode="2R1T")
SPLIT = ForceSplit("exact", fmin=[-4, -4, -4, -1], fmax=[4, 4, 4, 1])


def random_problem(rng, trial):
    """Random stages: 12 force rows in opposite pairs (some alphas zero, some gammas zero), optional general rows."""
    K = int(rng.integers(3, 120))
    alpha, beta = rng.normal(size=(K + 1, 6)), rng.normal(size=(K + 1, 6)) * rng.uniform(0.1, 3)
    if trial % 3 == 0:
        alpha[rng.uniform(size=alpha.shape) < 0.1] = 0.0
    alpha, beta = np.concatenate([alpha, -alpha], 1), np.concatenate([beta, -beta], 1)
    gamma = rng.uniform(0.0, 2.0, size=(K + 1, 12)) * (rng.uniform(size=(K + 1, 12)) > 0.05)
    ds = np.diff(np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0.0, 1.0, K - 1)])))
    x_speed = np.where(rng.uniform(size=K) < 0.2, rng.uniform(0.0, 5.0, K), np.inf)
    general = None
    if trial % 2:
        general = (rng.normal(size=(K + 1, 3)), rng.uniform(0, 1, size=(K + 1, 3)), rng.uniform(0.5, 2, (K + 1, 3)))
    return (alpha, beta, gamma), ds, x_speed, general


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_c_kernel_equals_numpy_on_random_stages(rng):
    """The C passes (from the stages' rows, and from the force rows alone) give the numpy passes' S, hi and x
    to the last bit (1e-15 relative allowed: the C skips the numpy pruning of lines that are never lowest)."""
    assert reach_kernel(True) is not None
    moved = 0
    for trial in range(80):
        force, ds, xs, general = random_problem(rng, trial)
        scheme = "interpolation" if trial % 4 else "collocation"
        if general is None:
            ref = solve_force(force, ds, xs, scheme=scheme, x_cap=1e12, compiled=False)
            out = solve_force(force, ds, xs, scheme=scheme, x_cap=1e12, compiled=True)
        else:
            st = stage_rows(force, ds, scheme=scheme, general=general)
            ref = solve_stages(st, ds, xs, x_cap=1e12, compiled=False)
            out = solve_stages(st, ds, xs, x_cap=1e12, compiled=True)
        for a, b in zip(ref, out, strict=True):
            assert a.shape == b.shape
            np.testing.assert_allclose(b, a, rtol=1e-15, atol=0.0)
        moved += ref[0].max() > 0
    assert moved > 60  # the random problems do move


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_c_forward_pass_on_lines_equals_numpy(rng):
    """rpm_reach_forward (retime's forward pass on the plan's cached lines, from any stage) against the numpy
    forward pass on the remaining stages: equal to the last bit (1e-15 relative allowed)."""
    from rpm_casadi.topp.kernel import forward_from
    from rpm_casadi.topp.reachability import (
        StageRows,
        backward_pass,
        forward_lines,
        forward_pass,
        forward_sweep,
        static_bounds,
    )

    moved = 0
    for trial in range(40):
        force, ds, xs, general = random_problem(rng, trial)
        st = stage_rows(force, ds, scheme="interpolation" if trial % 4 else "collocation", general=general)
        hi = backward_pass(st, ds, static_bounds(st, ds, xs, x_cap=1e12), x_end=0.0)
        lines = forward_lines(st, ds, hi)
        for j in {0, int(rng.integers(0, len(ds))), len(ds) - 1}:
            x0 = float(rng.uniform(0.0, 1.0) * hi[j])
            tail = StageRows(*(v[j:] for v in (st.aU, st.bU, st.gU, st.iU, st.aL, st.bL, st.gL, st.iL)))
            ref = forward_pass(tail, ds[j:], hi[j:], x_start=x0)
            assert np.array_equal(forward_sweep(lines, x_start=x0, start=j), ref)
            out = forward_from(lines, x_start=x0, start=j, compiled=True)
            assert out.shape == ref.shape
            np.testing.assert_allclose(out, ref, rtol=1e-15, atol=0.0)
            moved += ref[1:].max(initial=0.0) > 0
    assert moved > 40


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_c_force_excess_equals_numpy(rng):
    """rpm_force_excess (the verification's force excess) against the numpy code of _force_excess on random rows,
    degenerate facets (tiny half-widths) and violations included: equal to the last bit (1e-15 relative)."""
    from rpm_casadi.topp.constraints import ForceRows
    from rpm_casadi.topp.kernel import force_excess
    from rpm_casadi.topp.solve import _relative_slack

    positive = 0
    for trial in range(40):
        K = int(rng.integers(2, 80))

        def rows(n):
            h = rng.uniform(0.1, 2.0, (n, 6)) * (rng.uniform(size=(n, 6)) > 0.1)
            a, b, p = rng.normal(size=(n, 6)), rng.normal(size=(n, 6)), rng.normal(size=(n, 6)) * 0.3
            def two(v):
                return np.concatenate([v, -v], axis=1)

            return ForceRows(A=np.zeros((n, 12, 3)), alpha=two(a), beta=two(b), centre=two(p),
                             half_width=np.concatenate([h, h], axis=1), static=np.zeros((n, 12)))

        ends, mids = rows(K + 1), rows(K)
        x, u = rng.uniform(0.0, 1.0, K + 1) * (trial % 3 > 0), rng.normal(size=K) * 0.5
        xm = np.maximum(0.5 * (x[:-1] + x[1:]) + rng.normal(size=K) * 0.01, 0.0)
        um = u
        g, gm = ends.gamma(0.0), mids.gamma(0.0)
        r0 = _relative_slack(ends, g, slice(None, -1), x[:-1], u)
        r1 = _relative_slack(ends, g, slice(1, None), x[1:], u)
        rm = _relative_slack(mids, gm, slice(None), xm, um)
        ref = float(max(-_quadratic_min(r0, rm, r1).min(), 0.0))
        out = force_excess((ends.alpha, ends.beta, g, ends.half_width), (mids.alpha, mids.beta, gm, mids.half_width),
                           x=x, u=u, xm=xm, um=um, compiled=True)
        assert out is not None
        np.testing.assert_allclose(out, ref, rtol=1e-15, atol=0.0)
        positive += ref > 0
    assert positive > 20
    assert force_excess((ends.alpha,), (mids.alpha,), x=x, u=u, xm=xm, um=um, compiled=False) is None


def test_no_kernel_when_compiling_is_off(monkeypatch):
    monkeypatch.setenv("RPM_CASADI_COMPILE", "0")
    assert reach_kernel(None) is None and reach_kernel(False) is None


def test_quadratic_min(rng):
    """The smallest value on [0, 1] of the quadratic through three values, against a dense evaluation."""
    r0, rm, r1 = rng.normal(size=(3, 200))
    t = np.linspace(0.0, 1.0, 4001)[:, None]
    p = r0 * (1 - t) * (1 - 2 * t) + 4 * rm * t * (1 - t) + r1 * t * (2 * t - 1)
    np.testing.assert_allclose(_quadratic_min(r0, rm, r1), p.min(axis=0), atol=1e-6)


def test_verification_reports_a_real_violation():
    """A law 30 % too fast breaks the bounds between (and at) the gridpoints: the measured excess e is the
    fraction by which the force ranges must grow about their centres for the exact split to exist, checked on
    a dense sampling with the exact split itself: widened by 1.02 e it exists everywhere, by 0.9 e not."""
    mech = Mechanism("2R1T")
    m = time_optimal(SPLINE, mech, split=SPLIT, grid=40, verify=False)
    rows = ForceConstraint(SPLIT.lower, SPLIT.upper).rows(m.dynamics)
    law = PhasePlaneLaw(m.gridpoints, 1.3 * m.x)
    e = _force_excess(SPLINE, mech, law, rows, SPLIT)
    assert e > 0.01
    s = np.linspace(0.0, 1.0, 40 * 30 + 1)
    x, u = law.at_s(s)
    q, dq, ddq = SPLINE.derivatives(s)
    qd, qdd = dq * np.sqrt(x)[:, None], dq * u[:, None] + ddq * x[:, None]
    mid, half = 0.5 * (SPLIT.lower + SPLIT.upper), 0.5 * (SPLIT.upper - SPLIT.lower)

    def feasible(grow):
        split = ForceSplit("exact", fmin=mid - grow * half, fmax=mid + grow * half)
        return mech.distribute(q, qd, qdd, split=split).feasible

    assert feasible(1 + 1.02 * e).all()
    assert not feasible(1 + 0.9 * e).all()
    # and the law the solver verifies is within the bounds: no excess beyond rounding after its shrink
    v = time_optimal(SPLINE, mech, split=SPLIT, grid=40)
    assert v.shrink > 0 and v.max_excess <= 1e-9
    assert _force_excess(SPLINE, mech, v.law, rows, SPLIT) <= 1e-9
