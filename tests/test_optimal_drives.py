"""optimize with drives: the symbolic drive terms against the numpy model, the drive limits at and between the nodes
(checked on the exact model with independent code: the mechanism's drive-box split at 20 kHz), the electrical energy
with and without regen, reserve=, and the CLI in-process."""

from __future__ import annotations

import csv
import math

import casadi as ca
import numpy as np
import pytest

from rpm_casadi import ForceSplit, Mechanism, OptimalProblem, optimize, solve_trajectory
from rpm_casadi.cli.main import main
from rpm_casadi.drives import EXAMPLE_DRIVES_TOML, Drive, Drives, drive_outputs, example_drives
from rpm_casadi.errors import InputError
from rpm_casadi.mechanism.drive_bounds import actuator_accelerations
from rpm_casadi.optimal import WarmStart
from rpm_casadi.optimal.drive_terms import (
    SIGN_EPS,
    drive_function,
    electrical,
    envelope_terms,
    forces_between,
    motor_torque,
)
from rpm_casadi.trajectories import PAPER_POSES

START, END = PAPER_POSES["1R2T"]


def _drives() -> Drives:
    """Drives unlike the example: different ratios, efficiencies and frictions, a falling envelope on each."""
    kw = dict(rotor_inertia=1.5e-5, viscous=2e-5, coulomb=0.015, peak_torque=1.2, rated_torque=0.5, max_speed=500.0,
              corner_speed=250.0, torque_constant=0.3, resistance=2.0)
    sl = [Drive(ratio=r, efficiency=e, **kw) for r, e in ((600.0, 0.9), (640.0, 0.88), (620.0, 0.92))]  # type: ignore[arg-type]
    return Drives([*sl, Drive(ratio=25.0, efficiency=0.85, **kw)])  # type: ignore[arg-type]


def test_symbolic_torque_and_power_match_the_numpy_model(rng: np.random.Generator) -> None:
    D = _drives()
    K = 200
    v, acc, F = rng.normal(size=(K, 4)) * 0.3, rng.normal(size=(K, 4)) * 20, rng.normal(size=(K, 4)) * 100
    v[:5] = 0.0  # sign(0) = 0
    ref = drive_outputs(D, v, acc, F=F)
    w, a = (D.r * v).T, (D.r * acc).T
    exact = np.asarray(motor_torque(D, ca.DM(w), ca.DM(a), ca.DM(F.T), smooth=False)).T
    np.testing.assert_allclose(exact, ref.tm, rtol=1e-12, atol=1e-12)
    smooth = np.asarray(motor_torque(D, ca.DM(w), ca.DM(a), ca.DM(F.T))).T
    # tanh(w / eps) against sign(w): the difference is c (1 - tanh(|w| / eps)), independent of everything else
    gap = D.c * (1 - np.tanh(np.abs(ref.w) / (SIGN_EPS * D.w_max)))
    gap[ref.w == 0] = 0.0
    np.testing.assert_allclose(np.abs(smooth - ref.tm), gap, atol=1e-12)
    pm, cu = (np.asarray(x).T for x in electrical(D, ca.DM(exact.T), ca.DM(w)))
    assert ref.pe is not None
    np.testing.assert_allclose(np.sum(pm + cu, axis=1), ref.pe, rtol=1e-12)


def test_drive_function_matches_the_mechanism(rng: np.random.Generator) -> None:
    """The SX graph of the transcription against the mechanism's Jacobian and actuator accelerations."""
    D = _drives()
    mech = Mechanism("1R2T", compiled=False)
    K = 20
    q = np.asarray(START) + rng.normal(size=(K, 3)) * [0.05, 0.01, 0.01]
    qd, qdd, F = rng.normal(size=(K, 3)) * 0.2, rng.normal(size=(K, 3)) * 2, rng.normal(size=(K, 4)) * 50
    fn = drive_function(mech.params, "1R2T", D).map(K)
    _, tm2, _, _, pl, tm, w = (np.asarray(x).T for x in fn(q.T, qd.T, qdd.T, F.T, 0.0))
    v = np.einsum("nij,nj->ni", mech.jacobian(q), qd)
    ref = drive_outputs(D, v, actuator_accelerations(mech, q, qd=qd, qdd=qdd), F=F)
    np.testing.assert_allclose(w, ref.w, rtol=1e-10, atol=1e-10)
    far = np.abs(ref.w) > 20 * SIGN_EPS * D.w_max  # where the smoothed sign is the sign to 1e-17
    np.testing.assert_allclose(tm[far], ref.tm[far], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(tm2, (tm / D.rated) ** 2, rtol=1e-12)
    np.testing.assert_allclose(pl, F * v, rtol=1e-12)


def test_envelope_terms_are_the_envelope(rng: np.random.Generator) -> None:
    D = _drives()
    K = 4000
    w = rng.uniform(-1.2, 1.2, size=(K, 4)) * D.w_max
    tm = rng.uniform(-1.2, 1.2, size=(K, 4)) * D.peak
    g = [np.asarray(x) for x in envelope_terms(D, ca.DM(tm.T), ca.DM(w.T), 0.0)]
    inside_terms = np.all(np.stack(g) <= 1e-12, axis=0).T  # (every drive falls: each term (4, K))
    inside = (np.abs(w) <= D.w_max) & (np.abs(tm) <= D.envelope(w))
    np.testing.assert_array_equal(inside_terms, inside)


@pytest.fixture(scope="module")
def fastest() -> tuple:  # type: ignore[type-arg]
    D = example_drives()
    m = optimize("1R2T", START, END, objective="time", split=ForceSplit("exact", drives=D), intervals=10,
                 compiled=False)
    return m, D


@pytest.mark.slow
def test_drive_limits_hold_at_and_between_the_nodes(fastest: tuple) -> None:  # type: ignore[type-arg]
    m, D = fastest
    ph = m[0]
    mech = Mechanism("1R2T", compiled=False)
    # at the nodes: the optimiser's own forces through the numpy model (exact sign)
    q = np.vstack([ph.q[:-1], ph.q[1:]])
    qd = np.vstack([ph.qd[:-1], ph.qd[1:]])
    qdd = np.vstack([ph.qdd, ph.qdd])
    v = np.einsum("nij,nj->ni", mech.jacobian(q), qd)
    out = drive_outputs(D, v, actuator_accelerations(mech, q, qd=qd, qdd=qdd), F=ph.F)
    assert np.all(np.abs(out.w) <= D.w_max * (1 + 1e-9))
    assert np.all(np.abs(out.tm) <= D.envelope(out.w) + 1e-6 * D.peak)
    # the limits bind (else the test could not fail): some torque within 1 % of the envelope
    assert np.max(np.abs(out.tm) / np.maximum(D.envelope(out.w), 1e-9)) > 0.99
    # between the nodes at 20 kHz: the mechanism's own drive-box split finds forces within the envelope everywhere
    tr = ph.sample(20_000)
    sol = solve_trajectory(mech, tr, split=ForceSplit("exact", drives=D))
    assert np.all(sol.feasible)
    w = D.r * np.einsum("nij,nj->ni", mech.jacobian(tr.q), tr.qd)
    assert np.all(np.abs(w) <= D.w_max * (1 + 1e-9))
    # the RMS over the motion of the optimiser's forces carried between the nodes, by the trapezoid at 40 points
    trf, F = forces_between(ph, mech, 40)
    vf = np.einsum("nij,nj->ni", mech.jacobian(trf.q), trf.qd)
    tmf = drive_outputs(D, vf, actuator_accelerations(mech, trf.q, qd=trf.qd, qdd=trf.qdd), F=F).tm
    sq = (tmf**2).reshape(ph.intervals, 41, 4)
    h = ph.duration / ph.intervals / 40
    rms = np.sqrt(np.sum(h * (0.5 * (sq[:, 0] + sq[:, -1]) + sq[:, 1:-1].sum(axis=1)), axis=0) / ph.duration)
    assert np.all(rms <= D.rated * (1 + 1e-6))
    assert m.max_violation <= 1e-9


def _energy_at(motion_phase, drives: Drives, *, regen: bool) -> float:  # type: ignore[no-untyped-def]
    """The transcription's electrical energy [J] at a given motion (its slacks at max(0, .), as set_initial puts
    them): no solve."""
    ph = motion_phase
    prob = OptimalProblem("1R2T", START, END, objective="energy", duration=ph.duration, intervals=ph.intervals,
                          split=ForceSplit("exact", drives=drives), compiled=False, regen=regen)
    tr = prob._tr
    tr.set_initial([WarmStart(q=ph.q, qd=ph.qd, qdd=ph.qdd, F=ph.F, duration=ph.duration)])
    return float(tr.opti.value(tr.cost, tr.opti.initial() + tr.opti.value_parameters()))


@pytest.mark.slow
def test_electrical_energy_with_regen_is_not_above_without(fastest: tuple) -> None:  # type: ignore[type-arg]
    """At one motion the regen energy is at most the plain one (so is the regen optimum: it is at most its value at
    the plain optimum); the plain one is the copper losses plus the positive part of the motors' mechanical power
    of the numpy model at the nodes (trapezoidal, the braking load power times eta)."""
    m, D = fastest
    ph = m[0]
    plain, regen = _energy_at(ph, D, regen=False), _energy_at(ph, D, regen=True)
    assert regen < plain
    mech = Mechanism("1R2T", compiled=False)
    q, qd, qdd = np.vstack([ph.q[:-1], ph.q[1:]]), np.vstack([ph.qd[:-1], ph.qd[1:]]), np.vstack([ph.qdd, ph.qdd])
    v = np.einsum("nij,nj->ni", mech.jacobian(q), qd)
    out = drive_outputs(D, v, actuator_accelerations(mech, q, qd=qd, qdd=qdd), F=ph.F)
    assert out.i is not None and D.R is not None
    P = ph.F * v
    pm = out.tm * out.w - (1 / D.eta - D.eta) * np.minimum(P, 0.0)
    # (the smoothed Coulomb term differs from the exact sign by < c per sample: compare within that)
    slack = ph.duration / ph.intervals / 2 * float(np.sum(D.c * np.abs(out.w)))
    h2 = ph.duration / ph.intervals / 2
    ref = h2 * float(np.sum(np.maximum(pm, 0.0) + D.R * out.i**2))
    assert abs(plain - ref) <= slack + 1e-9 * ref
    ref_regen = h2 * float(np.sum(pm + D.R * out.i**2))
    assert abs(regen - ref_regen) <= slack + 1e-9 * abs(ref_regen)


def test_regen_needs_the_electrical_energy() -> None:
    ideal = Drives([Drive(ratio=1.0, efficiency=1.0, rotor_inertia=0.0, viscous=0.0, coulomb=0.0, peak_torque=50.0,
                          rated_torque=50.0, max_speed=100.0)] * 4)
    with pytest.raises(InputError, match="regen"):
        optimize("1R2T", START, END, objective="energy", duration=1.0, split=ForceSplit("exact", drives=ideal),
                 regen=True, intervals=5)
    with pytest.raises(InputError, match="regen"):
        optimize("1R2T", START, END, objective="time", split=ForceSplit("exact", drives=example_drives()),
                 regen=True, intervals=5)
    with pytest.raises(InputError, match="reserve"):
        optimize("1R2T", START, END, split=ForceSplit("exact", fmin=-5, fmax=5), reserve=1.0, intervals=5)


@pytest.mark.slow
def test_reserved_bounds_are_honoured() -> None:
    split = ForceSplit("exact", fmin=-5.0, fmax=5.0)
    m = optimize("1R2T", START, END, objective="time", split=split, reserve=0.2, intervals=10, compiled=False)
    assert m.reserve == 0.2
    np.testing.assert_allclose(m.split.upper, 4.0)  # the box shrinks about its centre 0: half-width 5 -> 4
    tr = m[0].sample(5000)
    F = solve_trajectory("1R2T", tr, split=ForceSplit("exact", fmin=-4.0, fmax=4.0)).F
    assert np.max(np.abs(F)) <= 4.0 * (1 + 1e-7)
    assert np.max(np.abs(F)) > 3.9  # the reserved bound binds (the full one does not)


@pytest.mark.slow
def test_cli_optimize_with_drives(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    drives = tmp_path / "drives.toml"
    drives.write_text(EXAMPLE_DRIVES_TOML)
    out = tmp_path / "opt.csv"
    rc = main(["optimize", "--mode", "1R2T", "--drives", str(drives), "--objective", "effort", "--duration", "0.5",
               "--intervals", "5", "--rate", "200", "--out", str(out), "--no-plot", "--reserve", "0.1"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "drive sizing" in text and "reserved for feedback: 0.1" in text
    rows = list(csv.DictReader(out.open()))
    assert {"tm1", "w4", "i1", "pe"} <= set(rows[0])
    D = example_drives()
    tm = np.array([[float(r[f"tm{i}"]) for i in range(1, 5)] for r in rows])
    w = np.array([[float(r[f"w{i}"]) for i in range(1, 5)] for r in rows])
    assert np.all(np.abs(tm) <= 0.9 * D.envelope(w) + 1e-9)  # within the derated envelope
    assert main(["optimize", "--mode", "1R2T", "--objective", "time", "--regen", "--drives", str(drives),
                 "--intervals", "4", "--no-plot"]) != 0
    assert math.isfinite(float(rows[-1]["pe"]))
