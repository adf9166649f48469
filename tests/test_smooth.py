"""The smooth time-optimal law (rc.smooth_time_optimal, solve --time-optimal --force-rate/--jerk).

Every bound is checked on an independent resampling at 20 kHz: the forces against the inverse
dynamics and the bounds, their rate by differences of the samples, the actuator jerk by second
differences of the actuator speeds J qd (not the solver's own formulas). Small grids (the SX
virtual machine, see conftest) keep each solve to a fraction of a second.
"""

import numpy as np
import pytest

import rpm_casadi as rc
from rpm_casadi.cli.time_optimal_run import parse_force_rate, parse_jerk, switch_forces
from rpm_casadi.io import read_forces_csv
from rpm_casadi.topp import ActuatorSpeed
from rpm_casadi.trajectories import PAPER_POSES, SegmentPath
from test_cli_time_optimal import run  # the CLI in-process, main(argv)

BOUND = 3.0
GRID = 40
RATE = 20_000.0
#: Excess over a rate or jerk bound accepted: differences of samples at 20 kHz (see the module doc).
TOL = 1e-5


@pytest.fixture(scope="module")
def setup():
    path = SegmentPath(*PAPER_POSES["1R2T"], mode="1R2T")
    mech = rc.Mechanism("1R2T", compiled=False)
    split = rc.ForceSplit("exact", fmin=-BOUND, fmax=BOUND)
    fine = rc.time_optimal(path, mech, split=split, grid=1000)
    return path, mech, split, fine


@pytest.fixture(scope="module")
def rate_limited(setup):
    path, mech, split, _ = setup
    return rc.smooth_time_optimal(path, mech, split=split, force_rate=100.0, grid=GRID, bang_bang_grid=300)


@pytest.fixture(scope="module")
def jerk_limited(setup):
    path, mech, split, _ = setup
    return rc.smooth_time_optimal(path, mech, split=split, jerk=[50.0, 50.0, 50.0, 200.0], grid=GRID,
                                  bang_bang_grid=300)


def samples(m, rate=RATE):
    t = m.t0 + np.linspace(0.0, m.duration, int(m.duration * rate) + 1)
    q, qd, qdd = m.evaluate(t)
    return t, q, qd, qdd, m.mechanism.state(q, qd, qdd, base=False)


def test_force_rate_bound_holds_at_20khz(rate_limited):
    m = rate_limited
    t, q, qd, qdd, st = samples(m)
    F = m.forces(t)
    # The forces are a split of the inverse dynamics, within the bounds.
    assert np.allclose(np.einsum("nji,nj->ni", st.J, F), st.tau, rtol=1e-9, atol=1e-9)
    assert np.all(np.abs(F) <= BOUND * (1 + 1e-6))
    rate = np.abs(np.diff(F, axis=0)) / np.diff(t)[:, None]
    assert rate.max() <= 100.0 * (1 + TOL)
    assert rate.max() >= 0.9 * 100.0  # the bound is what limits the motion: it is reached
    assert isinstance(m, rc.MotionLike) and m.sample(2000.0).t[-1] == pytest.approx(m.duration)


def test_jerk_bound_holds_at_20khz(jerk_limited):
    m = jerk_limited
    t, q, qd, qdd, st = samples(m)
    dt = t[1] - t[0]
    d_dot = np.einsum("nij,nj->ni", st.J, qd)
    jerk = np.abs(np.diff(d_dot, n=2, axis=0)) / dt**2
    bound = np.array([50.0, 50.0, 50.0, 200.0])
    assert np.all(jerk.max(axis=0) <= bound * (1 + 1e-3))  # second differences: rounding ~1e-7 of the bound
    assert np.any(jerk.max(axis=0) >= 0.9 * bound)
    F = m.forces(t)
    assert np.all(np.abs(F) <= BOUND * (1 + 1e-6))


def test_never_faster_than_bang_bang(setup, rate_limited, jerk_limited):
    fine = setup[3]
    for m in (rate_limited, jerk_limited):
        # TOPP-RA on 1000 gridpoints is within 1e-4 of the optimum of the second-order problem.
        assert m.duration >= fine.duration * (1 - 1e-4)
        assert m.duration >= m.bang_bang.duration * (1 - 1e-4)


def test_converges_to_bang_bang_as_the_rate_bound_grows(setup, rate_limited):
    path, mech, split, fine = setup
    K = GRID - 1
    loose = rc.smooth_time_optimal(path, mech, split=split, force_rate=1e5, grid=GRID, bang_bang_grid=300)
    durations = [rate_limited.duration, loose.duration]
    assert durations[0] > durations[1]
    gap = durations[1] / fine.duration - 1
    # What is left is the grid's: sddot ramps over one interval at each end and at each switch (about 1.8 / K).
    assert 0 < gap < 2.5 / K
    assert durations[0] / fine.duration - 1 > 3 * gap  # a tight bound costs much more than the grid


def test_speed_bound_holds_between_gridpoints(setup):
    """A constant jerk lets sdot bulge between gridpoints: a speed bound must hold there too."""
    path, mech, split, _ = setup
    vmax = 0.25  # d2 only (its bang-bang peak is about 0.43 m/s): a short motion, limited by the speed
    m = rc.smooth_time_optimal(path, mech, split=split, force_rate=200.0,
                               constraints=[ActuatorSpeed([np.inf, vmax, np.inf, np.inf])], grid=30,
                               bang_bang_grid=200)
    t, q, qd, qdd, st = samples(m)
    speed = np.abs(np.einsum("nij,nj->ni", st.J, qd))[:, 1]
    assert speed.max() <= vmax * (1 + 1e-6)
    assert speed.max() >= 0.95 * vmax  # the bound limits the motion
    assert m.shrink < 0.015  # held by the rows in the middle of the intervals, not by tightening afterwards
    assert m.duration >= m.bang_bang.duration * (1 - 1e-4)


def test_zero_acceleration_and_rest_at_both_ends(rate_limited):
    m = rate_limited
    for t in (m.t0, m.t_end):
        q, qd, qdd = m.evaluate(np.array([t]))
        assert np.allclose(qd, 0.0, atol=1e-12) and np.allclose(qdd, 0.0, atol=1e-12)
    assert m.sddot(m.t0) == 0.0 and m.sddot(m.t_end) == 0.0
    # Continuous at the ends: the acceleration grows from zero at a finite jerk.
    eps = 1e-5
    jmax = float(np.max(np.abs(m.law.jerk_grid)))
    assert abs(m.sddot(m.t0 + eps)) <= jmax * eps * (1 + 1e-9)
    assert abs(m.sddot(m.t_end - eps)) <= jmax * eps * (1 + 1e-9)
    # The bang-bang law starts at full acceleration: the check tells the two apart.
    assert abs(m.bang_bang.sddot(m.bang_bang.t0)) > 1.0


def test_forces_run_on_over_the_switch():
    """The zero-reaction split at the switch holds both modes at rest: the second phase starts on it."""
    paths = [SegmentPath(*PAPER_POSES[m], mode=m) for m in ("1R2T", "2R1T")]
    split = rc.ForceSplit("exact", fmin=-BOUND, fmax=BOUND)
    f = switch_forces(paths, split, params=rc.DEFAULT_PARAMETERS, compiled=False)
    assert f is not None
    mech = rc.Mechanism("2R1T", compiled=False)
    # Independently: f splits the static load of either mode at the switch configuration.
    for mode, path, s in (("1R2T", paths[0], 1.0), ("2R1T", paths[1], 0.0)):
        q = path.derivatives(np.array([s]))[0]
        st = rc.Mechanism(mode, compiled=False).state(q, 0 * q, 0 * q, base=False)
        assert np.allclose(st.J[0].T @ f, st.tau[0], atol=1e-9)
    m = rc.smooth_time_optimal(paths[1], mech, split=split, force_rate=200.0, grid=30, bang_bang_grid=200,
                               end_forces=(f, None))
    assert np.allclose(m.forces(np.array([m.t0]))[0], f, atol=1e-9)
    t = m.t0 + np.linspace(0.0, m.duration, int(m.duration * RATE) + 1)
    F = m.forces(t)
    assert (np.abs(np.diff(F, axis=0)) / np.diff(t)[:, None]).max() <= 200.0 * (1 + TOL)
    with pytest.raises(rc.InputError, match="does not hold the mechanism"):
        rc.smooth_time_optimal(paths[1], mech, split=split, force_rate=200.0, grid=30, bang_bang_grid=200,
                               end_forces=(None, f + 0.1))


def test_bad_input(setup):
    path, mech, split, _ = setup
    with pytest.raises(rc.InputError, match="force_rate"):
        rc.smooth_time_optimal(path, mech, split=split, force_rate=-1.0, grid=GRID)
    with pytest.raises(rc.InputError, match="jerk"):
        rc.smooth_time_optimal(path, mech, split=split, jerk=[1.0, 2.0], grid=GRID)
    with pytest.raises(rc.InputError, match="at most"):
        rc.smooth_time_optimal(path, mech, split=split, force_rate=100.0, grid=10_000)
    with pytest.raises(rc.InfeasibleError):
        rc.smooth_time_optimal(path, mech, split=rc.ForceSplit("exact", fmin=-0.1, fmax=0.1), force_rate=100.0,
                               grid=GRID, bang_bang_grid=100)


def test_cli_units():
    assert np.allclose(parse_jerk("5,5000mm/s^3,5m/s^3,90deg/s^3"), [5, 5, 5, np.pi / 2])
    assert np.allclose(parse_force_rate("100"), [100] * 4)
    for bad in ("5deg/s^3", "1,2", "0", "-1,1,1,1"):
        with pytest.raises(rc.InputError):
            parse_jerk(bad)
    with pytest.raises(rc.InputError):
        parse_force_rate("0,1,1,1")


def test_cli_force_rate(tmp_path):
    r = run(["solve", "--time-optimal", "--mode", "1R2T", "--fmin", -BOUND, "--fmax", BOUND,
             "--force-rate", "100", "--grid", 30, "--rate", 4000, "--plot", "f.png"], tmp_path)
    assert r.returncode == 0, r.stderr
    c = read_forces_csv(tmp_path / "forces.csv")
    F = np.column_stack([c[f"f{i}"] for i in range(1, 5)])
    rate = np.abs(np.diff(F, axis=0)) / np.diff(c["t"])[:, None]
    assert rate.max() <= 100.0 * (1 + TOL) and np.all(np.abs(F) <= BOUND * (1 + 1e-6))
    assert np.all(c["feasible"] == 1)
    assert "smooth time-optimal duration" in r.stdout and "bang-bang" in r.stdout
    assert (tmp_path / "f.png").stat().st_size > 10_000 and (tmp_path / "f-phase.png").stat().st_size > 10_000


@pytest.mark.parametrize("args, text", [
    (["--force-rate", "100"], "needs --time-optimal"),
    (["--time-optimal", "--force-rate", "-5"], "positive"),
    (["--time-optimal", "--jerk", "5m/s^3"], "takes no unit"),
    (["--time-optimal", "--force-rate", "100", "--grid", "5000"], "at most"),
])
def test_cli_bad_options(tmp_path, args, text):
    r = run(["solve", "--mode", "1R2T", "--fmin", -BOUND, "--fmax", BOUND, *args, "--no-plot"], tmp_path)
    assert r.returncode == 2 and text in r.stderr, r.stderr
    assert not (tmp_path / "forces.csv").exists()
