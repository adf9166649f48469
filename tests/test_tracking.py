"""The tracking controller and the closed-loop simulation (issue 21, items 1 and 3).

References are computed here with numpy from M, C, G, J of the Mechanism (own weighted pinv,
own feasibility LP with scipy), never from the controller's own output.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from scipy.optimize import linprog

import rpm_casadi as rc
from rpm_casadi.cli.main import main
from rpm_casadi.cli.motion_files import load_trajectory
from rpm_casadi.control import PlantSetup, TrackingController, sampled_motion, track
from rpm_casadi.errors import InputError

POSES = {"1R2T": np.array([0.1, 0.0, 0.25]), "2R1T": np.array([0.05, 0.05, 0.25])}


def _computed_torque(mech: rc.Mechanism, q, qd, qdd_cmd):
    return mech.mass_matrix(q) @ qdd_cmd + mech.coriolis(q, qd) + mech.gravity(q)


def _pinv(J, tau, w):
    Winv = np.diag(1.0 / np.asarray(w))
    return Winv @ J @ np.linalg.solve(J.T @ Winv @ J, tau)


def _feasible_lp(J, tau, lo, hi) -> bool:
    r = linprog(np.zeros(4), A_eq=J.T, b_eq=tau, bounds=list(zip(lo, hi, strict=True)), method="highs")
    return bool(r.status == 0)


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_computed_torque_against_numpy(mode):
    rng = np.random.default_rng(21)
    mech = rc.Mechanism(mode)
    w = (1.0, 2.0, 0.5, 3.0)
    for _ in range(5):
        kp, kd, ki = rng.uniform(10, 500, 3), rng.uniform(1, 50, 3), rng.uniform(0, 100, 3)
        ctrl = TrackingController(mech, rc.ForceSplit("pinv", weights=w), kp=kp, kd=kd, ki=ki, dt=1e-3)
        q = POSES[mode] + rng.uniform(-0.01, 0.01, 3)
        qd, qr = rng.uniform(-0.2, 0.2, 3), q + rng.uniform(-0.005, 0.005, 3)
        qdr, qddr = rng.uniform(-0.2, 0.2, 3), rng.uniform(-2, 2, 3)
        integ = np.zeros(3)
        for _ in range(3):  # the integral enters from the second step on
            F = ctrl((q, qd), (qr, qdr, qddr)).copy()
            cmd = qddr + kp * (qr - q) + kd * (qdr - qd) + ki * integ
            tau = _computed_torque(mech, q, qd, cmd)
            F_ref = _pinv(mech.jacobian(q), tau, np.asarray(w) / max(w))
            np.testing.assert_allclose(F, F_ref, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(mech.jacobian(q).T @ F, tau, rtol=1e-9, atol=1e-9)
            integ = integ + (qr - q) * 1e-3
            assert not ctrl.saturated


def test_natural_gains_and_bad_gains():
    ctrl = TrackingController("1R2T", wn=[10.0, 20.0, 30.0], zeta=0.5)
    np.testing.assert_allclose(ctrl.kp, [100.0, 400.0, 900.0])
    np.testing.assert_allclose(ctrl.kd, [10.0, 20.0, 30.0])
    d = TrackingController("1R2T")
    np.testing.assert_allclose(d.kp, (2 * math.pi * 20) ** 2)
    with pytest.raises(InputError, match="kp"):
        TrackingController("1R2T", kp=[1.0, -1.0, 1.0])
    with pytest.raises(InputError, match="q_ref"):
        d(([0.1, 0, 0.25], [0, 0, 0]), ([0.1, np.nan, 0.25], [0, 0, 0], [0, 0, 0]))


@pytest.mark.parametrize("zeta", [None, 0.7])
def test_one_gain_given_keeps_the_damping(zeta):
    """kp alone (or kd alone) completes the pair with the damping ratio: the roots of
    s^2 + kd s + kp have |Re| / |root| = zeta (a double root at zeta = 1)."""
    z = 1.0 if zeta is None else zeta
    for kw in ({"kp": [100.0, 400.0, 2500.0]}, {"kd": [20.0, 5.0, 80.0]}):
        ctrl = TrackingController("1R2T", **kw, zeta=zeta)
        for kp, kd in zip(ctrl.kp, ctrl.kd, strict=True):
            roots = np.roots([1.0, kd, kp])
            assert np.allclose(-roots.real / np.abs(roots), z, atol=1e-6), (kw, kp, kd, roots)
        given = next(iter(kw))
        assert np.array_equal(getattr(ctrl, given), kw[given])
    with pytest.raises(InputError, match="not both"):
        TrackingController("1R2T", kp=5.0, wn=100.0)
    with pytest.raises(InputError, match="zeta"):
        TrackingController("1R2T", kp=5.0, kd=2.0, zeta=0.5)


def test_saturation_keeps_the_feedforward_and_the_bounds():
    mech = rc.Mechanism("1R2T")
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(20):
        q = POSES["1R2T"] + rng.uniform(-0.01, 0.01, 3)
        qd, qddr = rng.uniform(-0.1, 0.1, 3), rng.uniform(-1, 1, 3)
        qr = q + rng.uniform(-0.02, 0.02, 3)  # a large error: the feedback needs a lot of force
        J = mech.jacobian(q)
        ff = _pinv(J, _computed_torque(mech, q, qd, qddr), np.ones(4))
        lim = 1.3 * np.max(np.abs(ff))
        kp, kd = np.full(3, 2500.0), np.full(3, 100.0)
        ctrl = TrackingController(mech, rc.ForceSplit("exact", fmin=-lim, fmax=lim), kp=kp, kd=kd, ki=10.0)
        fb = kp * (qr - q) + kd * (0 - qd)
        if _feasible_lp(J, _computed_torque(mech, q, qd, qddr + fb), [-lim] * 4, [lim] * 4):
            continue
        F = ctrl((q, qd), (qr, np.zeros(3), qddr)).copy()
        assert ctrl.saturated and 0.0 <= ctrl.scale < 1.0
        assert np.all(np.abs(F) <= lim + 1e-9)
        a = ctrl.scale
        # the applied forces realise the feedforward plus the scaled feedback ...
        np.testing.assert_allclose(J.T @ F, _computed_torque(mech, q, qd, qddr + a * fb), rtol=1e-8, atol=1e-8)
        # ... and a is (nearly) the largest feasible scale, found by an independent LP
        assert _feasible_lp(J, _computed_torque(mech, q, qd, qddr + a * fb), [-lim] * 4, [lim] * 4)
        assert not _feasible_lp(J, _computed_torque(mech, q, qd, qddr + min(a + 2e-3, 1.0) * fb),
                                [-lim] * 4, [lim] * 4)
        np.testing.assert_array_equal(ctrl.integral, 0.0)  # no wind-up
        checked += 1
    assert checked >= 5


def test_saturation_without_a_feasible_feedforward_clips():
    mech = rc.Mechanism("1R2T")
    q = POSES["1R2T"]
    ff = _pinv(mech.jacobian(q), mech.gravity(q), np.ones(4))
    lim = 0.5 * np.max(np.abs(ff))
    ctrl = TrackingController(mech, rc.ForceSplit("exact", fmin=-lim, fmax=lim))
    F = ctrl((q, np.zeros(3)), (q, np.zeros(3), np.zeros(3)))
    assert ctrl.saturated and ctrl.scale == 0.0
    assert np.all(np.abs(F) <= lim + 1e-12)


def _motion(mode):
    return rc.paper_motion(mode, 0.5)


def test_exact_plant_error_at_the_sample_and_hold_level():
    mo = _motion("1R2T")
    errs = [track("1R2T", mo, rate=r, compare=False).figures.error_max for r in (500.0, 1000.0)]
    assert np.all(errs[1] < 1e-5)
    assert np.all(errs[1] < errs[0] / 1.5)  # halves with the sample period (zero-order hold: first order)


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_mass_error_closed_loop_beats_open_loop(mode):
    p = rc.DEFAULT_PARAMETERS
    r = track(mode, _motion(mode), plant=PlantSetup(payload=0.5 * p.m_platform, noise=1e-5, delay=1))
    assert r.comparison is not None
    cl, ol = r.figures.error_max, r.comparison.error_max
    assert np.all(cl * 20 < ol), (cl, ol)  # the closed loop at least 20 times better, every coordinate
    # the aim for the default gains: within 1 mm and 0.1 deg
    for c, err in zip(r.mode.coordinates, cl, strict=True):
        assert err < (math.radians(0.1) if c in ("theta", "phi") else 1e-3), (c, err)
    assert r.figures.diverged_at is None and r.figures.saturated == 0


def test_logged_motion_satisfies_the_plant_dynamics():
    p = rc.DEFAULT_PARAMETERS
    setup = PlantSetup(payload=0.5 * p.m_platform, params=p.replace(m_links=tuple(1.2 * m for m in p.m_links)))
    rate = 1000.0
    r = track("1R2T", _motion("1R2T"), plant=setup, rate=rate, compare=False)
    plant = rc.Mechanism("1R2T", setup.plant_params(p))
    T = 1 / rate

    def qdd(q, qd, F):
        return np.linalg.solve(plant.mass_matrix(q),
                               plant.jacobian(q).T @ F - plant.coriolis(q, qd) - plant.gravity(q))

    worst = 0.0
    for k in range(0, len(r.t) - 1, 7):
        a0, a1 = qdd(r.q[k], r.qd[k], r.F[k]), qdd(r.q[k + 1], r.qd[k + 1], r.F[k])  # F held over the step
        fd = (r.qd[k + 1] - r.qd[k]) / T
        worst = max(worst, float(np.max(np.abs(fd - 0.5 * (a0 + a1))) / (1.0 + np.max(np.abs(a0)))))
        # Hermite quadrature of q: exact to O(T^5)
        np.testing.assert_allclose(r.q[k + 1] - r.q[k], T / 2 * (r.qd[k] + r.qd[k + 1]) + T**2 / 12 * (a0 - a1),
                                   atol=1e-9)
    assert worst < 1e-3
    # the model's dynamics (no payload) would not fit: the check can fail
    model = rc.Mechanism("1R2T")
    k = 100
    a_model = np.linalg.solve(model.mass_matrix(r.q[k]), model.jacobian(r.q[k]).T @ r.F[k]
                              - model.coriolis(r.q[k], r.qd[k]) - model.gravity(r.q[k]))
    assert np.max(np.abs((r.qd[k + 1] - r.qd[k]) / T - a_model)) > 10 * worst


def test_track_refuses_a_bad_setup():
    with pytest.raises(InputError, match="payload"):
        PlantSetup(payload=-1.0)
    with pytest.raises(InputError, match="mode"):
        track("1R2T", _motion("2R1T"))
    with pytest.raises(InputError, match="reserve"):
        track("1R2T", _motion("1R2T"), reserve=1.0)
    with pytest.raises(InputError, match="dt=1/rate"):  # the integral would step by 1 ms in a 4 ms loop
        track("1R2T", _motion("1R2T"), controller=TrackingController("1R2T", ki=10.0, dt=1e-3), rate=250.0)


# -- through the switch ----------------------------------------------------------------------------
def _residual4(plant: rc.Mechanism, q, qd, F):
    """tau4 - J4^T F of the plant at its own acceleration (numpy forward dynamics): the joint's load
    direction; zero when the reconfigurable joint carries nothing."""
    qdd = np.linalg.solve(plant.mass_matrix(q), plant.jacobian(q).T @ F - plant.coriolis(q, qd) - plant.gravity(q))
    st = plant.state(q, qd, qdd)
    return st.tau4 - st.J4.T @ F


def test_scenario_zero_reaction_through_the_switch_on_an_exact_plant():
    """Both phases tracked at the sample-and-hold level; the zero-reaction split leaves the joint
    unloaded at every sample, the switch instant included; pinv loads it there (reported inf)."""
    sc = rc.paper_scenario(0.3)
    r = track("1R2T", sc, split="zero-reaction", rate=250.0, compare=False)
    assert isinstance(r, rc.control.ScenarioTrackResult)
    assert [p.mode.name for p in r.phases] == ["1R2T", "2R1T"]
    one, two = r.phases
    assert one.t[-1] < 0.3 - 1e-9 and two.t[0] == pytest.approx(0.3)  # the switch instant is the later phase's
    for p in r.phases:
        assert np.all(p.figures.error_max < 1e-4), p.figures.error_max
    sw, = r.switches
    assert sw.modes == ("1R2T", "2R1T") and sw.gap < 1e-4 and sw.reaction_at == 0.0 and sw.reaction_before == 0.0
    assert np.all(one.reaction == 0.0) and np.all(two.reaction == 0.0)
    plant = rc.Mechanism("2R1T")
    res = _residual4(plant, two.q[0], two.qd[0], two.F[0])
    assert np.linalg.norm(res) < 1e-9
    p = track(None, sc, split="pinv", rate=250.0, compare=False)  # None: the first phase's mode
    assert [ph.mode.name for ph in p.phases] == ["1R2T", "2R1T"]
    assert np.isinf(p.switches[0].reaction_at) and abs(p.switches[0].reaction_before) > 100.0
    assert np.linalg.norm(_residual4(plant, p.phases[1].q[0], p.phases[1].qd[0], p.phases[1].F[0])) > 1e-3


@pytest.mark.slow
def test_scenario_with_a_mass_error_stays_within_the_aim():
    p = rc.DEFAULT_PARAMETERS
    r = track("1R2T", rc.paper_scenario(0.5), plant=PlantSetup(payload=0.5 * p.m_platform, noise=1e-5, delay=1),
              compare=False)
    for ph in r.phases:
        for c, err in zip(ph.mode.coordinates, ph.figures.error_max, strict=True):
            assert err < (math.radians(0.1) if c in ("theta", "phi") else 1e-3), (ph.mode.name, c, err)
    assert np.isinf(r.switches[0].reaction_at)  # a mismatched plant loads the joint: at the switch it cannot hold


def test_carry_state_across_the_switch():
    m1, m2 = rc.get_mode("1R2T"), rc.get_mode("2R1T")
    x = np.array([0.01, 0.002, 0.23, 0.1, 0.02, -0.03])  # theta, x, z and rates in 1R2T
    new, gap, rate_gap = rc.control.carry_state(x, m1, m2)
    np.testing.assert_allclose(new, [0.01, 0.0, 0.23, 0.1, 0.0, -0.03])
    assert gap == pytest.approx(abs(0.002 - 0.23 * math.tan(0.01)), rel=1e-12)
    dx_branch = -0.03 * math.tan(0.01) + 0.23 * 0.1 / math.cos(0.01) ** 2
    assert rate_gap == pytest.approx(abs(0.02 - dx_branch), rel=1e-6)
    back, gap2, _ = rc.control.carry_state(new, m2, m1)
    np.testing.assert_allclose(back[:3], [0.01, 0.23 * math.tan(0.01), 0.23], rtol=1e-12)
    assert gap2 == 0.0


# -- plant drives and the reserve --------------------------------------------------------------------
def _drives(**changes):
    import dataclasses

    return rc.drives.Drives([dataclasses.replace(d, **changes) for d in rc.drives.example_drives().drives])


def test_drive_plant_against_numpy():
    """The plant behind its drives (rpm_casadi.control.plant) against the drive model written out with
    numpy: tm = clip(tm_cmd, +-E(|w|)), F = r eta (tm - Jm r d'' - b w - c sign w), d'' = J qdd + J' qd."""
    from rpm_casadi.control.plant import drive_plant_function

    rng = np.random.default_rng(5)
    mech = rc.Mechanism("1R2T")
    d = _drives(coulomb=0.002, peak_torque=0.05, rated_torque=0.04)
    fn = drive_plant_function(mech.params, "1R2T", d)
    for _ in range(5):
        q = POSES["1R2T"] + rng.uniform(-0.01, 0.01, 3)
        qd, tm_cmd = rng.uniform(-0.05, 0.05, 3), rng.uniform(-0.08, 0.08, 4)
        J = mech.jacobian(q)
        h = 1e-6
        Jd_qd = (mech.jacobian(q + h * qd) - mech.jacobian(q - h * qd)) @ qd / (2 * h)
        w = d.r * (J @ qd)
        E = d.envelope(w)
        tm = np.clip(tm_cmd, -E, E)
        rho, D = d.r * d.eta, d.r * d.eta * d.Jm * d.r
        F0 = rho * (tm - d.b * w - d.c * np.sign(w))
        A = mech.mass_matrix(q) + J.T @ np.diag(D) @ J
        qdd = np.linalg.solve(A, J.T @ (F0 - D * Jd_qd) - mech.coriolis(q, qd) - mech.gravity(q))
        F = F0 - D * (J @ qdd + Jd_qd)
        got = [np.asarray(v).ravel() for v in fn(q, qd, tm_cmd)]
        np.testing.assert_allclose(got[0], qdd, rtol=1e-6, atol=1e-6 * (1 + np.abs(qdd).max()))
        np.testing.assert_allclose(got[1], F, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(got[2], tm, rtol=1e-12)
        np.testing.assert_allclose(got[3], w, rtol=1e-12)
        assert np.any(tm != tm_cmd)  # the envelope clipped something: the check can see a clip


def test_lossless_drives_are_the_plain_plant_and_a_torque_limit_saturates():
    mo = rc.paper_motion("1R2T", 0.2)
    plain = track("1R2T", mo, rate=250.0, compare=False)
    ideal = _drives(rotor_inertia=0.0, viscous=0.0, coulomb=0.0, peak_torque=1e6, rated_torque=1.0,
                    max_speed=1e9, corner_speed=None)
    r = track("1R2T", mo, rate=250.0, compare=False, plant=PlantSetup(drives=ideal))
    np.testing.assert_allclose(r.q, plain.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.F, plain.F, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(r.tm, r.F / ideal.load_scale, rtol=1e-10)  # lossless: F = r eta tm
    peak = 0.8 * float(np.max(np.abs(r.tm[:, :3])))
    weak = _drives(rotor_inertia=0.0, viscous=0.0, coulomb=0.0, peak_torque=peak, rated_torque=peak * 0.5,
                   max_speed=1e9, corner_speed=None)
    s = track("1R2T", mo, rate=250.0, compare=False, plant=PlantSetup(drives=weak))
    assert np.all(np.abs(s.tm) <= peak * (1 + 1e-12))
    hit = np.any(np.abs(s.tm) >= peak * (1 - 1e-12), axis=1)
    assert hit.sum() > 5 and np.all(s.saturated[hit])
    np.testing.assert_allclose(np.abs(s.F[hit]).max(), peak * weak.load_scale[0], rtol=1e-9)


def test_reserve_used_against_hand_arithmetic():
    split = rc.ForceSplit("exact", fmin=-10.0, fmax=10.0)  # reserve 0.2: planned within +-8
    reserve_used = rc.control.reserve_used
    assert reserve_used(split, 0.2, [[5.0, 0.0, -7.9, 1.0]]) == 0.0
    assert reserve_used(split, 0.2, [[9.0, 0.0, 0.0, 0.0], [0.0, -8.5, 0.0, 0.0]]) == pytest.approx(0.5)
    assert reserve_used(split, 0.2, [[0.0, 0.0, -10.0, 0.0]]) == pytest.approx(1.0)
    assert reserve_used(split, 0.2, [[12.0, 0.0, 0.0, 0.0]]) == pytest.approx(2.0)
    assert reserve_used(split, 0.0, [[9.0, 0.0, 0.0, 0.0]]) is None
    assert reserve_used(rc.ForceSplit("pinv"), 0.2, [[9.0, 0.0, 0.0, 0.0]]) is None


def test_track_takes_the_reserve_of_the_motion():
    class Planned:  # a motion planned with a reserve (as TimeOptimalMotion.reserve)
        def __init__(self, m):
            self._m, self.reserve = m, 0.25

        def __getattr__(self, name):
            return getattr(self._m, name)

    mo = rc.paper_motion("1R2T", 0.2)
    split = rc.ForceSplit("exact", fmin=-3.0, fmax=3.0)
    r = track("1R2T", Planned(mo), split=split, rate=250.0, compare=False)
    F = r.F_cmd
    # independent: the band of +-3 reserved by 25 % is |F| in (2.25, 3]
    expect = max(0.0, float(np.max((np.abs(F) - 2.25) / 0.75)))
    assert r.figures.reserve_used == pytest.approx(expect, abs=1e-12)
    assert track("1R2T", mo, split=split, rate=250.0, compare=False).figures.reserve_used is None


def test_cli_track(tmp_path, capsys):
    ref = tmp_path / "ref.csv"
    assert main(["solve", "--mode", "1R2T", "--duration", "0.5", "--no-plot", "--out", str(ref)]) == 0
    out = tmp_path / "track.csv"
    capsys.readouterr()
    assert main(["track", str(ref), "--payload", "0.127", "--noise", "1e-5", "--delay", "1", "--fmin", "-3",
                 "--fmax", "3", "--no-plot", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "closed loop:" in text and "open loop: left the workspace" in text
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 501 and rows[0]["mode"] == "1R2T"
    assert {"theta_ref", "dz_ref", "theta", "dz", "f4", "saturated"} <= set(rows[0])
    err = max(abs(float(r["z"]) - float(r["z_ref"])) for r in rows)
    assert err < 1e-3
    assert all(abs(float(r[f"f{i}"])) <= 3 for r in rows for i in (1, 2, 3, 4))


def test_cli_track_gains_units_and_weights(tmp_path, capsys):
    """--payload with a unit, --kp alone (kd from zeta = 1), --weights; the controller the command builds is the
    one the library builds from the same numbers (its CSV forces equal rc.track's)."""
    ref = tmp_path / "ref.csv"
    assert main(["solve", "--mode", "1R2T", "--duration", "0.3", "--rate", "200", "--no-plot", "--out", str(ref)]) == 0
    out = tmp_path / "t.csv"
    assert main(["track", str(ref), "--rate", "200", "--payload", "127g", "--kp", "900", "--weights", "1,2,1,1",
                 "--no-plot", "--out", str(out)]) == 0
    assert "payload 0.127 kg" in capsys.readouterr().out
    rows = list(csv.DictReader(out.open()))
    F = np.array([[float(r[f"f{i}"]) for i in range(1, 5)] for r in rows])
    mech = rc.Mechanism("1R2T")
    split = rc.ForceSplit("pinv", weights=[1, 2, 1, 1])
    motion = sampled_motion(load_trajectory(str(ref), None, rc.DEFAULT_PARAMETERS)[0])
    ctrl = TrackingController(mech, split, kp=900.0, dt=1 / 200)
    assert ctrl.kd == [60.0, 60.0, 60.0]
    r = track(mech, motion, split=split, controller=ctrl, plant=PlantSetup(payload=0.127), rate=200.0)
    np.testing.assert_allclose(F, r.F, rtol=1e-9, atol=1e-9)
    for bad, text in ((["--noise", "0.01mm"], "one bare SI number"), (["--kp", "5", "--wn", "20"], "not both"),
                      (["--payload", "3m"], "not a unit of mass")):
        assert main(["track", str(ref), *bad, "--no-plot", "--out", str(out)]) == 2
        assert text in capsys.readouterr().err


def test_cli_track_follows_a_scenario_file(tmp_path, capsys):
    ref = tmp_path / "both.csv"
    assert main(["solve", "--duration", "0.3", "--rate", "200", "--no-plot", "--out", str(ref)]) == 0
    capsys.readouterr()
    out = tmp_path / "t.csv"
    assert main(["track", str(ref), "--rate", "250", "--method", "zero-reaction", "--no-plot", "--out",
                 str(out)]) == 0
    text = capsys.readouterr().out
    assert "1R2T closed loop:" in text and "2R1T closed loop:" in text
    assert "switch 1R2T -> 2R1T at t = 0.3 s: joint reaction 0 N m before, 0 N m at the switch" in text
    rows = list(csv.DictReader(out.open()))
    assert {r["mode"] for r in rows} == {"1R2T", "2R1T"}
    assert {"theta_ref", "phi_ref", "x_ref", "z_ref", "phi", "x", "reaction"} <= set(rows[0])
    at = [r for r in rows if abs(float(r["t"]) - 0.3) < 1e-12]
    assert len(at) == 1 and at[0]["mode"] == "2R1T"  # the switch instant is the later phase's
    assert max(abs(float(r["z"]) - float(r["z_ref"])) for r in rows) < 1e-4


def test_cli_track_plant_drives_columns(tmp_path, capsys):
    ref = tmp_path / "ref.csv"
    assert main(["solve", "--mode", "1R2T", "--duration", "0.2", "--rate", "200", "--no-plot", "--out",
                 str(ref)]) == 0
    drives = tmp_path / "drives.toml"
    drives.write_text(rc.drives.EXAMPLE_DRIVES_TOML)
    capsys.readouterr()
    out = tmp_path / "t.csv"
    assert main(["track", str(ref), "--rate", "250", "--plant-drives", str(drives), "--fmin", "-20", "--fmax", "20",
                 "--reserve", "0.2", "--no-plot", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "plant drives" in text and "of the reserve used" in text
    rows = list(csv.DictReader(out.open()))
    assert {"w1", "w4", "tm1", "tm4"} <= set(rows[0])
    d = rc.drives.example_drives()
    tm = np.array([[float(r[f"tm{i}"]) for i in range(1, 5)] for r in rows])
    w = np.array([[float(r[f"w{i}"]) for i in range(1, 5)] for r in rows])
    assert np.all(np.abs(tm) <= d.envelope(w) * (1 + 1e-12))
