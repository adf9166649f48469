"""Time-optimal motion with non-zero start and end speeds, and with a reserve kept free for feedback."""

import numpy as np
import pytest

from rpm_casadi import ForceSplit, InfeasibleError, InputError, Mechanism, MotionLike
from rpm_casadi.drives import Drive, Drives
from rpm_casadi.topp import (
    ActuatorAcceleration,
    ActuatorSpeed,
    DriveLimits,
    EndSpeedError,
    actuator_accelerations,
    drive_time_optimal,
    time_optimal,
)
from rpm_casadi.trajectories import SplinePath

PATH = SplinePath([[0.17, -0.03, 0.25], [0.10, -0.01, 0.245], [0.0, 0.0, 0.23]], mode="1R2T")
SPLIT = ForceSplit("exact", fmin=-3.0, fmax=3.0)
GRID = 100


@pytest.fixture(scope="module")
def mech():
    return Mechanism("1R2T")


@pytest.fixture(scope="module")
def rest(mech):
    return time_optimal(PATH, mech, split=SPLIT, grid=GRID)


@pytest.fixture(scope="module")
def moving(mech):
    return time_optimal(PATH, mech, split=SPLIT, grid=GRID, sd_start=4.0, sd_end=2.5)


def forces_within(mech, traj, lo, hi, tol=1e-9):
    d = mech.distribute(traj.q, traj.qd, traj.qdd, split=ForceSplit("exact", fmin=lo, fmax=hi))
    return bool(d.all_feasible and np.all(d.F >= np.asarray(lo) - tol) and np.all(d.F <= np.asarray(hi) + tol))


def test_the_motion_starts_and_ends_moving(mech, rest, moving):
    m = moving
    assert isinstance(m, MotionLike)
    assert m.sd_start == 4.0 and m.sd_end == 2.5
    assert np.isfinite(m.duration) and 0 < m.duration < rest.duration  # a moving start saves time
    rate = 20000.0
    traj = m.sample(rate)
    dt = traj.t[1] - traj.t[0]
    # The velocity at the ends is q'(s) sdot (q' from the path itself) ...
    assert np.allclose(traj.qd[0], PATH.dq(0.0) * 4.0, rtol=1e-12, atol=1e-15)
    assert np.allclose(traj.qd[-1], PATH.dq(1.0) * 2.5, rtol=1e-12, atol=1e-15)
    # ... and the sampled pose moves at that velocity: one-sided second-order differences, O(dt^2).
    q = traj.q
    fd0 = (-3 * q[0] + 4 * q[1] - q[2]) / (2 * dt)
    fd1 = (3 * q[-1] - 4 * q[-2] + q[-3]) / (2 * (traj.t[-1] - traj.t[-2]))
    scale = np.abs(PATH.dq(0.0)).max() * 4.0
    assert np.abs(fd0 - traj.qd[0]).max() < 1e-4 * scale
    assert np.abs(fd1 - traj.qd[-1]).max() < 1e-4 * np.abs(PATH.dq(1.0)).max() * 2.5
    assert forces_within(mech, traj, SPLIT.lower, SPLIT.upper)


def test_the_largest_feasible_start_and_end_speeds(mech):
    fast = dict(split=SPLIT, grid=GRID, verify=False)
    with pytest.raises(EndSpeedError) as start:
        time_optimal(PATH, mech, sd_start=13.9, **fast)
    e = start.value
    assert isinstance(e, InfeasibleError) and e.end == "start" and e.s == 0.0
    assert 0 < e.largest < 13.9 and e.excess == pytest.approx(13.9 - e.largest)
    assert "start" in str(e) and f"{e.largest:.6g}" in str(e)
    # The largest start speed is feasible, a little more is not (independent calls).
    assert time_optimal(PATH, mech, sd_start=e.largest * (1 - 1e-9), **fast).sd_start > 0
    with pytest.raises(EndSpeedError):
        time_optimal(PATH, mech, sd_start=e.largest * (1 + 1e-4), **fast)
    with pytest.raises(EndSpeedError) as end:
        time_optimal(PATH, mech, sd_end=30.0, **fast)
    e = end.value
    assert e.end == "end" and e.s == 1.0 and 0 < e.largest < 30.0 and "end" in str(e)
    m = time_optimal(PATH, mech, sd_end=e.largest * (1 - 1e-9), **fast)
    assert m.sd_end == pytest.approx(e.largest, rel=1e-8)
    with pytest.raises(EndSpeedError):
        time_optimal(PATH, mech, sd_end=e.largest * (1 + 1e-4), **fast)


def test_speeds_above_the_maximum_velocity_curve_and_bad_speeds(mech):
    with pytest.raises(EndSpeedError, match="maximum-velocity curve at the end") as exc:
        time_optimal(PATH, mech, split=SPLIT, grid=GRID, sd_end=1e4, constraints=[ActuatorSpeed(0.05)])
    d1 = np.abs(mech.state(PATH.q(1.0)[None], PATH.dq(1.0)[None], np.zeros((1, 3)), base=False).J[0]
                @ PATH.dq(1.0)).max()
    assert exc.value.largest == pytest.approx(0.05 / d1, rel=1e-9)  # the speed bound at s = 1: |J q'| sdot <= vmax
    for bad in (-1.0, float("nan"), float("inf"), True, "1"):
        with pytest.raises(InputError, match="sd_start"):
            time_optimal(PATH, mech, split=SPLIT, grid=GRID, sd_start=bad)


def test_reserve_keeps_a_share_of_every_force_and_acceleration_bound_free(mech, rest):
    amax = 4.0
    m = time_optimal(PATH, mech, split=SPLIT, grid=GRID, reserve=0.2, constraints=[ActuatorAcceleration(amax)])
    assert m.reserve == 0.2 and m.split is SPLIT
    assert np.allclose(m.planned_split.lower, -2.4) and np.allclose(m.planned_split.upper, 2.4)
    assert m.duration > rest.duration
    traj = m.sample(7 * GRID / m.duration)  # ~7 samples per grid interval, off the gridpoints
    assert forces_within(mech, traj, [-2.4] * 4, [2.4] * 4)
    assert not forces_within(mech, traj, [-2.3] * 4, [2.3] * 4)  # the reserved bounds are used, not more
    acc = actuator_accelerations(mech, traj.q, qd=traj.qd, qdd=traj.qdd)
    assert np.abs(acc).max() <= 0.8 * amax * (1 + 1e-9)
    with pytest.raises(InputError, match="reserve"):
        time_optimal(PATH, mech, split=SPLIT, grid=GRID, reserve=1.0)


def test_drive_limits_reserved_derate_the_peak_torques():
    drive = Drive(ratio=20.0, efficiency=0.9, rotor_inertia=1e-5, viscous=0.0, coulomb=0.0, peak_torque=2.0,
                  rated_torque=1.0, max_speed=300.0)
    dr = Drives([drive] * 4)
    lim = DriveLimits(dr, x_ref=([0.0, 1.0], [1.0, 1.0]))
    half = lim.reserved(0.5)
    assert np.allclose(half.drives.peak, 1.0) and np.allclose(half.drives.w_max, dr.w_max)
    assert half.x_ref is lim.x_ref and lim.reserved(0.0) is lim
    assert ActuatorSpeed(1.0).reserved(0.5).vmax.tolist() == [1.0] * 4  # speeds are not feedback


def test_drive_time_optimal_takes_reserve_and_end_speeds(mech):
    """reserve= derates every peak torque: the same as drives derated by hand (and an unbounded box)."""
    kw = dict(efficiency=0.9, rotor_inertia=2e-5, viscous=3e-4, coulomb=0.02, rated_torque=0.2, max_speed=150.0,
              corner_speed=40.0)

    def drives(peak):
        return Drives([Drive(ratio=628.3, peak_torque=peak, **kw)] * 3 + [Drive(ratio=20.0, peak_torque=peak, **kw)])

    opts = dict(grid=40, verify=False)
    got = drive_time_optimal(PATH, mech, drives(0.4), reserve=0.25, sd_start=0.5, **opts)
    ref = drive_time_optimal(PATH, mech, drives(0.3), sd_start=0.5, **opts)
    assert got.motion.sd_start == 0.5 and got.motion.reserve == 0.25
    assert got.motion.duration == pytest.approx(ref.motion.duration, rel=1e-9)
    assert got.motion.duration > drive_time_optimal(PATH, mech, drives(0.4), sd_start=0.5, **opts).motion.duration
