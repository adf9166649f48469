"""Dynamic manipulability (Sect. 5): indices, the two ellipsoid definitions, symmetry, maps.

The indices are checked against an independent computation: M from the reference
kinetic energy (tests/reference.py), J and the twist map K by central differences of
the reference positions, and Eqs. (39)-(43) written out with numpy's pinv and SVD.
"""

import math

import numpy as np
import pytest

import reference as ref
from rpm_casadi import InputError, Parameters, SingularityError, WorkspaceError
from rpm_casadi.analysis import (
    Grid,
    dme_indices,
    dme_map,
    extrema,
    isotropy_test,
    part_from_matrices,
    summary_text,
    sym_eigh,
    sym_eigvals,
)

DEG = math.pi / 180
H = 1e-6


# -- the independent computation ------------------------------------------------------------
def fd_jacobian(mode, q, p):
    """J = dd/dq by central differences of the reference Eq. (6)-(7)."""
    cols = []
    for i in range(len(q)):
        e = np.zeros(len(q))
        e[i] = H
        dp = ref.actuators(ref.q4_of(mode, q + e), p.a, p.L)
        dm = ref.actuators(ref.q4_of(mode, q - e), p.a, p.L)
        cols.append((dp - dm) / (2 * H))
    return np.column_stack(cols)


def fd_twist(mode, q, p):
    """K: (omega, v) = K qd, column by column from finite differences of R and o'."""
    return np.column_stack([ref.platform_twist(mode, q, e, p) for e in np.eye(len(q))])


def literal_and_forward(J, M, P, rtol=1e-6):
    """Eqs. (39)-(43) as printed (as read in docs/model.md), and the forward map, straight from pinv and SVD.

    Returns (rank, omega, literal semi-axes, fwd_omega, forward semi-axes, volume).
    """
    Jp = np.linalg.inv(J.T @ J) @ J.T                # J+ (n, 4)
    Mt = Jp.T @ M @ Jp                                # M~ (4, 4)
    Jt = P @ Jp                                       # J~ (k, 4)
    s = np.linalg.svd(Mt @ np.linalg.pinv(Jt, rcond=rtol), compute_uv=False)
    r = int(np.sum(s > rtol * s[0]))
    f = np.linalg.svd(P @ np.linalg.solve(M, J.T), compute_uv=False)[:r]
    return r, s[0] / s[r - 1], np.sort(1 / s[:r])[::-1], f[0] / f[-1], f, np.prod(f)


def reference_indices(mode, q, p):
    J, K, M = fd_jacobian(mode, q, p), fd_twist(mode, q, p), ref.mass_matrix(mode, q, p)
    return [literal_and_forward(J, M, K[rows]) for rows in (slice(0, 3), slice(3, 6))]


# -- indices against the reference ----------------------------------------------------------
@pytest.mark.parametrize("mode, ranks", [("1R2T", (1, 2)), ("2R1T", (2, 2))])
def test_indices_match_independent_finite_differences(mode, ranks, rng, params):
    q = ref.random_poses(mode, rng, 6)
    got = dme_indices(mode, q, params=params)
    assert got.valid.all()
    for k, qk in enumerate(q):
        parts = (got.rotational, got.translational)
        for part, want, rank in zip(parts, reference_indices(mode, qk, params), ranks, strict=True):
            r, omega, axes, fwd_omega, fwd_axes, volume = want
            assert r == part.rank[k] == rank
            assert part.omega[k] == pytest.approx(omega, rel=1e-7)
            assert part.axes[k, :r] == pytest.approx(axes, rel=1e-7)
            assert part.fwd_omega[k] == pytest.approx(fwd_omega, rel=1e-7)
            assert part.fwd_axes[k, :r] == pytest.approx(fwd_axes, rel=1e-7)
            assert part.volume[k] == pytest.approx(volume, rel=1e-7)
            assert np.all(part.axes[k, r:] == 0) and np.all(part.fwd_axes[k, r:] == 0)


def test_1r2t_rotation_has_rank_one_and_unit_index(rng):
    got = dme_indices("1R2T", ref.random_poses("1R2T", rng, 50))
    assert np.all(got.rank_R == 1) and np.all(got.omega_R == 1.0) and np.all(got.rotational.fwd_omega == 1.0)
    assert np.all(got.rank_T == 2) and np.all(got.omega_T > 1.5)


def test_mechanism_argument_brings_its_parameters(rng):
    from rpm_casadi import Mechanism

    heavy = Parameters(m_platform=2.0)
    q = ref.random_poses("2R1T", rng, 3)
    a = dme_indices(Mechanism("2R1T", heavy), q)
    b = dme_indices("2R1T", q, params=heavy)
    c = dme_indices("2R1T", q)
    assert np.array_equal(a.omega_T, b.omega_T) and not np.allclose(a.omega_T, c.omega_T, rtol=1e-3)


# -- symmetry -------------------------------------------------------------------------------
def _mirror(mode, q):
    q = np.array(q)
    q[:, 0] *= -1
    if mode == "1R2T":
        q[:, 1] *= -1          # (theta, x) -> (-theta, -x)
    return q                   # 2R1T: theta -> -theta, phi unchanged


def _fields(ix):
    return np.column_stack([getattr(part, f).reshape(len(ix.q), -1)
                            for part in (ix.rotational, ix.translational)
                            for f in ("omega", "axes", "fwd_omega", "fwd_axes", "volume")])


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_indices_are_mirror_symmetric(mode, rng):
    q = ref.random_poses(mode, rng, 200)
    a, b = _fields(dme_indices(mode, q)), _fields(dme_indices(mode, _mirror(mode, q)))
    assert np.allclose(a, b, rtol=1e-9, atol=0)
    # The test has teeth: limbs 1 and 2 of unequal mass break the symmetry.
    lopsided = Parameters(m_links=(0.238, 0.5, 0.393))
    c, d = (_fields(dme_indices(mode, x, params=lopsided)) for x in (q, _mirror(mode, q)))
    assert not np.allclose(c, d, rtol=1e-6, atol=0)


def test_maps_are_symmetric_on_symmetric_grids():
    m1 = dme_map("1R2T", grid=41)
    assert np.allclose(m1.field("omega_T"), m1.field("omega_T")[::-1, ::-1], rtol=1e-9, atol=0)
    m2 = dme_map("2R1T", grid=41)
    for f in ("omega_R", "omega_T", "fwd_omega_R", "volume_T"):
        assert np.allclose(m2.field(f), m2.field(f)[::-1, :], rtol=1e-9, atol=0)
    # ... and 2R1T is not symmetric in phi (limb 3 sits on the +y side only).
    assert not np.allclose(m2.field("omega_T"), m2.field("omega_T")[:, ::-1], rtol=1e-3)


# -- the two definitions: where they agree, and where not -----------------------------------
def _orthogonal(rng, n):
    return np.linalg.qr(rng.standard_normal((n, n)))[0]


def _spd(rng, n):
    A = rng.standard_normal((n, n))
    return A @ A.T + n * np.eye(n)


def _jacobian_with_gram(rng, G):
    """A 4 x n matrix J with J^T J = G."""
    n = len(G)
    R = np.linalg.cholesky(G).T
    return _orthogonal(rng, 4)[:, :n] @ R


def _agree(part, J, M, P):
    """Literal and forward semi-axes and ratios agree (and the computation matches pinv/SVD)."""
    r, omega, axes, fwd_omega, fwd_axes, volume = literal_and_forward(J, M, P)
    assert part.rank[0] == r
    assert part.omega[0] == pytest.approx(omega, rel=1e-9) and part.fwd_omega[0] == pytest.approx(fwd_omega, rel=1e-9)
    assert part.axes[0, :r] == pytest.approx(axes, rel=1e-9)
    assert part.fwd_axes[0, :r] == pytest.approx(fwd_axes, rel=1e-9)
    return np.allclose(axes, fwd_axes, rtol=1e-9) and omega == pytest.approx(fwd_omega, rel=1e-9)


def test_definitions_agree_where_the_part_has_full_column_rank(rng):
    for n, k in [(3, 3), (3, 6), (4, 6)]:
        J, M, P = rng.standard_normal((4, n)), _spd(rng, n), rng.standard_normal((k, n))
        assert _agree(part_from_matrices(J[None], M[None], P[None]), J, M, P)


def test_definitions_agree_when_the_row_space_is_invariant(rng):
    """Rank-deficient part: agreement iff (M W)^2 S = S for S the row space of P, W = (J^T J)^-1."""
    n, r = 3, 2
    Q = _orthogonal(rng, n)
    S = Q[:, :r]
    P = rng.standard_normal((3, r)) @ S.T                       # rank r, row space S
    # (1) M proportional to J^T J: M W = c I.
    G = _spd(rng, n)
    J = _jacobian_with_gram(rng, G)
    assert _agree(part_from_matrices(J[None], 2.5 * G[None], P[None]), J, 2.5 * G, P)
    # (2) M and J^T J both block-diagonal in (S, S^perp).
    def block(a, b):
        return Q @ np.block([[a, np.zeros((r, n - r))], [np.zeros((n - r, r)), b]]) @ Q.T
    G = block(_spd(rng, r), _spd(rng, n - r))
    M = block(_spd(rng, r), _spd(rng, n - r))
    J = _jacobian_with_gram(rng, G)
    assert _agree(part_from_matrices(J[None], M[None], P[None]), J, M, P)
    # (3) generic M: the condition fails and so does the agreement; the literal ellipsoid
    # lies inside the forward one (sorted semi-axes no longer, every boundary point inside).
    M = _spd(rng, n)
    part = part_from_matrices(J[None], M[None], P[None])
    assert not _agree(part, J, M, P)
    assert np.all(part.axes[0, :r] <= part.fwd_axes[0, :r] * (1 + 1e-12))
    Jp = np.linalg.inv(J.T @ J) @ J.T
    B = (Jp.T @ M @ Jp) @ np.linalg.pinv(P @ Jp)                 # literal: F = B a
    A = P @ np.linalg.solve(M, J.T)                              # forward: a = A F
    for _ in range(20):
        a = P @ rng.standard_normal(n)                           # a direction in the range of P
        a /= np.linalg.norm(B @ a)                               # on the literal boundary
        F_min = np.linalg.lstsq(A, a, rcond=None)[0]             # least force for a
        assert np.linalg.norm(F_min) <= 1 + 1e-9


@pytest.mark.parametrize("mode", ["1R2T", "2R1T", "4DOF"])
def test_whole_platform_map_agrees_in_every_mode(mode, rng):
    """The whole J_P has full column rank n in every mode: Eq. 40 and the forward map coincide."""
    got = dme_indices(mode, ref.random_poses(mode, rng, 30), platform=True)
    P = got.platform
    assert got.valid.all() and np.all(P.rank == got.mode.dof)
    assert np.allclose(P.omega, P.fwd_omega, rtol=1e-9, atol=0)
    assert np.allclose(P.axes, P.fwd_axes, rtol=1e-9, atol=0)


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_split_parts_are_rank_deficient_and_differ(mode, rng):
    """J_P,T has rank 2 < 3 in both modes: the translational ellipsoids differ, literal inside forward."""
    got = dme_indices(mode, ref.random_poses(mode, rng, 30))
    T = got.translational
    assert np.all(T.rank == 2)
    assert np.all(np.max(np.abs(T.axes[:, :2] / T.fwd_axes[:, :2] - 1), axis=1) > 1e-3)
    assert np.all(T.axes <= T.fwd_axes * (1 + 1e-12))
    assert np.median(np.abs(T.omega / T.fwd_omega - 1)) > 1e-2     # the ratios differ too (may cross)


def test_small_symmetric_eigen_decompositions(rng):
    for r in (1, 2, 3):
        A = np.array([_spd(rng, r) for _ in range(20)])
        A[0] = np.diag(np.r_[1.0, np.zeros(r - 1)])   # a singular one
        A[1] = np.diag(np.r_[np.zeros(r - 1), 2.0])   # the larger eigenvalue last
        want = np.linalg.eigvalsh(A)[:, ::-1]
        assert np.allclose(sym_eigvals(A), want, rtol=1e-12, atol=1e-15)
        lam, U = sym_eigh(A)
        assert np.allclose(lam, want, rtol=1e-12, atol=1e-15)
        assert np.allclose(np.swapaxes(U, 1, 2) @ U, np.eye(r), atol=1e-14)
        assert np.allclose(U @ (lam[:, :, None] * np.swapaxes(U, 1, 2)), A, rtol=1e-12, atol=1e-14)


# -- masks and errors -----------------------------------------------------------------------
def test_unreachable_and_near_singular_poses_are_masked():
    q = np.array([[0.0, 0.0, 0.23], [0.0, 0.0, 0.40], [0.3, 0.0, 0.31]])
    got = dme_indices("1R2T", q)
    assert got.reachable.tolist() == [True, False, False] and not got.near_singular.any()
    assert np.isnan(got.omega_T[1:]).all() and np.isnan(got.translational.axes[1:]).all()
    assert got.rank_T.tolist() == [2, 0, 0] and np.isnan(got.condition[1:]).all()
    strict = dme_indices("1R2T", q, cond_max=2.0)
    assert strict.near_singular.tolist() == [True, False, False] and np.isnan(strict.omega_T).all()


def test_grid_without_a_valid_cell_is_an_error():
    with pytest.raises(WorkspaceError, match="limb 1") as e:
        dme_map("1R2T", grid=Grid(z=0.40, size=3))
    assert e.value.limb == 1 and e.value.shortfall == pytest.approx(0.07)
    with pytest.raises(SingularityError):
        dme_map("2R1T", grid=3, cond_max=2.0)


@pytest.mark.parametrize("kwargs, text", [
    (dict(size=1), "grid size"), (dict(size=2.5), "grid size"), (dict(size=(3, 3, 3)), "grid size must be N"),
    (dict(size=1e300), "grid size"), (dict(z=float("nan")), "finite height"), (dict(z=1e300), "within"),
    (dict(theta_range=(0.2, -0.2)), "A < B"), (dict(second_range=(0.0, float("inf"))), "finite"),
    # Issue 18, item 17: the angles wrapped, so cells at 5.7e301 deg were "within reach".
    (dict(theta_range=(-1e300, 1e300)), r"theta range must lie within \(-90, 90\) deg"),
    (dict(second_range=(-1e300, 1e300)), r"phi range must lie within \(-90, 90\) deg"),
    (dict(second_range=(-0.1, 1.6)), r"phi range must lie within"),
])
def test_bad_map_arguments(kwargs, text):
    with pytest.raises(InputError, match=text):
        dme_map("2R1T", grid=Grid(**kwargs))


def test_x_range_has_plausible_bounds():
    with pytest.raises(InputError, match=r"x range must lie within \[-10, 10\] m"):
        dme_map("1R2T", grid=Grid(size=3, second_range=(-1e300, 1e300)))
    # 2 m is out of reach, not out of the plausible: masked, then no cell left.
    with pytest.raises(WorkspaceError):
        dme_map("1R2T", grid=Grid(size=3, second_range=(1.0, 2.0)))


def test_grid_below_the_base_breaks_the_z_limit():
    # The shared limits check of every entry point: z <= z_min has no cell within the limits.
    with pytest.raises(WorkspaceError, match=r"limit z: z = -0.1 m must be above z_min = 0 m.*by 0.1 m") as e:
        dme_map("2R1T", grid=Grid(z=-0.1, size=3))
    assert e.value.limit == "z" and e.value.limb is None and e.value.shortfall == pytest.approx(0.1)


def test_cells_outside_the_limits_are_masked_like_unreachable_ones():
    # theta up to -86 deg: the platform tips over; those cells break a joint limit and are masked.
    m = dme_map("1R2T", grid=Grid(theta_range=(-1.5, 0.1), size=(12, 3)))
    reach = m.field("reachable")
    assert reach[-1].all() and not reach[0].any()
    tight = Parameters().replace(d4_range=(-0.01, 0.01))  # d4 = atan2(x, z) in 1R2T: only x near 0 is kept
    t = dme_map("1R2T", grid=(3, 5), params=tight)
    x = t.second
    assert np.array_equal(t.field("reachable").all(axis=0), np.abs(np.arctan2(x, 0.23)) <= 0.01)


def test_bad_index_arguments():
    with pytest.raises(InputError, match="finite"):
        dme_indices("1R2T", [0.0, float("nan"), 0.23])
    with pytest.raises(InputError, match="shape"):
        dme_indices("1R2T", [0.0, 0.23])
    with pytest.raises(InputError, match="unknown mode"):
        dme_indices("3R", [0.0, 0.0, 0.23])
    with pytest.raises(InputError, match="operation modes"):
        dme_map("4DOF")


# -- maps and their summary -----------------------------------------------------------------
def test_map_layout_and_counts(params):
    m = dme_map("1R2T", grid=Grid(z=0.31, theta_range=(-30 * DEG, 30 * DEG), second_range=(-0.08, 0.08), size=(21, 11)))
    assert m.shape == (21, 11) and m.field("omega_T").shape == (21, 11)
    c = m.counts()
    assert c["total"] == 231 and c["reachable"] + c["unreachable"] == 231 and 0 < c["valid"] < 231
    # Row i is theta[i]; limb 1 or 2 cannot reach |theta| beyond asin((L - z) / a) = 12.8 deg at z = 0.31.
    reach = m.field("reachable")
    limit = math.asin((params.L - 0.31) / params.a)
    assert np.array_equal(reach.all(axis=1), np.abs(m.theta) <= limit)
    assert np.isnan(m.field("omega_T")[~reach]).all() and np.isfinite(m.field("omega_T")[reach]).all()
    q4 = m.q4()
    assert np.all(q4[:, 1] == 0) and np.all(q4[:, 3] == 0.31)
    m2 = dme_map("2R1T", grid=(3, 4))
    assert np.allclose(m2.q4()[:, 2], 0.23 * np.tan(m2.q4()[:, 0]))


def test_extrema_and_isotropy_test_on_a_known_field():
    m = dme_map("2R1T", grid=31)
    best, worst = extrema(m, "omega_T")
    Z = m.field("omega_T")
    assert best.value == np.nanmin(Z) and worst.value == np.nanmax(Z)
    assert Z.ravel()[best.index] == best.value and m.theta[best.index // 31] == best.theta
    assert isotropy_test(dme_map("1R2T", grid=5), "omega_R").holds is None          # rank 1
    assert isotropy_test(dme_map("1R2T", grid=Grid(size=5, theta_range=(-0.1, 0.1))), "omega_T").holds is None


def _claim_by_hand(m, field):
    """The isotropy claim cell by cell from the map's arrays: |theta| < 10 deg against the rest,
    valid (finite) cells only, overall and per grid line of the second coordinate."""
    Z = m.field(field)
    inner, outer, lines, better = [], [], 0, 0
    for j in range(len(m.second)):
        col_in = [Z[i, j] for i, th in enumerate(m.theta) if abs(math.degrees(th)) < 10 and math.isfinite(Z[i, j])]
        col_out = [Z[i, j] for i, th in enumerate(m.theta) if abs(math.degrees(th)) >= 10 and math.isfinite(Z[i, j])]
        inner += col_in
        outer += col_out
        if col_in and col_out:
            lines += 1
            better += sum(col_in) / len(col_in) < sum(col_out) / len(col_out)
    return inner, outer, lines, better


# Grids with no row at theta = +-10 deg exactly (there the side would depend on rounding).
@pytest.mark.parametrize("mode, kwargs", [
    ("2R1T", dict(size=(30, 21))),
    ("1R2T", dict(size=(30, 21))),
    ("1R2T", dict(z=0.31, theta_range=(-30 * DEG, 30 * DEG), second_range=(-0.08, 0.08), size=41)),  # masked cells
])
def test_isotropy_test_against_the_map_arrays(mode, kwargs):
    m = dme_map(mode, grid=Grid(**kwargs))
    inner, outer, lines, better = _claim_by_hand(m, "omega_T")
    t = isotropy_test(m, "omega_T")
    assert (t.n_inner, t.n_outer, t.lines, t.lines_better) == (len(inner), len(outer), lines, better)
    assert t.inner_mean == pytest.approx(np.mean(inner), rel=1e-12)
    assert t.outer_mean == pytest.approx(np.mean(outer), rel=1e-12)
    assert t.holds is bool(np.mean(inner) < np.mean(outer))
    if "z" in kwargs:  # the claim fails where it should: at z = 310 mm the index is higher near theta = 0
        assert t.holds is False


@pytest.mark.parametrize("shape, holds, lines_better", [
    (lambda th: 1 + th**2, True, 7),
    (lambda th: 3 - th**2, False, 0),
])
def test_isotropy_test_on_fields_with_a_known_answer(shape, holds, lines_better):
    """A field growing (shrinking) away from theta = 0 makes the claim true (false) on every line."""
    m = dme_map("2R1T", grid=(30, 7))
    Z = np.repeat(shape(m.theta)[:, None], 7, axis=1)
    Z[0, :] = np.nan                      # a masked row is left out, whatever its value would be
    real = m.field
    object.__setattr__(m, "field", lambda name: Z if name == "omega_T" else real(name))
    t = isotropy_test(m, "omega_T")
    assert t.holds is holds and t.lines_better == lines_better and t.lines == 7
    assert t.n_inner + t.n_outer == 29 * 7


def test_summary_names_everything():
    text = summary_text([dme_map("1R2T", grid=11), dme_map("2R1T", grid=11)])
    assert "omega_R = 1 by definition" in text and "within reach: 121 of 121 (100.0 %)" in text
    assert text.count("; worst ") == 3 and text.count("claim \"isotropy is better") == 2
    assert "(and its mirror image theta=" in text
    assert "symmetry line" not in text and "theta -> -theta about the line theta = 0" in text


def test_a_map_in_several_chunks_equals_one_batch():
    """dme_map evaluates CHUNK poses at a time (the steps of its progress bar): the same numbers as one call."""
    from rpm_casadi.analysis.maps import CHUNK, map_grid

    g = Grid(size=(70, 70), z=0.31, theta_range=(-30 * DEG, 30 * DEG), second_range=(-0.08, 0.08))
    assert 70 * 70 > CHUNK
    m = dme_map("1R2T", grid=g, progress=True)
    whole = dme_indices("1R2T", map_grid("1R2T", g).q)
    assert np.array_equal(m.indices.reachable, whole.reachable) and 0 < (~whole.reachable).sum()
    for name in ("omega_T", "omega_R", "condition"):
        assert np.array_equal(m.field(name).ravel(), getattr(whole, name), equal_nan=True), name
