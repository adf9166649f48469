"""Drive-aware time-optimal motion: topp.DriveLimits and topp.drive_time_optimal.

Checked against independent computations: today's force law (ideal drives), one large LP over
the whole grid (scipy's linprog, inertia and Coulomb only), and an LP per sample of a 20 kHz
resampling in motor-torque variables.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from rpm_casadi import ForceSplit, Mechanism, time_optimal
from rpm_casadi.drives import Drive, Drives
from rpm_casadi.errors import InputError
from rpm_casadi.topp import DriveLimits, actuator_accelerations, drive_time_optimal, path_dynamics
from rpm_casadi.topp.drive_limits import UNBOUNDED_FORCE
from rpm_casadi.trajectories import PAPER_POSES, SegmentPath

SEG = SegmentPath(*PAPER_POSES["1R2T"], mode="1R2T")
BIG = ForceSplit("exact", fmin=-UNBOUNDED_FORCE, fmax=UNBOUNDED_FORCE)


def _weak() -> Drives:
    """Drives weak and slow enough that the falling envelope, the speed limit and the friction all matter."""
    kw = dict(efficiency=0.9, rotor_inertia=2e-5, viscous=3e-4, coulomb=0.02, peak_torque=0.3, rated_torque=0.2,
              max_speed=150.0, corner_speed=40.0)
    sl = Drive(ratio=628.3, **kw)  # type: ignore[arg-type]
    return Drives([sl, sl, sl, Drive(ratio=20.0, **kw)])  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def mech() -> Mechanism:
    return Mechanism("1R2T")


@pytest.fixture(scope="module")
def weak(mech: Mechanism):  # type: ignore[no-untyped-def]
    return drive_time_optimal(SEG, mech, _weak(), grid=300)


def test_ideal_drives_are_todays_law(mech: Mechanism) -> None:
    P = 3.0
    ideal = Drive(ratio=1.0, efficiency=1.0, rotor_inertia=0.0, viscous=0.0, coulomb=0.0, peak_torque=P,
                  rated_torque=P, max_speed=1e9)
    ref = time_optimal(SEG, mech, split=ForceSplit("exact", fmin=-P, fmax=P), grid=200)
    got = drive_time_optimal(SEG, mech, Drives([ideal] * 4), grid=200)
    assert got.motion.duration == pytest.approx(ref.duration, rel=1e-9)
    np.testing.assert_allclose(got.motion.x, ref.x, rtol=1e-8, atol=1e-10 * ref.x.max())


def test_inertia_and_coulomb_against_one_lp(mech: Mechanism) -> None:
    """Without viscous friction and falling envelope the rows are exact: the profile is the largest one
    the interpolation scheme admits, found here by one LP over every gridpoint (F free per point)."""
    kw = dict(efficiency=0.8, viscous=0.0, coulomb=0.03, peak_torque=0.4, rated_torque=0.2, max_speed=400.0)
    d = Drives([Drive(ratio=628.3, rotor_inertia=3e-5, **kw), Drive(ratio=500.0, rotor_inertia=1e-5, **kw),  # type: ignore[arg-type]
                Drive(ratio=628.3, rotor_inertia=2e-5, **kw), Drive(ratio=20.0, rotor_inertia=2e-5, **kw)])  # type: ignore[arg-type]
    K = 30
    s = np.linspace(0.0, 1.0, K + 1)
    got = time_optimal(SEG, mech, split=BIG, constraints=[DriveLimits(d)], grid=s, verify=False)
    dyn = path_dynamics(SEG, mech, s)
    d1 = np.einsum("nij,nj->ni", dyn.J, dyn.dq)
    d2 = actuator_accelerations(mech, dyn.q, qd=dyn.dq, qdd=dyn.ddq)
    rho = d.r * d.eta
    ds = np.diff(s)
    # variables: x_0..x_K, then per (interval k, end e, coulomb on/off) a force F (4)
    cases = [(k, e, True) for k in range(K) for e in (0, 1)] + [(0, 0, False), (K - 1, 1, False)]
    nx = K + 1
    nv = nx + 4 * len(cases)
    A_eq, b_eq, A_ub, b_ub = [], [], [], []
    for j, (k, e, coul) in enumerate(cases):
        p = k + e
        ucoef = np.zeros(nx)
        ucoef[k + 1], ucoef[k] = 1 / (2 * ds[k]), -1 / (2 * ds[k])  # u_k = (x_{k+1} - x_k) / (2 ds)
        xcoef = np.zeros(nx)
        xcoef[p] = 1.0
        f = slice(nx + 4 * j, nx + 4 * j + 4)
        for r in range(3):  # J^T F - a u - b x = c
            row = np.zeros(nv)
            row[f] = dyn.J[p][:, r]
            row[:nx] -= dyn.a[p, r] * ucoef + dyn.b[p, r] * xcoef
            A_eq.append(row)
            b_eq.append(dyn.c[p, r])
        for i in range(4):  # +-(F / rho + Jm r (d' u + d'' x) + c sign(d')) <= P
            row = np.zeros(nv)
            row[nx + 4 * j + i] = 1 / rho[i]
            row[:nx] += d.Jm[i] * d.r[i] * (d1[p, i] * ucoef + d2[p, i] * xcoef)
            cf = d.c[i] * np.sign(d1[p, i]) if coul else 0.0
            A_ub += [row, -row]
            b_ub += [d.peak[i] - cf, d.peak[i] + cf]
    for p in range(nx):  # (r d')^2 x <= w_max^2
        for i in range(4):
            row = np.zeros(nv)
            row[p] = (d.r[i] * d1[p, i]) ** 2
            A_ub.append(row)
            b_ub.append(d.w_max[i] ** 2)
    c = np.zeros(nv)
    c[:nx] = -1.0
    bounds = [(0.0, 0.0)] + [(0.0, None)] * (K - 1) + [(0.0, 0.0)] + [(None, None)] * (nv - nx)
    res = linprog(c, A_ub=np.array(A_ub), b_ub=b_ub, A_eq=np.array(A_eq), b_eq=b_eq, bounds=bounds, method="highs")
    assert res.status == 0
    np.testing.assert_allclose(got.x, res.x[:nx], rtol=1e-6, atol=1e-7 * res.x[:nx].max())


def test_every_20khz_sample_within_the_envelope(mech: Mechanism, weak) -> None:  # type: ignore[no-untyped-def]
    d = _weak()
    m = weak.motion
    tr = m.sample(20000)
    st = mech.state(tr.q, tr.qd, tr.qdd, base=False)
    v = np.einsum("nij,nj->ni", st.J, tr.qd)
    acc = actuator_accelerations(mech, tr.q, qd=tr.qd, qdd=tr.qdd)
    w = d.r * v
    assert np.all(np.abs(w) <= d.w_max * (1 + 1e-9))
    # the envelope by hand: 0.3 N m to 40 rad/s, falling linearly to 0 at 150
    E = np.where(np.abs(w) <= 40.0, 0.3, 0.3 * (150.0 - np.abs(w)) / 110.0)
    assert np.any(np.abs(w) > 40.0)  # the falling part is reached
    m_fric = d.Jm * d.r * acc + d.b * w + d.c * np.sign(w)
    rho = d.r * d.eta
    tol = 1e-7 * 0.3
    # Some motor torques tm within +-E give J^T (rho (tm - m)) = tau: A tm = b, A = J^T diag(rho) (3 x 4).
    A = np.transpose(st.J, (0, 2, 1)) * rho[None, None, :]
    b = st.tau + np.einsum("nij,nj->ni", A, m_fric)
    # Every sample: the solutions form the line tm0 + t n (n spans the null space of A); it meets the box
    # iff the intervals of t that keep each tm_i within +-E_i overlap.
    tm0 = np.einsum("nij,nj->ni", np.linalg.pinv(A), b)
    n = np.linalg.svd(A)[2][:, -1, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        ta, tb = (-E - tol - tm0) / n, (E + tol - tm0) / n
    lo_t = np.max(np.where(np.abs(n) > 1e-14, np.minimum(ta, tb), -np.inf), axis=1)
    hi_t = np.min(np.where(np.abs(n) > 1e-14, np.maximum(ta, tb), np.inf), axis=1)
    bad = np.flatnonzero(lo_t > hi_t + 1e-12 * np.maximum(1.0, np.abs(hi_t)))
    assert bad.size == 0, f"{bad.size} samples outside the drive envelope, first at t = {tr.t[bad[0]]:.6g} s"
    # And an LP (scipy's HiGHS) at 200 of them, spread over the motion.
    for k in np.linspace(0, len(tr.t) - 1, 200).astype(int):
        res = linprog(np.zeros(4), A_eq=A[k], b_eq=b[k], bounds=list(zip(-E[k] - tol, E[k] + tol, strict=True)),
                      method="highs")
        assert res.status == 0, f"sample {k} at t = {tr.t[k]:.6g} s outside the drive envelope (LP)"


def test_iteration_from_the_feasible_side(mech: Mechanism, weak) -> None:  # type: ignore[no-untyped-def]
    """Durations fall monotonically from the second solve on and converge; the limit is tight: at some
    gridpoint the exact drive condition is active; and it lies between the optimistic drives (no viscous
    friction, no falling envelope: a relaxation) and the first, most conservative solve."""
    T = np.array(weak.durations)
    assert weak.converged and len(T) >= 3
    assert np.all(np.diff(T[1:]) <= 1e-12 * T[0])
    assert abs(T[-1] - T[-2]) <= 1e-4 * T[-1]
    d = _weak()
    opt = Drives([Drive(ratio=x.ratio, efficiency=x.efficiency, rotor_inertia=x.rotor_inertia, viscous=0.0,
                        coulomb=x.coulomb, peak_torque=x.peak_torque, rated_torque=x.rated_torque,
                        max_speed=x.max_speed) for x in d.drives])
    relaxed = drive_time_optimal(SEG, mech, opt, grid=300).motion.duration
    assert relaxed < T[-1] < T[0]
    m = weak.motion
    from rpm_casadi.topp.solve import _samples
    smp = _samples(SEG, mech, m.law, 1, 0, len(m.x) - 1)
    assert -1e-3 < DriveLimits(d).excess(smp) <= 1e-9


def test_fmin_fmax_hold_as_well(mech: Mechanism, weak) -> None:  # type: ignore[no-untyped-def]
    box = ForceSplit("exact", fmin=-3.0, fmax=3.0)
    forces = time_optimal(SEG, mech, split=box, grid=300)
    both = drive_time_optimal(SEG, mech, _weak(), split=box, grid=300).motion
    # both limits bind on this path: slower than either alone, and verified between the gridpoints
    assert both.duration > max(forces.duration, weak.motion.duration) * (1 + 1e-3)
    assert both.max_excess is not None and both.max_excess <= 1e-9
    assert np.all(both.split.lower == -3.0) and np.all(both.split.upper == 3.0)


def test_bad_input(mech: Mechanism) -> None:
    with pytest.raises(InputError, match="Drives"):
        DriveLimits("drives")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="iterations"):
        drive_time_optimal(SEG, mech, _weak(), iterations=0)
    with pytest.raises(InputError, match="x_ref"):
        DriveLimits(_weak(), x_ref=([0.0, 1.0], [0.0, -1.0]))
