"""The drive model, the drives file, the sizing table, the drive weights and the per-sample force box.

Every expected value is a hand computation or an independent solver's (qpsolvers, scipy's linprog).
"""

from __future__ import annotations

import io
import math
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest

import rpm_casadi as rc
from rpm_casadi.cli.main import main
from rpm_casadi.drives import (
    EXAMPLE_DRIVES_TOML,
    Drive,
    DriveOutputs,
    Drives,
    drive_outputs,
    drive_weights,
    example_drives,
    force_box,
    load_drives,
    sizing,
)
from rpm_casadi.errors import InputError, ParameterError


def _drive(**kw: float | None) -> Drive:
    base: dict[str, float | None] = dict(ratio=100.0, efficiency=0.8, rotor_inertia=1e-4, viscous=2e-3, coulomb=0.05,
                                         peak_torque=2.0, rated_torque=1.0, max_speed=500.0, corner_speed=300.0,
                                         torque_constant=0.5, resistance=2.0)
    base.update(kw)
    return Drive(**base)  # type: ignore[arg-type]


def _drives() -> Drives:
    return Drives([_drive(), _drive(ratio=50.0), _drive(efficiency=1.0, coulomb=0.0), _drive(ratio=10.0)])


def test_motor_torque_by_hand() -> None:
    dr = _drives()
    v = np.array([[0.1, -0.2, 0.0, 3.0]])
    acc = np.array([[2.0, 1.0, -4.0, -10.0]])
    F = np.array([[40.0, -30.0, 10.0, 5.0]])
    out = drive_outputs(dr, v, acc, F=F)
    # drive 1: w = 100 * 0.1 = 10; tm = 40 / (100 * 0.8) + 1e-4 * 100 * 2 + 2e-3 * 10 + 0.05 = 0.5 + 0.02 + 0.02 + 0.05
    # drive 2: w = -10; tm = -30 / 40 + 1e-4 * 50 + 2e-3 * -10 - 0.05 = -0.75 + 0.005 - 0.02 - 0.05
    # drive 3: w = 0, sign(0) = 0; tm = 10 / 100 + 1e-4 * 100 * -4 = 0.1 - 0.04
    # drive 4: w = 30; tm = 5 / 8 + 1e-4 * 10 * -10 + 2e-3 * 30 + 0.05 = 0.625 - 0.01 + 0.06 + 0.05
    np.testing.assert_allclose(out.w, [[10.0, -10.0, 0.0, 30.0]], rtol=1e-14)
    tm = np.array([0.59, -0.815, 0.06, 0.725])
    np.testing.assert_allclose(out.tm[0], tm, rtol=1e-13)
    assert out.i is not None and out.pe is not None
    np.testing.assert_allclose(out.i[0], tm / 0.5, rtol=1e-13)
    pe = float(np.sum(tm * np.array([10.0, -10.0, 0.0, 30.0]) + 2.0 * (tm / 0.5) ** 2))
    assert out.pe[0] == pytest.approx(pe, rel=1e-13)


def test_no_current_without_electrical_data() -> None:
    ds = [_drive(), _drive(), _drive(), _drive(torque_constant=None, resistance=None)]
    out = drive_outputs(Drives(ds), np.zeros((2, 4)), np.zeros((2, 4)), F=np.ones((2, 4)))
    assert out.i is None and out.pe is None


def test_envelope_by_hand() -> None:
    dr = _drives()
    w = np.array([[0.0, 300.0, 400.0, -450.0], [-299.0, 500.0, 600.0, 0.0]])
    env = dr.envelope(w)
    # 2 N m up to 300 rad/s, falling linearly to 0 at 500: 400 -> 1.0, 450 -> 0.5; 0 beyond
    np.testing.assert_allclose(env, [[2.0, 2.0, 1.0, 0.5], [2.0, 0.0, 0.0, 2.0]], atol=1e-14)


def test_example_file_round_trip(tmp_path: Path) -> None:
    dr = example_drives()
    assert "EXAMPLE" in EXAMPLE_DRIVES_TOML
    for key in ("ratio", "lead", "gear", "efficiency", "rotor_inertia", "viscous", "coulomb", "peak_torque",
                "rated_torque", "max_speed", "corner_speed", "torque_constant", "resistance"):
        lines = [ln for ln in EXAMPLE_DRIVES_TOML.splitlines() if ln.startswith(key + " ")]
        assert lines and all("#" in ln for ln in lines), key
    # 10 mm lead, direct: r = 2 pi / 0.01 rad/m; a 2e-5 kg m^2 rotor weighs like Jm r^2 = 7.9 kg of slider
    assert dr.r[0] == pytest.approx(2 * math.pi / 0.01, rel=1e-14)
    assert dr.Jm[0] * dr.r[0] ** 2 == pytest.approx(7.896, rel=1e-3)
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert main(["params", "--drives"]) == 0
    assert buf.getvalue() == EXAMPLE_DRIVES_TOML
    p = tmp_path / "drives.toml"
    p.write_text(buf.getvalue())
    assert load_drives(p) == dr
    assert rc.load_drives(str(p)) == dr


@pytest.mark.parametrize(("edit", "key"), [
    (("efficiency = 0.9", "efficiency = 1.2"), "drive.1.efficiency"),
    (("rated_torque = 0.64", "rated_torque = 3.0"), "drive.1.rated_torque"),
    (("viscous = 1.0e-5", "viscous = -1.0"), "drive.1.viscous"),
    (("corner_speed = 314.2", "corner_speed = 700.0"), "drive.1.corner_speed"),
    (("ratio = 20.0", "ratio = 20.0\nlead = 0.01"), "drive.4.ratio"),
    (("coulomb = 0.01", "colomb = 0.01"), "drive.1.colomb"),
    (("peak_torque = 1.91", "peak_torque = 'big'"), "drive.1.peak_torque"),
    (("max_speed = 628.3", "#"), "drive.1.max_speed"),
    (("[drive.4]", "[drive.5]"), "drive"),
])
def test_bad_file_names_the_key(tmp_path: Path, edit: tuple[str, str], key: str) -> None:
    p = tmp_path / "d.toml"
    p.write_text(EXAMPLE_DRIVES_TOML.replace(*edit, 1))
    with pytest.raises(ParameterError) as exc:
        load_drives(p)
    assert exc.value.key == key


def test_unreadable_and_bad_objects(tmp_path: Path) -> None:
    with pytest.raises(ParameterError):
        load_drives(tmp_path)
    with pytest.raises(ParameterError):
        load_drives(tmp_path / "missing.toml")
    (tmp_path / "x.toml").write_text("[drive.1\n")
    with pytest.raises(ParameterError, match="TOML"):
        load_drives(tmp_path / "x.toml")
    with pytest.raises(InputError, match="four Drive"):
        Drives([_drive()] * 3)
    with pytest.raises(ParameterError, match="resistance"):
        _drive(torque_constant=None)
    with pytest.raises(AttributeError):
        _drives().r = np.ones(4)  # type: ignore[misc]
    with pytest.raises(InputError, match="d_dot"):
        drive_outputs(_drives(), np.zeros((2, 3)), np.zeros((2, 4)), F=np.zeros((2, 4)))


def test_sizing_by_hand() -> None:
    dr = _drives()
    t = np.linspace(0.0, 2.0, 2001)
    tm = np.stack([np.sin(np.pi * t), 0.5 * np.ones_like(t), 2.5 * np.cos(np.pi * t) ** 2, 0.1 * t], axis=1)
    w = np.stack([100 * t, 350.0 + 0 * t, 0 * t, -600 + 0 * t], axis=1)
    table = sizing(dr, t, DriveOutputs(w=w, tm=tm, i=None, pe=None))
    r1, r2, r3, r4 = table.rows
    # drive 1: peak 1 at t = 0.5; RMS of sin = 1/sqrt(2); |w| 100 t <= 200 <= 300: envelope 2 -> ratio 0.5
    assert r1.peak_torque == pytest.approx(1.0, abs=1e-9) and r1.t_peak == pytest.approx(0.5, abs=1e-3)
    assert r1.rms_torque == pytest.approx(1 / math.sqrt(2), rel=1e-5)
    assert r1.envelope_ratio == pytest.approx(0.5, abs=1e-6) and r1.passes
    # drive 2: at 350 rad/s the envelope is 2 (500 - 350) / 200 = 1.5; 0.5 / 1.5
    assert r2.envelope_ratio == pytest.approx(1 / 3, rel=1e-12) and r2.rms_ratio == pytest.approx(0.5)
    # drive 3: peak 2.5 > 2 at t = 0: fails; RMS 2.5 sqrt(3/8) over whole periods
    assert r3.envelope_ratio == pytest.approx(1.25) and not r3.passes and r3.worst_time in (0.0, 1.0, 2.0)
    assert r3.rms_torque == pytest.approx(2.5 * math.sqrt(3 / 8), rel=1e-5)
    # drive 4: beyond its maximum speed: fails on speed and envelope
    assert r4.speed_ratio == pytest.approx(1.2) and not r4.passes
    assert not table.passes
    text = str(table)
    ends = [ln.split()[-1] for ln in text.splitlines()[2:6]]
    assert ends == ["pass", "pass", "FAIL", "FAIL"]
    assert "beyond the peak torque-speed envelope" in text
    # Within the envelope but above the rated torque in RMS: the thermal rating alone fails, and says so.
    hot = sizing(dr, t, DriveOutputs(w=0 * w, tm=np.full_like(tm, 1.9), i=None, pe=None))
    assert not hot.passes and all(r.envelope_ratio <= 1 for r in hot.rows) and "only the RMS torque" in str(hot)


def test_drive_weights_by_hand() -> None:
    dr = _drives()
    w = 1 / (np.array([80.0, 40.0, 100.0, 8.0]) * 1.0) ** 2
    np.testing.assert_allclose(drive_weights(dr), w / w.max(), rtol=1e-14)
    fs = rc.ForceSplit("pinv", weights="drives", drives=dr)
    np.testing.assert_allclose(fs.w, w / w.max(), rtol=1e-14)
    with pytest.raises(InputError, match="drives="):
        rc.ForceSplit("pinv", weights="drives")
    with pytest.raises(InputError, match="Drives"):
        rc.ForceSplit("pinv", drives="example")  # type: ignore[arg-type]


def _split(J: np.ndarray, tau: np.ndarray, fs: rc.ForceSplit, lo: np.ndarray | None = None,
           hi: np.ndarray | None = None) -> np.ndarray:
    """The split's forces through rc.distribute, in whichever keyword form it takes (split= or the old ones)."""
    if lo is not None:
        fs = rc.ForceSplit(fs.method, weights=fs.weights, fmin=lo, fmax=hi)
    try:
        return np.atleast_2d(rc.distribute(J, tau, split=fs).F)  # type: ignore[call-arg]
    except TypeError:
        return np.atleast_2d(rc.distribute(J, tau, method=fs.method, weights=fs.w, fmin=fs.lower, fmax=fs.upper).F)


def test_pinv_drive_weights_against_qp() -> None:
    qpsolvers = pytest.importorskip("qpsolvers")
    rng = np.random.default_rng(20)
    dr = example_drives()
    fs = rc.ForceSplit("pinv", weights="drives", drives=dr)
    rho_rated = dr.r * dr.eta * dr.rated
    for _ in range(20):
        J = rng.normal(size=(4, 3))
        tau = rng.normal(size=3) * np.array([5.0, 50.0, 50.0])
        F = _split(J, tau, fs)[0]
        # min sum (F_i / (r_i eta_i tm_rated_i))^2  s.t.  J^T F = tau
        P = np.diag(1 / rho_rated**2)
        ref = qpsolvers.solve_qp(P, np.zeros(4), A=J.T, b=tau, solver="quadprog")
        np.testing.assert_allclose(F, ref, rtol=1e-7, atol=1e-9 * np.abs(ref).max())


def test_force_box_against_lp() -> None:
    from scipy.optimize import linprog

    rng = np.random.default_rng(7)
    dr = _drives()
    fs = rc.ForceSplit("exact", drives=dr)
    n_feasible = 0
    for _ in range(40):
        J = rng.normal(size=(4, 3))
        v = rng.uniform(-5, 5, size=4) / dr.r
        acc = rng.uniform(-5000, 5000, size=4) / dr.r
        tau = rng.normal(size=3) * 150.0
        lo, hi = fs.bounds_at(v[None], acc[None])
        # Independent: motor torques tm in [-E, E] (E by hand), F = r eta (tm - Jm r acc - b r v - c sign(v))
        w = dr.r * v
        E = np.where(np.abs(w) <= 300, 2.0, 2.0 * (500 - np.abs(w)) / 200)
        m = dr.Jm * dr.r * acc + dr.b * w + dr.c * np.sign(w)
        rho = dr.r * dr.eta
        A_eq = J.T * rho[None, :]
        res = linprog(np.zeros(4), A_eq=A_eq, b_eq=tau + A_eq @ m, bounds=list(zip(-E, E, strict=True)),
                      method="highs")
        np.testing.assert_allclose(lo[0], rho * (-E - m), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(hi[0], rho * (E - m), rtol=1e-12, atol=1e-12)
        F = _split(J, tau, fs, lo[0], hi[0])[0]
        tm = drive_outputs(dr, v[None], acc[None], F=F[None]).tm[0]
        inside = bool(np.all(np.abs(tm) <= E * (1 + 1e-9) + 1e-12)) and np.allclose(J.T @ F, tau, atol=1e-8)
        assert inside == (res.status == 0)
        n_feasible += inside
    assert 5 < n_feasible < 35  # both kinds of sample were tested


def test_force_box_with_fmin_fmax() -> None:
    dr = _drives()
    fs = rc.ForceSplit("exact", fmin=-50.0, fmax=60.0, drives=dr)
    lo, hi = fs.bounds_at(np.zeros((1, 4)), np.zeros((1, 4)))
    # at rest the drive box is r eta [-2, 2] = +-160, +-80, +-200, +-16 N
    np.testing.assert_allclose(lo[0], [-50, -50, -50, -16])
    np.testing.assert_allclose(hi[0], [60, 60, 60, 16])
    dlo, dhi = force_box(dr, np.zeros((1, 4)), np.zeros((1, 4)))
    np.testing.assert_allclose(dhi[0], [160, 80, 200, 16])


def test_per_sample_bounds_against_qp() -> None:
    """distribute_within (the split with bounds of each sample's own): a QP per sample (quadprog, lb/ub)."""
    qpsolvers = pytest.importorskip("qpsolvers")
    from rpm_casadi.mechanism.distribute import distribute_within
    from rpm_casadi.mechanism.state import KinematicState

    rng = np.random.default_rng(11)
    N = 60
    J = rng.normal(size=(N, 4, 3))
    tau = rng.normal(size=(N, 3)) * 20
    mid = rng.normal(size=(N, 4)) * 5
    half = rng.uniform(5, 40, size=(N, 4))
    w = np.array([1.0, 2.0, 0.5, 3.0])
    st = KinematicState(q4=np.zeros((N, 4)), d=np.zeros((N, 4)), J=J, tau=tau)
    out = distribute_within(st, mid - half, mid + half, split=rc.ForceSplit("exact", weights=w))
    n_ok = 0
    for k in range(N):
        ref = qpsolvers.solve_qp(np.diag(w), np.zeros(4), A=J[k].T, b=tau[k], lb=mid[k] - half[k],
                                 ub=mid[k] + half[k], solver="quadprog")
        assert (ref is not None) == bool(out.feasible[k]), k
        if ref is not None:
            n_ok += 1
            np.testing.assert_allclose(out.F[k], ref, rtol=1e-7, atol=1e-8 * np.abs(ref).max())
    assert 10 < n_ok < N - 10


def test_solve_trajectory_bounds_motor_torques() -> None:
    """A split with drives keeps every motor torque within its envelope where the pinv split does not."""
    from rpm_casadi.topp import actuator_accelerations

    mech = rc.Mechanism("1R2T")
    kw = dict(efficiency=0.9, rotor_inertia=2e-6, viscous=1e-5, coulomb=0.001, peak_torque=0.024,
              rated_torque=0.01, max_speed=600.0)
    dr = Drives([Drive(ratio=628.3, **kw), Drive(ratio=628.3, **kw), Drive(ratio=628.3, **kw),  # type: ignore[arg-type]
                 Drive(ratio=20.0, **kw)])  # type: ignore[arg-type]
    tr = rc.paper_motion("1R2T", 0.25).sample(400)
    free = rc.solve_trajectory(mech, tr, split="pinv")
    sol = rc.solve_trajectory(mech, tr, split=rc.ForceSplit("exact", drives=dr))
    v = np.einsum("nij,nj->ni", mech.state(tr.q, tr.qd, tr.qdd, base=False).J, tr.qd)
    acc = actuator_accelerations(mech, tr.q, qd=tr.qd, qdd=tr.qdd)
    env = dr.envelope(dr.r * v)

    def tm(F: np.ndarray) -> np.ndarray:  # by hand: F / (r eta) + Jm r d'' + b r d' + c sign(d')
        return F / (dr.r * dr.eta) + dr.Jm * dr.r * acc + dr.b * dr.r * v + dr.c * np.sign(v)

    assert np.any(np.abs(tm(free.F)) > env)
    assert sol.all_feasible
    assert np.all(np.abs(tm(sol.F)) <= env * (1 + 1e-7))
    one = mech.distribute(tr.q[7], tr.qd[7], tr.qdd[7], split=rc.ForceSplit("exact", drives=dr))
    np.testing.assert_allclose(one.F, sol.F[7], rtol=1e-9, atol=1e-9)


def test_force_distribution_drive_outputs() -> None:
    """ForceDistribution.w, tm, i of a split with drives: against the model by hand with the actuator rates and
    accelerations from finite differences of the solution's own d(t); (4,) for one sample; None without drives
    (and i None without torque constants)."""
    drives = Drives([_drive(), _drive(ratio=80.0, coulomb=0.02), _drive(efficiency=0.7, viscous=5e-3),
                     _drive(ratio=20.0, rotor_inertia=3e-4)])
    tr = rc.paper_motion("1R2T", 1.0).sample(500)
    mech = rc.Mechanism("1R2T", compiled=False)
    sol = rc.solve_trajectory(mech, tr, split=rc.ForceSplit("pinv", drives=drives))
    assert sol.tm is not None and sol.w is not None and sol.i is not None and sol.tm.shape == (len(tr.t), 4)
    h = tr.t[1] - tr.t[0]
    v = (sol.d[2:] - sol.d[:-2]) / (2 * h)
    a = (sol.d[2:] - 2 * sol.d[1:-1] + sol.d[:-2]) / h**2
    r, eta = np.array([100.0, 80.0, 100.0, 20.0]), np.array([0.8, 0.8, 0.7, 0.8])
    Jm, b = np.array([1e-4, 1e-4, 1e-4, 3e-4]), np.array([2e-3, 2e-3, 5e-3, 2e-3])
    c = np.array([0.05, 0.02, 0.05, 0.05])
    w = r * v
    tm = sol.F[1:-1] / (r * eta) + Jm * r * a + b * w + c * np.sign(w)
    moving = np.abs(w) > 1e-3 * np.abs(w).max(axis=0)  # sign(w) of a difference quotient near w = 0 may differ
    np.testing.assert_allclose(sol.w[1:-1], w, rtol=1e-4, atol=1e-4 * np.abs(w).max())
    np.testing.assert_allclose(sol.tm[1:-1][moving], tm[moving], rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(sol.i, sol.tm / 0.5, rtol=1e-12)
    k = 167
    one = mech.distribute(tr.q[k], tr.qd[k], tr.qdd[k], split=sol.split)
    assert one.tm is not None and one.tm.shape == (4,) and one.i is not None and one.i.shape == (4,)
    np.testing.assert_allclose(one.tm, sol.tm[k], rtol=1e-12, atol=1e-15)
    plain = rc.solve_trajectory(mech, tr)
    assert plain.tm is None and plain.w is None and plain.i is None
    no_kt = Drives([_drive(torque_constant=None, resistance=None)] * 4)
    sol = rc.solve_trajectory(mech, tr, split=rc.ForceSplit("pinv", drives=no_kt))
    assert sol.tm is not None and sol.i is None
