"""Identification: the regressor, the base parameters, the weighted and constrained fits (issue 20)."""

from __future__ import annotations

import numpy as np
import pytest

import rpm_casadi as rc
from reference import grad_potential, mass_matrix, random_poses
from rpm_casadi.identification import (
    INERTIAL_NAMES,
    base_parameters,
    identify,
    inertial_vector,
    measurement,
    noise_estimate,
    regressor,
    with_inertial,
)
from rpm_casadi.model.parametric import parameter_vector, parametric_functions

P = rc.DEFAULT_PARAMETERS
#: A parameter set unlike the defaults: every mass off by 30-60 %.
TRUE = P.replace(m_platform=P.m_platform * 1.5, m_links=tuple(np.multiply(P.m_links, (0.6, 1.4, 1.45))),
                 m_sliders=tuple(np.multiply(P.m_sliders, (1.6, 0.65, 1.3))), I_rotor=1.6e-4)
SIGMA = np.array([0.02, 0.02, 0.02, 0.002])
CENTRES = {"1R2T": (0.05, -0.01, 0.24), "2R1T": (0.05, 0.05, 0.24)}


def _motion(mode: str, amp, w, *, T: float = 4.0, N: int = 1500, centre=None):
    t = np.linspace(0.0, T, N)
    amp, w = np.asarray(amp), np.asarray(w)
    ph = np.outer(t, w)
    q = np.asarray(centre if centre is not None else CENTRES[mode]) + amp * np.sin(ph)
    return t, q, amp * w * np.cos(ph), -amp * w**2 * np.sin(ph)


def _data(mode: str, amp, w, rng, *, params=TRUE, noise=SIGMA, **kw):
    t, q, qd, qdd = _motion(mode, amp, w, **kw)
    F = rc.solve_trajectory(mode, rc.Trajectory(mode, t, q, qd=qd, qdd=qdd), params=params, compiled=False).F
    return measurement(mode, t, q, F=F + noise * rng.standard_normal(F.shape), qd=qd, qdd=qdd)


A1 = ((0.1, 0.03, 0.02), (3.1, 4.3, 5.7))
A2 = ((0.08, 0.04, 0.015), (2.3, 5.1, 3.7))
A2R = ((0.1, 0.1, 0.02), (3.1, 4.3, 5.7))


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_regressor_linear_against_reference(mode, rng):
    """Y(q, 0, qdd) pi = M qdd + G of the independent numpy model, at random pi; and tau(p) = Y pi exactly."""
    f = parametric_functions(mode)["inverse_dynamics"]
    for q in random_poses(mode, rng, 3):
        pi = inertial_vector(P) * rng.uniform(0.4, 1.6, len(INERTIAL_NAMES))
        pi[7:13] = inertial_vector(P)[7:13] * rng.uniform(0.5, 1.5)  # a positive-definite platform tensor
        p = with_inertial(P, pi)
        qdd, qd = rng.standard_normal(3), rng.standard_normal(3)
        Y0 = regressor(mode, q[None], np.zeros((1, 3)), qdd[None], params=P)[0]
        expected = mass_matrix(mode, q, p) @ qdd + grad_potential(mode, q, p)
        np.testing.assert_allclose(Y0 @ pi, expected, rtol=1e-6, atol=1e-8)
        Y = regressor(mode, q[None], qd[None], qdd[None], params=P)[0]
        tau = np.asarray(f(q, qd, qdd, parameter_vector(p))).ravel()
        np.testing.assert_allclose(Y @ pi, tau, rtol=1e-12, atol=1e-12)


def test_with_inertial_round_trip():
    pi = inertial_vector(TRUE)
    assert np.array_equal(inertial_vector(with_inertial(P, pi)), pi)
    assert with_inertial(P, pi).m_links == TRUE.m_links


@pytest.mark.parametrize(("mode", "amp"), [("1R2T", A1), ("2R1T", A2R)])
def test_base_parameters_match_svd(mode, amp):
    t, q, qd, qdd = _motion(mode, *amp, N=400)
    A = regressor(mode, q, qd, qdd, params=P).reshape(-1, len(INERTIAL_NAMES))
    base = base_parameters(A)
    norms = np.linalg.norm(A, axis=0)
    As = A / np.where(norms > 0, norms, 1.0)
    U, s, Vt = np.linalg.svd(As)
    rank = int(np.sum(s > 1e-8 * s[0]))
    assert base.count == rank
    assert base.count == {"1R2T": 10, "2R1T": 15}[mode]
    # The unidentifiable directions span the SVD's null space (in scaled coordinates).
    N = base.nullspace * np.where(norms > 0, norms, 1.0)[:, None]
    V0 = Vt[rank:].T
    assert np.linalg.matrix_rank(np.column_stack([N, V0]), tol=1e-8) == len(INERTIAL_NAMES) - rank
    assert np.abs(A @ base.nullspace).max() < 1e-10 * np.abs(A).max()
    # beta predicts what pi predicts.
    pi = inertial_vector(TRUE)
    np.testing.assert_allclose(A[:, list(base.independent)] @ base.beta(pi), A @ pi, atol=1e-12)
    if mode == "1R2T":  # the platform turns about y only: its other inertias cannot be seen
        assert {"I_platform[xx]", "I_platform[zz]"} <= set(base.unidentifiable())


@pytest.mark.parametrize(("mode", "amp"), [("1R2T", A1), ("2R1T", A2R)])
def test_exact_data_recover_base_parameters(mode, amp, rng):
    data = _data(mode, *amp, rng, noise=0.0, N=600)
    res = identify(mode, data, compiled=False)
    truth = res.base.beta(inertial_vector(TRUE))
    np.testing.assert_allclose(res.beta, truth, rtol=1e-8, atol=1e-8 * np.abs(truth).max())
    assert res.fit.residual_rms.max() < 1e-8


def test_noisy_data_predict_held_out_motion_within_noise(rng):
    mode = "1R2T"
    res = identify(mode, _data(mode, *A1, rng), validate=_data(mode, *A2, rng), compiled=False)
    assert res.validation is not None
    # Within the noise: the residual RMS of the held-out motion is the noise itself (to 10 %).
    assert np.all(res.validation.residual_rms < 1.1 * SIGMA)
    assert np.all(res.fit.noise == pytest.approx(SIGMA, rel=0.15))
    assert 0.8 < res.scale < 1.2
    # The prior (the paper's masses) does not predict it: the check can fail.
    prior = identify(mode, _data(mode, *A1, rng, params=P), compiled=False).check(_data(mode, *A2, rng))
    assert np.any(prior.residual_rms > 3 * SIGMA)
    # Each base estimate within 4 standard deviations of the truth.
    truth = res.base.beta(inertial_vector(TRUE))
    assert np.all(np.abs(res.beta - truth) < 4 * res.beta_std)
    assert res.params.m_links != P.m_links


def test_constrained_fit_keeps_parameters_physical(rng):
    """A rotor inertia near 0 and noisy f4: the plain estimate goes negative, the constrained one does not."""
    mode = "1R2T"
    true = TRUE.replace(I_rotor=1e-7)
    noise = np.array([0.02, 0.02, 0.02, 0.05])
    for seed in range(20):
        r = np.random.default_rng(seed)
        data = _data(mode, *A1, r, params=true, noise=noise, N=400)
        res = identify(mode, data, compiled=False)
        k = res.base.names().index("I_rotor")
        if res.beta[k] < 0:
            break
    else:
        pytest.fail("no seed gave a negative plain estimate")
    assert res.constrained
    assert res.params.I_rotor >= 0 and min(res.params.m_sliders) > 0
    assert np.linalg.eigvalsh(np.array(res.params.I_platform)).min() > 0
    assert np.all(res.fit.residual_rms < 1.1 * noise)


def test_noise_estimate(rng):
    t = np.linspace(0, 2, 4000)
    F = np.column_stack([np.sin(3 * t), t**2]) + [0.01, 0.3] * rng.standard_normal((4000, 2))
    np.testing.assert_allclose(noise_estimate(F), [0.01, 0.3], rtol=0.1)


def test_rates_from_spline(rng):
    """Without rates, a smoothing spline of the poses: the fit stays within the noise."""
    mode = "1R2T"
    # 600 samples over 4 s (the spline's smoothing choice costs O(N) Python work per trial): the residual RMS is
    # then within about 3 % of the noise's, so 1.2 sigma is still a margin of several of its standard deviations.
    d = _data(mode, *A1, rng, N=600)
    res = identify(mode, measurement(mode, d.t, d.q, F=d.F), compiled=False)
    assert np.all(res.fit.residual_rms < 1.2 * SIGMA)


def test_bad_inputs(rng):
    d = _data("1R2T", *A1, rng, N=50)
    with pytest.raises(rc.InputError, match="expected 2R1T"):
        identify("2R1T", d, compiled=False)
    with pytest.raises(rc.InputError, match="F must have shape"):
        measurement("1R2T", d.t, d.q, F=d.F[:, :3])
    with pytest.raises(rc.InputError, match="strictly increasing"):
        measurement("1R2T", d.t[::-1], d.q, F=d.F)
    with pytest.raises(rc.InputError, match="at least one"):
        identify("1R2T", [], compiled=False)
    far = d.q.copy()
    far[7, 2] = 1.0  # z = 1 m: beyond the links' reach
    with pytest.raises(rc.InputError, match="sample 7 .* out of reach"):
        identify("1R2T", measurement("1R2T", d.t, far, F=d.F, qd=d.qd, qdd=d.qdd), compiled=False)
    with pytest.raises(rc.InputError, match="sigma"):
        identify("1R2T", d, sigma=[1.0, -1.0, 1.0, 1.0], compiled=False)


def test_joint_friction(rng):
    """Forces with viscous and Coulomb friction at each actuator: friction=True recovers the coefficients
    from exact data and predicts a held-out motion within the noise; without it the residuals are large."""
    mode = "1R2T"
    b = np.array([2.0, 1.5, 3.0, 0.01])   # N s/m, N m s/rad
    c = np.array([0.3, 0.2, 0.4, 0.005])  # N, N m

    def with_friction(d, noise):
        J = rc.Mechanism(mode, TRUE, compiled=False).jacobian(d.q)
        dd = np.einsum("kin,kn->ki", J, d.qd)  # independent of the package's friction columns
        F = d.F + b * dd + c * np.sign(dd) + noise * rng.standard_normal(d.F.shape)
        return measurement(mode, d.t, d.q, F=F, qd=d.qd, qdd=d.qdd)

    exact = with_friction(_data(mode, *A1, rng, noise=0.0, N=800), 0.0)
    res = identify(mode, exact, friction=True, compiled=False)
    assert res.base.count == 18 and res.friction is not None
    np.testing.assert_allclose(res.friction, np.concatenate([b, c]), rtol=1e-7)
    noisy = with_friction(_data(mode, *A1, rng, noise=0.0), SIGMA)
    held = with_friction(_data(mode, *A2, rng, noise=0.0), SIGMA)
    res = identify(mode, noisy, validate=held, friction=True, compiled=False)
    assert res.validation is not None and np.all(res.validation.residual_rms < 1.1 * SIGMA)
    plain = identify(mode, noisy, validate=held, compiled=False)
    assert plain.validation is not None and np.any(plain.validation.residual_rms > 3 * SIGMA)


def _drive_data(mode, drives, rng, *, noise=0.0, params=TRUE, N=300, amp=A1):
    """Motor torques of a solve with the exact drive model, plus noise [N m]; and the forces' rates."""
    t, q, qd, qdd = _motion(mode, *amp, N=N)
    sol = rc.solve_trajectory(mode, rc.Trajectory(mode, t, q, qd=qd, qdd=qdd), params=params, compiled=False,
                              split=rc.ForceSplit("pinv", drives=drives))
    tm = sol.tm + noise * rng.standard_normal(sol.tm.shape)
    return measurement(mode, t, q, F=np.zeros_like(tm), tm=tm, qd=qd, qdd=qdd), sol


def _unlike_example():
    """Drives unlike the example's: rotor inertia and friction off by 30-200 %."""
    import dataclasses

    from rpm_casadi.drives import Drives, example_drives

    k = ((1.3, 2.0, 1.5), (0.7, 3.0, 0.5), (1.5, 0.5, 2.0), (1.2, 1.0, 1.0))
    return Drives([dataclasses.replace(d, rotor_inertia=d.rotor_inertia * a, viscous=d.viscous * b,
                                       coulomb=d.coulomb * c)
                   for d, (a, b, c) in zip(example_drives().drives, k, strict=True)])


def test_motor_torques_with_drives(rng):
    """Motor torques of the exact drive model (tm by the drive model from a solve, independent of the fit's
    columns): fit='all' recovers the base parameters, which hold each slider's mass plus its rotor's reflected
    inertia r^2 eta Jm as one sum (I_rotor for drive 4; Jm then has no std), and the friction motor side."""
    from rpm_casadi.drives import example_drives

    mode = "1R2T"
    truth, prior = _unlike_example(), example_drives()
    meas, _ = _drive_data(mode, truth, rng)
    with pytest.raises(rc.InputError, match="need the drives"):
        identify(mode, meas, compiled=False)
    res = identify(mode, meas, drives=prior, compiled=False)
    assert res.motor_friction is not None and res.rotor_inertia is not None and res.rotor_inertia_std is not None
    np.testing.assert_allclose(res.motor_friction, np.vstack([truth.b, truth.c]), rtol=1e-8, atol=1e-14)
    names = res.base.names()
    for i in (1, 2, 3):
        assert any(f"m_sliders[{i}] + rotor_inertia[{i}]" in n for n in names), names
    assert "I_rotor + rotor_inertia[4]" in names and np.isnan(res.rotor_inertia_std).all()
    joint = np.concatenate([truth.b * truth.r**2 * truth.eta, truth.c * truth.r * truth.eta,
                            truth.Jm * truth.r**2 * truth.eta])
    np.testing.assert_allclose(res.beta, res.base.beta(np.concatenate([inertial_vector(TRUE), joint])), rtol=1e-8,
                               atol=1e-12)
    assert res.fitted_drives is not None and np.all(res.fit.tau_rms < 1e-9)


def test_drive_fit_recovers_rotor_inertia_and_friction(rng, tmp_path):
    """fit='drives' (masses and inertias held at the prior): Jm, b, c of drives unlike the prior's from exact
    torques to 1e-8; the fitted drives file loads back equal, the other keys the prior's."""
    from rpm_casadi.drives import example_drives, load_drives

    mode = "1R2T"
    truth, prior = _unlike_example(), example_drives()
    meas, _ = _drive_data(mode, truth, rng)
    res = identify(mode, meas, params=TRUE, drives=prior, fit="drives", compiled=False)
    assert res.rotor_inertia is not None and res.motor_friction is not None and res.params == TRUE
    np.testing.assert_allclose(res.rotor_inertia, truth.Jm, rtol=1e-8)
    np.testing.assert_allclose(res.motor_friction, np.vstack([truth.b, truth.c]), rtol=1e-8)
    path = tmp_path / "fitted-drives.toml"
    path.write_text(res.drives_toml(["exact.csv"]))
    back = load_drives(path)
    assert back == res.fitted_drives and "# motor-torque residual RMS" in path.read_text()
    np.testing.assert_allclose(back.Jm, truth.Jm, rtol=1e-8)
    np.testing.assert_array_equal(back.peak, prior.peak)
    np.testing.assert_array_equal(back.kt, prior.kt)


def test_drive_fit_noisy_within_std_and_forces_cannot_give_rotor_inertia(rng):
    """Noisy torques: every fitted Jm, b, c within 4 of its stated standard deviation; measured forces at the
    joints do not see the rotors (Jm kept, fit='drives' refused)."""
    from rpm_casadi.drives import example_drives

    mode = "1R2T"
    truth, prior = _unlike_example(), example_drives()
    sd = 2e-5  # N m
    noisy, sol = _drive_data(mode, truth, rng, noise=sd)
    res = identify(mode, noisy, params=TRUE, drives=prior, fit="drives", compiled=False)
    assert res.rotor_inertia is not None and res.motor_friction is not None
    assert res.rotor_inertia_std is not None and res.motor_friction_std is not None
    got = np.concatenate([res.rotor_inertia, res.motor_friction.ravel()])
    std = np.concatenate([res.rotor_inertia_std, res.motor_friction_std.ravel()])
    want = np.concatenate([truth.Jm, truth.b, truth.c])
    assert np.all(np.isfinite(std)) and np.all(std > 0)
    assert np.all(np.abs(got - want) < 4 * std), (got - want) / std
    assert res.fit.tm_rms is not None and np.all(res.fit.tm_rms < 1.3 * sd)
    forces = measurement(mode, sol.t, sol.trajectory.q, F=sol.F, qd=sol.trajectory.qd, qdd=sol.trajectory.qdd)
    with pytest.raises(rc.InputError, match="do not see the drives"):
        identify(mode, forces, drives=prior, fit="drives", compiled=False)
    res = identify(mode, forces, drives=prior, compiled=False)
    assert res.rotor_inertia is None and res.fitted_drives is not None
    np.testing.assert_array_equal(res.fitted_drives.Jm, prior.Jm)
    assert "rotor_inertia: not fitted" in res.summary()
