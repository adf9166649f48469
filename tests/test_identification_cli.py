"""``rpm-casadi identify`` and ``rpm-casadi excite``, in-process; and the excitation motion."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import rpm_casadi as rc
from reference import splittable
from rpm_casadi.cli.main import main
from rpm_casadi.identification import excitation, identify, inertial_vector, read_measurement, regressor
from rpm_casadi.io.forces_csv import read_forces_csv
from rpm_casadi.io.table import table_text

P = rc.DEFAULT_PARAMETERS
TRUE = P.replace(m_platform=P.m_platform * 1.4, m_links=tuple(np.multiply(P.m_links, (0.6, 1.35, 1.5))),
                 m_sliders=tuple(np.multiply(P.m_sliders, (1.5, 0.7, 1.3))))
SIGMA = np.array([0.02, 0.02, 0.02, 0.002])


def _measured_csv(tmp_path, name, amp, w, rng, *, rates=True, N=1200):
    """A solve-format CSV of a motion of TRUE with noisy f1..f4 (the forces by `rpm-casadi solve`)."""
    t = np.linspace(0.0, 3.0, N)
    ph = np.outer(t, w)
    q = np.array([0.05, -0.01, 0.24]) + np.multiply(amp, np.sin(ph))
    motion = tmp_path / f"{name}-motion.csv"
    motion.write_text(table_text(["t", "theta", "x", "z"], [t, *q.T]))
    truefile = tmp_path / "true.toml"
    TRUE.save(truefile)
    out = tmp_path / f"{name}-solve.csv"
    assert main(["solve", "--trajectory", str(motion), "--mode", "1R2T", "--params", str(truefile),
                 "--out", str(out), "--no-plot"]) == 0
    cols = read_forces_csv(out)
    F = np.column_stack([cols[f"f{i}"] for i in range(1, 5)])
    noisy = F + SIGMA * rng.standard_normal(F.shape)
    keep = [h for h in cols if h not in ("f1", "f2", "f3", "f4")]
    if not rates:
        keep = [h for h in keep if not h.startswith("d") or h.startswith("d") and h[1:].isdigit()]
    meas = tmp_path / f"{name}.csv"
    meas.write_text(table_text(keep + ["f1", "f2", "f3", "f4"], [cols[h] for h in keep] + list(noisy.T)))
    return meas, F


def test_identify_command(tmp_path, rng, capsys):
    fit, _ = _measured_csv(tmp_path, "fit", (0.1, 0.03, 0.02), (3.1, 4.3, 5.7), rng)
    held, held_true = _measured_csv(tmp_path, "held", (0.08, 0.04, 0.015), (2.3, 5.1, 3.7), rng, rates=False,
                                    N=250)  # (the spline's smoothing choice costs O(N) Python work per trial)
    out = tmp_path / "fitted.toml"
    capsys.readouterr()
    assert main(["identify", str(fit), "--mode", "1r2t", "--out", str(out), "--validate", str(held),
                 "--plot", str(tmp_path / "fit.png")]) == 0
    text = capsys.readouterr().out
    assert "held-out" in text and "f4:" in text and "not identifiable" in text
    assert main(["identify", str(fit), "--mode", "1R2T", "--out", str(tmp_path / "f2.toml"), "--friction"]) == 0
    assert "coulomb[4]" in capsys.readouterr().out
    assert (tmp_path / "fit.png").stat().st_size > 1000
    body = out.read_text()
    assert body.startswith("# Fitted by `rpm-casadi identify`") and "# fit: residual RMS" in body
    fitted = rc.load_parameters(out)  # loads back as --params
    # The fitted model predicts the held-out motion's noise-free forces far inside the noise.
    d = read_measurement(held, mode="1R2T")
    pred = rc.Mechanism("1R2T", fitted, compiled=False).forces(d.q, d.qd, d.qdd)
    # the file's rates were dropped: the spline trims the ends, align the truth by time
    tt = read_forces_csv(held)["t"]
    truth = held_true[np.searchsorted(tt, d.t)]
    assert np.all(np.sqrt(np.mean((pred - truth) ** 2, axis=0)) < 0.5 * SIGMA)
    # The same as the Python call.
    res = identify("1R2T", [str(fit)], compiled=False)
    np.testing.assert_allclose(inertial_vector(fitted), res.pi, rtol=1e-9, atol=1e-12)


def test_encoder_file_gives_the_poses_by_forward_kinematics(tmp_path, rng, capsys):
    """A file of t, d1..d4 (a machine's encoders) and f1..f4: the poses are those of the motion
    (1e-9), the fit equals the fit of the same file with poses, the command takes it, and a line whose
    d is out of reach is named."""
    poses, _ = _measured_csv(tmp_path, "held", (0.08, 0.04, 0.015), (2.3, 5.1, 3.7), rng, rates=False, N=250)
    cols = read_forces_csv(poses)
    names = ["t", "d1", "d2", "d3", "d4", "f1", "f2", "f3", "f4"]
    enc = tmp_path / "encoders.csv"
    enc.write_text(table_text(names, [cols[h] for h in names]))
    a, b = read_measurement(poses, mode="1R2T"), read_measurement(enc, mode="1R2T")
    assert np.max(np.abs(a.q - b.q)) < 1e-9 and np.max(np.abs(a.qdd - b.qdd)) < 1e-4
    ra, rb = identify("1R2T", a, compiled=False), identify("1R2T", b, compiled=False)
    np.testing.assert_allclose(rb.pi, ra.pi, rtol=1e-5, atol=1e-8)
    moded = tmp_path / "encoders-mode.csv"  # the mode from a mode column, no --mode
    moded.write_text(table_text(["mode", *names], [np.array(["1R2T"] * len(cols["t"])), *(cols[h] for h in names)]))
    assert main(["identify", str(moded), "--out", str(tmp_path / "e.toml")]) == 0
    assert main(["identify", str(enc), "--out", str(tmp_path / "n.toml")]) == 2  # d1..d4 alone: no mode
    assert "need the mode" in capsys.readouterr().err
    with pytest.raises(rc.InputError, match="need the mode"):
        read_measurement(enc)
    far = {h: cols[h].copy() for h in names}
    far["d3"][7] += 1.0
    (tmp_path / "far.csv").write_text(table_text(names, [far[h] for h in names]))
    with pytest.raises(rc.RpmError, match="far.csv, line 9"):
        read_measurement(tmp_path / "far.csv", mode="1R2T")


def test_identify_command_errors(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,theta,x,z\n0,0,0,0.24\n1,0,0,0.24\n")
    assert main(["identify", str(bad), "--mode", "1R2T", "--out", str(tmp_path / "o.toml")]) == 2
    assert "f1" in capsys.readouterr().err
    assert main(["identify", str(bad), "--mode", "4DOF", "--out", str(tmp_path / "o.toml")]) == 2


def test_excite_command_feeds_solve(tmp_path):
    out = tmp_path / "excite.csv"
    # (1 s, 2 harmonics at 200 Hz: the optimisation converges in a third of the time of 2 s and 3 harmonics, which
    # reach SLSQP's iteration limit; what is checked is that the command's file is one that solve reads.)
    assert main(["excite", "--mode", "1R2T", "--duration", "1", "--harmonics", "2", "--rate", "200",
                 "--out", str(out)]) == 0
    assert main(["solve", "--trajectory", str(out), "--mode", "1R2T", "--out", str(tmp_path / "s.csv"),
                 "--no-plot"]) == 0


@functools.lru_cache(maxsize=2)
def _free_excitation(mode):
    """The unbounded excitation of 3 s, 4 harmonics (40 instants, 25 SLSQP iterations: enough here, and a fifth
    of the default's time): one optimisation per mode for the tests below (they run on one xdist worker, group
    "excitation")."""
    return excitation(mode, duration=3.0, harmonics=4, samples=40, maxiter=25)


@pytest.mark.slow
@pytest.mark.xdist_group("excitation")
@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_excitation_conditions_better_than_paper_motion(mode):
    ex = _free_excitation(mode)
    m = ex.motion
    for t in (0.0, m.duration):  # at rest at q0, both ends
        q, qd, qdd = m.evaluate([t])
        np.testing.assert_allclose(q[0], m.q0, atol=1e-12)
        np.testing.assert_allclose(qd[0], 0, atol=1e-12)
        np.testing.assert_allclose(qdd[0], 0, atol=1e-10)
    assert isinstance(m, rc.MotionLike) and m.t_end == m.duration == 3.0
    tr = m.sample(2000.0)
    rc.Mechanism(mode, compiled=False).state(tr.q, tr.qd, tr.qdd, base=False)  # inside every limit
    cols = list(ex.base.independent)

    def cond(q, qd, qdd):
        A = regressor(mode, q, qd, qdd, params=P)[:, :, cols].reshape(-1, len(cols))
        return np.linalg.cond(A / np.linalg.norm(A, axis=0))

    at1k = m.sample(1000.0)
    assert cond(at1k.q, at1k.qd, at1k.qdd) == pytest.approx(ex.cond, rel=1e-9)
    paper = rc.paper_motion(mode, 3.0).sample(500.0)
    assert ex.cond < 0.3 * cond(paper.q, paper.qd, paper.qdd)


def _splittable(mech, tr, lo, hi):
    """Per sample of ``tr``: whether some split of its forces lies in [lo, hi] (:func:`reference.splittable`)."""
    st = mech.state(tr.q, tr.qd, tr.qdd)
    return splittable(st.J, st.tau, lo, hi)


@pytest.mark.slow
@pytest.mark.xdist_group("excitation")
def test_excitation_within_force_bounds():
    """Bounds tighter than the forces of the unbounded excitation (f1 reaches about -2.6 N there):
    with the exact split, the forces of the result can be split within them at 1 kHz (a numpy
    null-space check), those of the free excitation cannot."""
    lo, hi = np.array([-2.3, -2.6, -2.6, -0.3]), np.array([-1.5, -1.5, -1.5, 0.6])
    ex = excitation("1R2T", duration=3.0, harmonics=4, split=rc.ForceSplit("exact", fmin=lo, fmax=hi), samples=40,
                    maxiter=25)
    mech = rc.Mechanism("1R2T", compiled=False)
    assert _splittable(mech, ex.motion.sample(1000.0), lo, hi).all()
    assert not _splittable(mech, _free_excitation("1R2T").motion.sample(1000.0), lo, hi).all()


def test_identify_command_with_drives(tmp_path, rng, capsys):
    """Motor torques tm1..tm4 and --drives: the motor-side friction of the drives file comes back."""
    from rpm_casadi.drives import EXAMPLE_DRIVES_TOML, drive_outputs, example_drives
    from rpm_casadi.mechanism.drive_bounds import actuator_accelerations

    _, F = _measured_csv(tmp_path, "fit", (0.1, 0.03, 0.02), (3.1, 4.3, 5.7), rng)
    cols = read_forces_csv(tmp_path / "fit-solve.csv")
    names = ("theta", "x", "z")
    q = np.column_stack([cols[c] for c in names])
    qd = np.column_stack([cols[f"d{c}"] for c in names])
    qdd = np.column_stack([cols[f"dd{c}"] for c in names])
    mech = rc.Mechanism("1R2T", TRUE, compiled=False)
    drives = example_drives()
    dd = np.einsum("kin,kn->ki", mech.jacobian(q), qd)
    tm = drive_outputs(drives, dd, actuator_accelerations(mech, q, qd=qd, qdd=qdd), F=F).tm
    data = tmp_path / "torques.csv"
    data.write_text(table_text(["t", "mode", *names, *(f"d{c}" for c in names), *(f"dd{c}" for c in names),
                                "tm1", "tm2", "tm3", "tm4"], [cols["t"], cols["mode"], *q.T, *qd.T, *qdd.T, *tm.T]))
    (tmp_path / "drives.toml").write_text(EXAMPLE_DRIVES_TOML)
    capsys.readouterr()
    assert main(["identify", str(data), "--mode", "1R2T", "--drives", str(tmp_path / "drives.toml"),
                 "--out", str(tmp_path / "fitted.toml")]) == 0
    out = capsys.readouterr().out
    assert "drive.1: viscous = " + f"{drives.b[0]:.6g}" in out
    assert main(["identify", str(data), "--mode", "1R2T", "--out", str(tmp_path / "f2.toml")]) == 2


def test_identify_writes_fitted_drives_file_that_solve_reads(tmp_path, capsys):
    """solve --drives (drives unlike the prior's) gives tm1..tm4; identify --drives --fit drives writes the
    fitted drives file next to --out, its Jm, b, c those of the truth (exact data), and solve --drives reads it."""
    import dataclasses

    from rpm_casadi.drives import Drives, drives_toml, example_drives, load_drives

    prior = example_drives()
    truth = Drives([dataclasses.replace(d, rotor_inertia=d.rotor_inertia * k, viscous=d.viscous * (2 - k),
                                        coulomb=d.coulomb * k)
                    for d, k in zip(prior.drives, (1.3, 0.7, 1.5, 1.2), strict=True)])
    (tmp_path / "truth.toml").write_text(drives_toml(truth))
    (tmp_path / "prior.toml").write_text(drives_toml(prior))
    TRUE.save(tmp_path / "true.toml")
    t = np.linspace(0.0, 3.0, 300)
    q = np.array([0.05, -0.01, 0.24]) + np.multiply((0.1, 0.03, 0.02), np.sin(np.outer(t, (3.1, 4.3, 5.7))))
    (tmp_path / "motion.csv").write_text(table_text(["t", "theta", "x", "z"], [t, *q.T]))
    solved = tmp_path / "solved.csv"
    assert main(["solve", "--trajectory", str(tmp_path / "motion.csv"), "--mode", "1R2T", "--params",
                 str(tmp_path / "true.toml"), "--drives", str(tmp_path / "truth.toml"), "--out", str(solved),
                 "--no-plot"]) == 0
    cols = read_forces_csv(solved)
    keep = ["t", "mode", "theta", "x", "z", "dtheta", "dx", "dz", "ddtheta", "ddx", "ddz", "tm1", "tm2", "tm3", "tm4"]
    data = tmp_path / "torques.csv"
    data.write_text(table_text(keep, [cols[h] for h in keep]))
    capsys.readouterr()
    assert main(["identify", str(data), "--mode", "1R2T", "--drives", str(tmp_path / "prior.toml"), "--fit", "drives",
                 "--params", str(tmp_path / "true.toml"), "--out", str(tmp_path / "fitted.toml")]) == 0
    out = capsys.readouterr().out
    assert "fitted-drives.toml" in out and "rotor_inertia = " in out
    fitted = load_drives(tmp_path / "fitted-drives.toml")
    np.testing.assert_allclose(fitted.Jm, truth.Jm, rtol=1e-8)
    np.testing.assert_allclose(np.vstack([fitted.b, fitted.c]), np.vstack([truth.b, truth.c]), rtol=1e-8)
    assert (tmp_path / "fitted-drives.toml").read_text().startswith("# Drives fitted by `rpm-casadi identify`")
    assert main(["solve", "--mode", "1R2T", "--duration", "1", "--rate", "100", "--drives",
                 str(tmp_path / "fitted-drives.toml"), "--out", str(tmp_path / "again.csv"), "--no-plot"]) == 0
    assert main(["identify", str(data), "--mode", "1R2T", "--fit", "drives", "--out", str(tmp_path / "x.toml")]) == 2
