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


def _least_norm(mech: Mechanism, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The least-norm solution of ``J^T F = tau`` (a pseudo-inverse) at K instants (K, 4), and J (K, 4, 3)."""
    J = mech.jacobian(q)
    tau = np.asarray(mech.state(q, qd, qdd, base=False).batched().tau, dtype=float)
    F0 = np.einsum("kij,kj->ki", np.linalg.pinv(np.transpose(J, (0, 2, 1))), tau)
    return F0, J


def _null(J: np.ndarray) -> np.ndarray:
    """A unit null vector of each J^T (K, 4), from an SVD (its sign arbitrary)."""
    return np.linalg.svd(np.transpose(J, (0, 2, 1)))[2][:, -1, :]


def _reference_energy(mech: Mechanism, D: Drives, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, F: np.ndarray,
                      T: float, points: int, *, regen: bool, smooth: bool) -> float:
    """The electrical energy [J] of a node motion (q, qd (N + 1, 3), qdd (N, 3), F (2N, 4) as OptimalPhase) with
    numpy only: ``points + 1`` samples an interval of the piecewise quadratic, the forces carried between the
    nodes (least-norm plus ``s n``, n signed like the null vector at the interval's start, s linear between the
    null-space coordinates of the end forces), the drive model written out (smoothed sign or exact); Simpson's
    rule for points = 2, else trapezoidal."""
    N = len(qdd)
    h = T / N
    frac = np.arange(points + 1) / points
    total = 0.0
    for k in range(N):
        tau = (h * frac)[:, None]
        qs = q[k] + tau * qd[k] + 0.5 * tau**2 * qdd[k]
        qds = qd[k] + tau * qdd[k]
        qdds = np.repeat(qdd[k][None], points + 1, axis=0)
        F0, J = _least_norm(mech, qs, qds, qdds)
        n = _null(J)
        n *= np.sign(np.sum(n * n[0], axis=1))[:, None]
        s = (1 - frac) * (n[0] @ F[k]) + frac * (n[-1] @ F[N + k])
        Fs = F0 + s[:, None] * n
        v = np.einsum("kij,kj->ki", J, qds)
        acc = actuator_accelerations(mech, qs, qd=qds, qdd=qdds)
        w = D.r * v
        sg = np.tanh(w / (SIGN_EPS * D.w_max)) if smooth else np.sign(w)
        tm = Fs / (D.r * D.eta) + D.Jm * D.r * acc + D.b * w + D.c * sg
        P = Fs * v
        pm = tm * w - (1 / D.eta - D.eta) * np.minimum(P, 0.0)
        assert D.R is not None and D.kt is not None
        p = np.sum((pm if regen else np.maximum(pm, 0.0)) + D.R * (tm / D.kt) ** 2, axis=1)
        if points == 2:
            total += h / 6 * (p[0] + 4 * p[1] + p[2])
        else:
            total += h / points * (0.5 * (p[0] + p[-1]) + p[1:-1].sum())
    return total


def test_electrical_energy_quadrature_against_numpy(rng: np.random.Generator) -> None:
    """At a known motion (seeded random accelerations, forces J^T F = tau with a random null-space part) the
    transcription's electrical energy is Simpson's rule with the forces carried to the midpoints, computed here
    with numpy; with regen it is not above the one without (p <= max(0, p) at every point)."""
    D, N, T = _drives(), 6, 0.5
    mech = Mechanism("1R2T", compiled=False)
    h = T / N
    qdd = rng.normal(size=(N, 3)) * [0.4, 0.05, 0.05]
    q, qd = [np.asarray(START, dtype=float)], [np.zeros(3)]
    for k in range(N):
        q.append(q[-1] + h * qd[-1] + h**2 / 2 * qdd[k])
        qd.append(qd[-1] + h * qdd[k])
    qn, qdn = np.array(q), np.array(qd)
    cq, cqd, cqdd = np.vstack([qn[:-1], qn[1:]]), np.vstack([qdn[:-1], qdn[1:]]), np.vstack([qdd, qdd])
    F0, J = _least_norm(mech, cq, cqd, cqdd)
    F = F0 + rng.normal(size=(2 * N, 1)) * 30.0 * _null(J)
    values = {}
    for regen in (False, True):
        prob = OptimalProblem("1R2T", START, END, objective="energy", duration=T, intervals=N,
                              split=ForceSplit("exact", drives=D), compiled=False, regen=regen)
        tr, opti = prob._tr, prob._tr.opti
        tr.set_initial([WarmStart(q=qn, qd=qdn, qdd=qdd, F=F, duration=T)])
        for slack, power in tr.phases[0].drive_slack:  # each slack exactly at max(0, .) (set_initial adds 1e-6)
            opti.set_initial(slack, np.maximum(np.asarray(opti.value(power, opti.initial() + opti.value_parameters())),
                                               0.0))
        values[regen] = float(opti.value(tr.cost, opti.initial() + opti.value_parameters()))
        ref = _reference_energy(mech, D, qn, qdn, qdd, F, T, 2, regen=regen, smooth=True)
        assert values[regen] == pytest.approx(ref, rel=1e-9, abs=1e-12)
    assert values[True] < values[False]


@pytest.mark.slow
def test_regen_optimum_matches_its_exact_resampling(caplog: pytest.LogCaptureFixture) -> None:
    """At 10 intervals of 0.5 s (where the trapezoidal rule let regen report a large negative energy) the optimum's
    energy is within 2 % of the motion's energy resampled at 20 kHz with the exact model, computed here with
    numpy; ``energy_check`` is that resampling; a wrong objective logs the warning."""
    from rpm_casadi.optimal.drive_terms import energy_check

    D = example_drives()
    m = optimize("1R2T", START, END, objective="energy", duration=0.5, split=ForceSplit("exact", drives=D),
                 intervals=10, regen=True, compiled=False)
    ph, mech = m[0], Mechanism("1R2T", compiled=False)
    ref = _reference_energy(mech, D, ph.q, ph.qd, ph.qdd, ph.F, ph.duration, 1000, regen=True, smooth=False)
    assert ref > 0  # (raising a mass at rest to rest costs energy)
    assert m.objective_value == pytest.approx(ref, rel=0.02)
    assert m.energy_check == pytest.approx(ref, rel=1e-6)
    with caplog.at_level("WARNING", logger="rpm_casadi"):
        energy_check(m.phases, [mech], D, regen=True, objective=0.5 * ref)
    assert "use more intervals" in caplog.text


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
