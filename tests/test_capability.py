"""Force capability at rest: feasibility, margin, accelerations, maps, payload, consistency with TOPP.

Every figure is checked against something that shares none of its code: LPs (scipy's
``linprog``) for feasibility and the accelerations, the convex hull of the 16 corner
forces (scipy's ``ConvexHull``, not the zonotope's facets) for the distance inside and
the worst direction, box-constrained least squares (``lsq_linear``) for the distance
outside, the Lagrangian of a mechanism whose platform is heavier (and energies by
finite differences) for the payload, and the time-optimal law for the acceleration
along a path.
"""

import dataclasses
import itertools
import math

import numpy as np
import pytest
from scipy.optimize import linprog, lsq_linear
from scipy.spatial import ConvexHull

from rpm_casadi import ForceSplit, InputError, Mechanism, Parameters, WorkspaceError
from rpm_casadi.force_capability import capability, capability_map, signed_distance
from rpm_casadi.topp import time_optimal
from rpm_casadi.trajectories import SegmentPath, SplinePath

DEG = math.pi / 180
CORNERS = np.array(list(itertools.product((0, 1), repeat=4)), dtype=float)


@pytest.fixture(scope="module")
def mechs():
    return {m: Mechanism(m) for m in ("1R2T", "2R1T")}


def random_poses(mode, rng, n):
    second = rng.uniform(-0.05, 0.05, n) if mode == "1R2T" else rng.uniform(-15 * DEG, 15 * DEG, n)
    return np.column_stack([rng.uniform(-15 * DEG, 15 * DEG, n), second, rng.uniform(0.21, 0.26, n)])


def random_bounds(rng):
    lo = -rng.uniform(1.5, 4.0, 4)
    return lo, lo + rng.uniform(2.5, 7.0, 4)


def lp_feasible(J, tau, lo, hi):
    """Whether some F in the box gives J^T F = tau (scipy linprog)."""
    r = linprog(np.zeros(4), A_eq=J.T, b_eq=tau, bounds=list(zip(lo, hi, strict=True)), method="highs")
    return r.status == 0


def hull(J, lo, hi):
    """Facets (unit normals n, offsets e with n.tau + e <= 0 inside) of the convex hull of the 16 corners."""
    V = (lo + CORNERS * (hi - lo)) @ J
    h = ConvexHull(V)
    return h.equations[:, :3], h.equations[:, 3]


def lp_along(J, M, G, u, lo, hi, sign=1.0):
    """max sign*t s.t. J^T F = M u t + G, lo <= F <= hi (variables F, t)."""
    A_eq = np.column_stack([J.T, -M @ u])
    r = linprog(np.r_[np.zeros(4), -sign], A_eq=A_eq, b_eq=G, bounds=list(zip(lo, hi, strict=True)) + [(None, None)],
                method="highs")
    assert r.status == 0
    return r.x[4]


# -- feasibility and margin ------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_feasible_and_margin_against_an_lp_the_hull_and_least_squares(mode, mechs, rng):
    mech = mechs[mode]
    seen = {True: 0, False: 0}
    for _ in range(12):
        lo, hi = random_bounds(rng)
        q = random_poses(mode, rng, 8)
        c = capability(mech, q, lo, hi)
        for k in range(len(q)):
            J, G = c.J[k], c.G[k]
            if abs(c.margin[k]) < 1e-7:
                continue
            assert c.feasible[k] == lp_feasible(J, G, lo, hi)
            seen[bool(c.feasible[k])] += 1
            if c.feasible[k]:
                n, e = hull(J, lo, hi)
                assert c.margin[k] == pytest.approx(np.min(-(n @ G + e)), rel=1e-9, abs=1e-12)
            else:
                x = lsq_linear(J.T, G, bounds=(lo, hi), method="bvls", tol=1e-15).x
                assert c.margin[k] == pytest.approx(-np.linalg.norm(J.T @ x - G), rel=1e-7, abs=1e-12)
    assert seen[True] > 10 and seen[False] > 10  # both sides were tested


def test_distance_outside_is_exact_for_degenerate_generators(rng):
    # Parallel generators, three in a plane, and a flat zonotope (rank 2): against least squares.
    cases = [np.array([[1.0, 0, 0], [2.0, 0, 0], [0, 1, 0], [0, 0, 1]]),
             np.array([[1.0, 0, 0], [0, 1, 0], [1, 1, 0], [0.3, 0.2, 1]]),
             np.array([[1.0, 0, 0], [0, 1, 0], [1, 1, 0], [1, -1, 0]])]
    lo, hi = np.array([-1.0, -2, -1, -0.5]), np.array([1.0, 1, 2, 0.5])
    for J in cases:
        tau = rng.normal(0, 3, (200, 3))
        d, _, _ = signed_distance(np.repeat(J[None], len(tau), 0), tau, lo, hi)
        for k in np.flatnonzero(d < 0):
            x = lsq_linear(J.T, tau[k], bounds=(lo, hi), method="bvls", tol=1e-15).x
            assert -d[k] == pytest.approx(np.linalg.norm(J.T @ x - tau[k]), rel=1e-7, abs=1e-10)
        assert (d < 0).sum() > 50


# -- accelerations at rest -------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
@pytest.mark.parametrize("length", [1.0, 0.1])
def test_accel_iso_sampled_and_in_the_worst_direction(mode, length, mechs, rng):
    mech = mechs[mode]
    lo, hi = np.array([-3.0, -3.2, -2.9, -3.0]), np.array([2.8, 3.1, 2.5, 3.0])
    q = random_poses(mode, rng, 40)
    c = capability(mech, q, lo, hi, length=length)
    d = np.array([1 / length if u == "rad" else 1.0 for u in mech.mode.units])
    tested = 0
    for k in np.flatnonzero(c.feasible)[:6]:
        J, M, G, r = c.J[k], c.M[k], c.G[k], c.accel_iso[k]
        # The worst direction from the hull's facets, in the scaled coordinates y = D^-1 qdd.
        n, e = hull(J * d, lo, hi)
        Ms = d[:, None] * M * d[None, :]
        ratios = -(n @ (d * G) + e) / np.linalg.norm(n @ Ms, axis=1)
        j = int(np.argmin(ratios))
        assert r == pytest.approx(ratios[j], rel=1e-8)
        worst = d * (Ms @ n[j]) / np.linalg.norm(Ms @ n[j])  # a qdd of unit scaled norm
        assert np.allclose(c.worst_direction[k], worst, atol=1e-8) or \
            ratios[np.argsort(ratios)[1]] <= ratios[j] * (1 + 1e-9)  # a tie may pick another facet
        assert lp_feasible(J, M @ (r * (1 - 1e-6) * worst) + G, lo, hi)
        assert not lp_feasible(J, M @ (r * (1 + 1e-3) * worst) + G, lo, hi)
        for y in rng.normal(size=(25, 3)):
            qdd = d * (y / np.linalg.norm(y)) * r * (1 - 1e-6)
            assert lp_feasible(J, M @ qdd + G, lo, hi)
        tested += 1
    assert tested >= 3
    assert np.all(np.isnan(c.accel_iso[~c.feasible])) and np.all(c.accel_iso[c.feasible] >= 0)


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_per_coordinate_accelerations_against_an_lp(mode, mechs, rng):
    lo, hi = np.array([-3.0, -3.0, -2.5, -2.0]), np.array([3.0, 2.7, 3.0, 2.0])
    c = capability(mechs[mode], random_poses(mode, rng, 30), lo, hi)
    ks = np.flatnonzero(c.feasible)[:5]
    assert len(ks) >= 3
    for k in ks:
        for j in range(3):
            e = np.eye(3)[j]
            assert c.accel_pos[k, j] == pytest.approx(lp_along(c.J[k], c.M[k], c.G[k], e, lo, hi), rel=1e-7)
            assert c.accel_neg[k, j] == pytest.approx(-lp_along(c.J[k], c.M[k], c.G[k], e, lo, hi, -1.0), rel=1e-7)
        u = np.array([0.3, -1.0, 0.5])
        t_lo, t_hi = c.along(np.broadcast_to(u, (len(c.feasible), 3)))
        assert t_hi[k] == pytest.approx(lp_along(c.J[k], c.M[k], c.G[k], u, lo, hi), rel=1e-7)
        assert t_lo[k] == pytest.approx(lp_along(c.J[k], c.M[k], c.G[k], u, lo, hi, -1.0), rel=1e-7)


def test_single_pose_and_errors(mechs):
    c = capability(mechs["1R2T"], [0.0, 0.0, 0.23], -3.0, 3.0)
    assert c.margin.shape == () and c.accel_pos.shape == (3,) and c.J.shape == (4, 3) and bool(c.feasible)
    t_lo, t_hi = c.along([0.0, 0.0, 1.0])
    assert t_hi == pytest.approx(c.accel_pos[2]) and -t_lo == pytest.approx(c.accel_neg[2])
    for kw, text in [({"fmin": -np.inf, "fmax": 3.0}, "finite"), ({"fmin": 3.0, "fmax": -3.0}, "fmin"),
                     ({"fmin": -3.0, "fmax": 3.0, "payload": -1.0}, "payload"),
                     ({"fmin": -3.0, "fmax": 3.0, "length": 0.0}, "length")]:
        with pytest.raises(InputError, match=text):
            capability(mechs["1R2T"], [0.0, 0.0, 0.23], **kw)
    with pytest.raises(WorkspaceError, match="limb"):
        capability(mechs["1R2T"], [0.0, 0.0, 0.40], -3.0, 3.0)
    with pytest.raises(InputError, match="3-DOF"):
        capability(Mechanism("4DOF"), [0.0, 0.0, 0.0, 0.23], -3.0, 3.0)


# -- payload ---------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_payload_against_a_heavier_platform_and_energies(mode, mechs, rng, params):
    mp = 0.37
    q = random_poses(mode, rng, 6)
    c0 = capability(mechs[mode], q, -3.0, 3.0)
    c = capability(mechs[mode], q, -3.0, 3.0, payload=mp)
    heavy = Mechanism(mode, dataclasses.replace(params, m_platform=params.m_platform + mp))
    # A point mass at o' is the platform's own mass grown (its inertia about o' does not change).
    assert np.allclose(c.M, heavy.mass_matrix(q), rtol=1e-12, atol=1e-14)
    assert np.allclose(c.G, heavy.gravity(q), rtol=1e-12, atol=1e-14)
    # Energies by finite differences of the position of o' (x, z of the base coordinates).
    h = 1e-6
    mech = mechs[mode]
    for k in range(len(q)):
        o = lambda qq: mech.to_q4(qq)[[2, 3]]  # noqa: E731  (x, z) of o'; y = 0 in both modes
        Jo = np.column_stack([(o(q[k] + h * e) - o(q[k] - h * e)) / (2 * h) for e in np.eye(3)])
        qd = rng.normal(size=3)
        dT = 0.5 * qd @ (c.M[k] - c0.M[k]) @ qd
        assert dT == pytest.approx(0.5 * mp * np.sum((Jo @ qd) ** 2), rel=1e-7)
        U = lambda qq: mp * params.g * mech.to_q4(qq)[3]  # noqa: E731
        dG = np.array([(U(q[k] + h * e) - U(q[k] - h * e)) / (2 * h) for e in np.eye(3)])
        assert np.allclose(c.G[k] - c0.G[k], dG, rtol=1e-7, atol=1e-9)
    # More weight, less margin where the load was held; the map sees it too.
    assert np.all(c.margin < c0.margin + 1e-12)
    m0, m1 = (capability_map(mode, -3.0, 3.0, p, grid=9) for p in (0.0, mp))
    assert m1.counts()["feasible"] < m0.counts()["feasible"]


# -- maps ------------------------------------------------------------------------------------
SYMMETRIC = (np.array([-2.6, -2.6, -3.1, -1.5]), np.array([2.4, 2.4, 2.2, 1.5]))  # f1 ~ f2, f4 symmetric


def _mirror(mode, Z):
    return Z[::-1, ::-1] if mode == "1R2T" else Z[::-1, :]


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_maps_are_symmetric_with_a_symmetric_mechanism_and_bounds(mode):
    m = capability_map(mode, *SYMMETRIC, grid=(21, 17))
    assert 0 < m.counts()["feasible"] < m.counts()["reachable"]  # the boundary crosses the map
    for f in ("margin", "accel_iso", "feasible"):
        Z = m.field(f)
        assert np.allclose(Z, _mirror(mode, Z), rtol=1e-9, atol=1e-12, equal_nan=True), f
    # The mirror reverses theta (and x in 1R2T): +theta and -theta swap, z keeps its sign.
    for coord in m.mode.coordinates:
        pos, neg = m.field(f"accel_{coord}_pos"), m.field(f"accel_{coord}_neg")
        flips = coord in ("theta", "x")
        assert np.allclose(_mirror(mode, pos), neg if flips else pos, rtol=1e-9, equal_nan=True), coord


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_symmetry_breaks_with_unequal_limbs_or_bounds(mode, params):
    def asymmetry(field, lo=SYMMETRIC[0], p=params):
        Z = capability_map(mode, lo, SYMMETRIC[1], grid=(21, 17), params=p).field(field)
        return np.nanmax(np.abs(Z - _mirror(mode, Z))) / np.nanmax(np.abs(Z))

    uneven = dataclasses.replace(params, m_links=(0.238, 0.32, 0.393))
    assert asymmetry("accel_iso", p=uneven) > 1e-3           # M is no longer mirror-symmetric
    assert asymmetry("margin", lo=SYMMETRIC[0] + np.array([0, 0.4, 0, 0])) > 1e-3   # f2's range differs from f1's
    if mode == "1R2T":
        assert asymmetry("margin", p=uneven) > 1e-3
    else:
        # In 2R1T the rotary actuator drives theta alone (row 4 of J is e_theta), so every facet of Z near
        # the static load is normal to theta, and G's theta component, the only one the heavier limb makes
        # asymmetric, does not enter the margin: it stays mirror-symmetric.
        assert asymmetry("margin", p=uneven) < 1e-12


def test_map_matches_the_per_pose_call_and_masks_unreachable_cells(mechs, params):
    m = capability_map("1R2T", -3.0, 3.0, 0.1, z=0.31, grid=(9, 7), theta_range=(-30 * DEG, 30 * DEG),
                       x_range=(-0.08, 0.08))
    out = ~m.reachable
    assert np.array_equal(out, np.abs(m.grid.q[:, 0]) > math.asin((params.L - 0.31) / params.a))
    assert 0 < out.sum() < len(out)
    for f in ("margin", "accel_iso"):
        assert np.all(np.isnan(m.values(f)[out]))
    c = capability(mechs["1R2T"], m.grid.q[m.reachable], -3.0, 3.0, 0.1)
    assert np.array_equal(m.values("margin")[m.reachable], c.margin)
    assert np.array_equal(m.field("accel_z_pos").ravel()[m.reachable], c.accel_pos[:, 2], equal_nan=True)


def test_map_arguments():
    with pytest.raises(InputError, match="phi_range applies"):
        capability_map("1R2T", -3.0, 3.0, phi_range=(-0.1, 0.1), grid=3)
    with pytest.raises(InputError, match="at most one"):
        capability_map("1R2T", -3.0, 3.0, x_range=(-0.01, 0.01), second_range=(-0.01, 0.01), grid=3)
    with pytest.raises(InputError, match="grid size"):
        capability_map("2R1T", -3.0, 3.0, grid=1)
    with pytest.raises(WorkspaceError, match="limb"):
        capability_map("2R1T", -3.0, 3.0, z=0.40, grid=3)
    with pytest.raises(InputError, match="no coordinate"):
        capability_map("2R1T", -3.0, 3.0, grid=3).field("accel_x_pos")
    m = capability_map("2R1T", -3.0, 3.0, phi_range=(-0.1, 0.1), grid=3)
    assert m.second[0] == -0.1 and isinstance(m.params, Parameters)


# -- consistency with the time-optimal law ---------------------------------------------------
@pytest.mark.parametrize("mode, path", [
    ("1R2T", SegmentPath([0.02, -0.01, 0.23], [0.12, 0.03, 0.24], mode="1R2T")),
    ("2R1T", SplinePath([[0.0, 0.0, 0.23], [0.05, -0.04, 0.235], [0.1, -0.06, 0.24]], mode="2R1T")),
])
def test_initial_sddot_of_the_time_optimal_law_is_the_capability_along_the_path(mode, path, mechs):
    lo, hi = np.array([-3.5, -3.5, -3.5, -1.5]), np.array([3.0, 3.0, 3.0, 1.5])
    m = time_optimal(path, mechs[mode], split=ForceSplit("exact", fmin=lo, fmax=hi), grid=400, scheme="collocation",
                     verify=False)
    q, dq, _ = path.derivatives(np.array([0.0]))
    c = capability(mechs[mode], q[0], lo, hi)
    assert bool(c.feasible)
    _, t_hi = c.along(dq[0])
    # From rest the law accelerates as hard as the bounds allow along q'(0): the 1-D LP.
    assert m.u[0] == pytest.approx(t_hi, rel=1e-9)
    assert t_hi == pytest.approx(lp_along(c.J, c.M, c.G, dq[0], lo, hi), rel=1e-7)


def test_top_level_names_are_the_functions_whatever_was_imported_first():
    import rpm_casadi as rc
    import rpm_casadi.force_capability as fc

    assert rc.capability is fc.capability and rc.capability_map is fc.capability_map
    c = rc.capability(Mechanism("2R1T"), [0.0, 0.0, 0.23], -3.0, 3.0)
    assert isinstance(c, rc.Capability) and c.mode.name == "2R1T"
    assert rc.capability("2r1t", [0.0, 0.0, 0.23], -3.0, 3.0).margin == c.margin
    with pytest.raises(InputError, match="Mechanism or a mode name"):
        rc.capability(3, [0.0, 0.0, 0.23], -3.0, 3.0)
