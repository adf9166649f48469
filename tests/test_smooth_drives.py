"""The smooth time-optimal law with drives (split=ForceSplit(..., drives=D), solve --force-rate --drives).

Checked on an independent resampling at 20 kHz: the motor torques by the drive model's numpy
functions (rc.drives.drive_outputs, Drives.envelope) and by hand, the speeds against w_max, the
force rates by differences of the samples (not the NLP's rows).
"""

import numpy as np
import pytest

import rpm_casadi as rc
from rpm_casadi.io.table import read_table
from rpm_casadi.mechanism.drive_bounds import actuator_accelerations
from rpm_casadi.topp import DriveLimits
from rpm_casadi.trajectories import PAPER_POSES, SegmentPath
from test_cli_time_optimal import run  # the CLI in-process, main(argv)

RATE = 20_000.0
FORCE_RATE = 1e4
RESERVE = 0.1
#: Excess over the force-rate bound accepted: differences of samples at 20 kHz (as test_smooth).
TOL = 1e-5


def by_hand_envelope(dr, w):
    """The largest |tm| at motor speeds w: the peak to the corner speed, then a line to 0 at w_max."""
    aw = np.abs(w)
    fall = dr.peak * (dr.w_max - aw) / (dr.w_max - dr.w_corner)
    return np.where(aw <= dr.w_corner, dr.peak, np.maximum(fall, 0.0))


@pytest.fixture(scope="module")
def smooth():
    path = SegmentPath(*PAPER_POSES["1R2T"], mode="1R2T")
    mech = rc.Mechanism("1R2T", compiled=False)
    split = rc.ForceSplit("exact", drives=rc.drives.example_drives())  # no fmin/fmax: the drives bound it
    return rc.smooth_time_optimal(path, mech, split=split, force_rate=FORCE_RATE, grid=20, bang_bang_grid=100,
                                  reserve=RESERVE)


def test_motor_torques_and_speeds_within_the_drives_at_20khz(smooth):
    m = smooth
    dr = rc.drives.example_drives()
    peak = (1 - RESERVE) * dr.peak  # the reserve derates the peaks (the speed limits stay)
    t = m.t0 + np.linspace(0.0, m.duration, int(m.duration * RATE) + 1)
    q, qd, qdd = m.evaluate(t)
    st = m.mechanism.state(q, qd, qdd, base=False)
    F = m.forces(t)
    assert np.allclose(np.einsum("nji,nj->ni", st.J, F), st.tau, rtol=1e-9, atol=1e-9)
    d_dot = np.einsum("nij,nj->ni", st.J, qd)
    d_ddot = actuator_accelerations(m.mechanism, q, qd=qd, qdd=qdd)
    out = rc.drives.drive_outputs(dr, d_dot, d_ddot, F=F)
    # tm by hand: F / (r eta) + Jm r d'' + b w + c sign(w)
    w = dr.r * d_dot
    tm = F / (dr.r * dr.eta) + dr.Jm * dr.r * d_ddot + dr.b * w + dr.c * np.sign(w)
    assert np.allclose(out.tm, tm, rtol=1e-12, atol=1e-12)
    E = by_hand_envelope(dr, w) * (1 - RESERVE)
    assert np.allclose(m.split.drives.envelope(w), E, rtol=1e-12, atol=1e-12)
    assert np.all(np.abs(tm) <= E + 1e-6 * peak)
    assert np.all(np.abs(w) <= dr.w_max * (1 + 1e-6))
    assert np.max(np.abs(tm) / np.maximum(E, 1e-12)) > 0.99  # the drives bound the motion
    assert m.check.drive <= 1e-6 and m.check.max_torque is not None


def test_force_rates_hold(smooth):
    m = smooth
    t = m.t0 + np.linspace(0.0, m.duration, int(m.duration * RATE) + 1)
    dF = np.abs(np.gradient(m.forces(t), t, axis=0))
    assert np.all(dF <= (1 - RESERVE) * FORCE_RATE * (1 + TOL))
    assert dF.max() > 0.9 * (1 - RESERVE) * FORCE_RATE  # it binds


def test_start_is_the_drive_aware_bang_bang_law_and_no_faster(smooth):
    m = smooth
    assert any(isinstance(c, DriveLimits) for c in m.bang_bang.constraints)
    assert m.duration >= m.bang_bang.duration
    assert np.allclose(m.split.drives.peak, (1 - RESERVE) * rc.drives.example_drives().peak)
    assert np.allclose(m.split.drives.w_max, rc.drives.example_drives().w_max)


def test_infinite_bounds_only_with_drives():
    path = SegmentPath(*PAPER_POSES["1R2T"], mode="1R2T")
    with pytest.raises(rc.InputError, match="finite force bounds"):
        rc.smooth_time_optimal(path, "1R2T", split=rc.ForceSplit("exact"), force_rate=FORCE_RATE, grid=10)


@pytest.mark.slow
def test_cli_force_rate_with_drives(tmp_path):
    drives = tmp_path / "d.toml"
    drives.write_text(rc.drives.EXAMPLE_DRIVES_TOML)
    r = run(["solve", "--mode", "1R2T", "--time-optimal", "--force-rate", "1e4", "--drives", drives, "--grid", "20",
             "--rate", "20000", "--out", "t.csv", "--no-plot"], tmp_path)
    assert r.returncode == 0, r.stderr + r.stdout
    assert "smooth time-optimal duration" in r.stdout and "drive sizing" in r.stdout
    cols = read_table(tmp_path / "t.csv", text_columns=("mode",))
    dr = rc.drives.example_drives()
    w = np.stack([cols[f"w{i}"] for i in range(1, 5)], axis=1)
    tm = np.stack([cols[f"tm{i}"] for i in range(1, 5)], axis=1)
    assert np.all(np.abs(w) <= dr.w_max * (1 + 1e-6))
    assert np.all(np.abs(tm) <= by_hand_envelope(dr, w) + 1e-6 * dr.peak)
    F = np.stack([cols[f"f{i}"] for i in range(1, 5)], axis=1)
    assert np.all(np.abs(np.gradient(F, cols["t"], axis=0)) <= 1e4 * (1 + TOL))
    assert np.all(cols["feasible"] == 1)
