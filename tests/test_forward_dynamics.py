"""Forward dynamics against inverse dynamics both ways; simulation against a known motion and energy."""

import numpy as np
import pytest
from scipy.integrate import simpson

import rpm_casadi as rc
from rpm_casadi import InputError, Mechanism, WorkspaceError
from rpm_casadi.model.forward_dynamics import forward_dynamics
from rpm_casadi.simulation import rk4, simulate

CENTRES = {"1R2T": [0.1, 0.02, 0.24], "2R1T": [0.1, 0.05, 0.24], "4DOF": [0.1, 0.05, 0.0, 0.24]}


def random_states(mode, rng, n=200):
    k = len(CENTRES[mode])
    q = np.array(CENTRES[mode]) + rng.uniform(-0.04, 0.04, (n, k))
    return q, rng.normal(0, 0.5, (n, k)), rng.normal(0, 3.0, (n, k))


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_inverse_then_forward_gives_qdd_back(mode, rng):
    m = Mechanism(mode)
    q, qd, qdd = random_states(mode, rng)
    F = m.forces(q, qd, qdd)  # tau = M qdd + C qd + G, split by the pseudo-inverse (J^T F = tau)
    assert np.max(np.abs(forward_dynamics(m, q, qd, F) - qdd)) < 1e-9
    assert np.max(np.abs(m.forward_dynamics(q[0], qd[0], F[0]) - qdd[0])) < 1e-9


@pytest.mark.parametrize("mode", ["1R2T", "2R1T", "4DOF"])
def test_forward_then_inverse_gives_JtF_back(mode, rng):
    m = Mechanism(mode)
    q, qd, _ = random_states(mode, rng)
    F = rng.normal(0, 5.0, (len(q), 4))
    qdd = forward_dynamics(m, q, qd, F)
    JtF = np.einsum("nij,ni->nj", m.jacobian(q), F)
    assert np.max(np.abs(m.inverse_dynamics(q, qd, qdd) - JtF)) < 1e-9 * max(1.0, np.max(np.abs(JtF)))


def test_forces_in_the_null_space_of_JT_do_not_move_the_platform(rng):
    # The redundant actuation: internal forces (J^T F = 0) change no acceleration.
    m = Mechanism("1R2T")
    q, qd, _ = random_states("1R2T", rng, 1)
    U = np.linalg.svd(m.jacobian(q[0]))[0]
    F = m.forces(q[0], qd[0], np.zeros(3))
    a = forward_dynamics(m, q[0], qd[0], F)
    assert np.max(np.abs(forward_dynamics(m, q[0], qd[0], F + 7.0 * U[:, 3]) - a)) < 1e-9


def test_forward_dynamics_checks_its_inputs():
    m = Mechanism("1R2T")
    with pytest.raises(WorkspaceError, match="limb 3"):
        forward_dynamics(m, [0.0, 0.0, 0.0], np.zeros(3), np.zeros(4))
    with pytest.raises(InputError, match="F"):
        forward_dynamics(m, [0.1, 0.0, 0.24], np.zeros(3), np.zeros(3))
    with pytest.raises(InputError, match="F"):
        forward_dynamics(m, [0.1, 0.0, 0.24], np.zeros(3), [0, 0, 0, np.nan])
    with pytest.raises(InputError, match="samples"):
        forward_dynamics(m, np.tile([0.1, 0.0, 0.24], (3, 1)), np.zeros((2, 3)), np.zeros(4))


# -- simulation -------------------------------------------------------------------------------


def feedforward(m, motion):
    """The model's forces of ``motion`` at time t (open loop: the state is ignored)."""
    def F(t, q, qd):
        a, b, c = motion.evaluate(t)
        return m.forces(a[0], b[0], c[0])
    return F


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_rk4_follows_the_quintic_with_order_4(mode):
    # The open-loop mechanism is unstable (it falls), so a short, brisk motion: the paper's
    # poses in 0.5 s, rest to rest.
    m = Mechanism(mode)
    motion = rc.paper_motion(mode, duration=0.5)
    errors = []
    for steps in (40, 80, 160):
        t = np.linspace(0.0, motion.duration, steps + 1)
        sim = simulate(m, motion.start, feedforward(m, motion), times=t)
        q_ref, qd_ref, qdd_ref = motion.evaluate(t)
        errors.append(np.max(np.abs(sim.q - q_ref)))
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 1e-4
    assert np.all((order > 3.5) & (order < 4.5)), (errors, order)
    # The recorded accelerations and forces are those of the model at the simulated states.
    assert np.max(np.abs(sim.qdd - qdd_ref)) < 1e-2
    assert np.allclose(sim.F, m.forces(q_ref, qd_ref, qdd_ref))


def test_cvodes_and_rk4_agree_on_sampled_forces():
    m = Mechanism("2R1T")
    motion = rc.paper_motion("2R1T", duration=0.5)
    ts = np.linspace(0.0, 0.5, 251)
    samples = (ts, m.forces(*motion.evaluate(ts)))
    out = np.linspace(0.0, 0.5, 11)
    a = simulate(m, motion.start, samples, times=out, integrator="cvodes")
    b = simulate(m, motion.start, samples, times=out, max_step=ts[1] / 4)
    assert np.max(np.abs(a.q - b.q)) < 1e-7
    assert np.max(np.abs(a.q - motion.evaluate(out)[0])) < 1e-2  # force interpolation error only
    # The same forces as an array at the output times (RK4 sub-steps interpolate them).
    c = simulate(m, motion.start, samples[1], times=ts, integrator="rk4")
    assert np.max(np.abs(c.q[::25] - b.q)) < 1e-6


@pytest.mark.parametrize("integrator, tol", [("rk4", 1e-8), ("cvodes", 1e-7)])  # cvodes: rtol 1e-10, BDF
def test_energy_is_conserved_without_forces(integrator, tol):
    # F = 0: only gravity does work, and it is in U, so T + U stays constant while the
    # mechanism falls (a short horizon, before it leaves the workspace).
    m = Mechanism("1R2T")
    q0, qd0 = np.array([0.05, 0.01, 0.25]), np.array([0.2, 0.05, 0.1])
    t = np.linspace(0.0, 0.15, 151)
    sim = simulate(m, q0, lambda t, q, qd: np.zeros(4), times=t, qd0=qd0, integrator=integrator)
    T, U = m.energy(sim.q, sim.qd)
    assert np.ptp(T) > 1e-3  # it really moves: the kinetic energy changes by more than a mJ
    assert np.max(np.abs((T + U) - (T[0] + U[0]))) < tol


def test_work_of_the_forces_is_the_change_of_energy(rng):
    # With forces: E(t) - E(0) = integral of F . dd/dt, dd/dt = J qd (power balance).
    m = Mechanism("2R1T")
    q0, qd0 = np.array([0.05, 0.05, 0.24]), np.array([0.1, -0.1, 0.05])
    F0 = m.forces(q0, np.zeros(3), np.zeros(3))  # the static load, plus a wobble

    def F(t, q, qd):
        return F0 + 2.0 * np.sin(20 * t + np.arange(4))

    t = np.linspace(0.0, 0.2, 401)
    sim = simulate(m, q0, F, times=t, qd0=qd0)
    T, U = m.energy(sim.q, sim.qd)
    power = np.einsum("ni,nij,nj->n", sim.F, m.jacobian(sim.q), sim.qd)
    work = simpson(power, x=t)
    assert abs((T[-1] + U[-1]) - (T[0] + U[0]) - work) < 1e-8


def test_leaving_the_workspace_is_a_workspace_error():
    m = Mechanism("1R2T")
    # Free fall from a low pose: the platform ends up below the base.
    with pytest.raises(WorkspaceError, match=r"leaves the workspace .*t = ") as err:
        simulate(m, [0.0, 0.0, 0.15], lambda t, q, qd: np.zeros(4), times=np.linspace(0, 2, 201))
    # One state at a time: no "at sample 0" of the one-row batch it was checked as (issue 18, item 18).
    assert "at sample" not in str(err.value)


@pytest.mark.parametrize("kw, match", [
    ({"integrator": "euler"}, "integrator"),
    ({"max_step": 1e-9}, "max_step: the simulation would take 1e\\+08 integration steps"),
    ({"times": [0.0]}, "times"),
    ({"times": [0.0, 0.1, 0.05]}, "times"),
    ({"q0": [0.1, 0.0]}, "q0"),
    ({"forces": lambda t, q, qd: np.zeros(3)}, "F"),
    ({"forces": (np.array([0.0, 0.05]), np.zeros((2, 4)))}, "cover"),
    ({"forces": np.zeros((5, 4))}, "samples"),
    ({"max_step": -1.0}, "max_step"),
    ({"interpolation": "spline"}, "interpolation"),
])
def test_simulate_checks_its_inputs(kw, match):
    m = Mechanism("1R2T")
    args = {"q0": [0.05, 0.0, 0.24], "qd0": np.zeros(3), "forces": lambda t, q, qd: np.zeros(4),
            "times": np.linspace(0, 0.1, 11), **kw}
    with pytest.raises(InputError, match=match):
        simulate(m, **args)


def test_rk4_is_exact_to_order_4_on_a_scalar_ode():
    # dx/dt = x: RK4 gives (1 + h + h^2/2 + h^3/6 + h^4/24)^K, error O(h^4) against exp.
    t = np.linspace(0, 1, 11)
    X = rk4(lambda t, x: x, [1.0], t)
    h = 0.1
    assert np.allclose(X[:, 0], (1 + h + h**2 / 2 + h**3 / 6 + h**4 / 24) ** np.arange(11), rtol=1e-14)


def test_a_step_count_beyond_the_cap_is_refused_before_any_step():
    """Issue 18, item 11: max_step=1e-9 over 0.1 s would take 1e8 RK4 steps (minutes); refused at once."""
    import time

    m = Mechanism("1R2T")
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="max_step"):
        simulate(m, [0.05, 0.0, 0.24], lambda t, q, qd: np.zeros(4), times=[0.0, 0.1], max_step=1e-300)
    assert time.perf_counter() - t0 < 1.0


def test_simulated_motion_is_a_motion():
    """SimulatedMotion satisfies MotionLike: evaluate interpolates (exact at the samples), sample gives a Trajectory."""
    m = Mechanism("1R2T")
    motion = rc.paper_motion("1R2T", duration=0.5)
    t = np.linspace(0.0, 0.5, 51)
    sim = simulate(m, motion.start, feedforward(m, motion), times=t)
    assert isinstance(sim, rc.MotionLike)
    assert (sim.t0, sim.t_end, sim.duration, sim.mode.name) == (0.0, 0.5, 0.5, "1R2T")
    q, qd, qdd = sim.evaluate(t)
    assert np.allclose(q, sim.q, atol=1e-15) and np.allclose(qd, sim.qd, atol=1e-15)
    assert np.allclose(qdd, sim.qdd, rtol=1e-9, atol=1e-9)
    # Between the samples: close to the reference motion it tracks open loop (h = 10 ms, Hermite error h^4).
    mid = t[:-1] + 0.005
    qm, qdm, _ = sim.evaluate(mid)
    qr, qdr, _ = motion.evaluate(mid)
    assert np.max(np.abs(qm - qr)) < 1e-3 and np.max(np.abs(qdm - qdr)) < 1e-2
    # And consistent with a simulation through the midpoints (early on, before the open-loop drift grows).
    fine = simulate(m, motion.start, feedforward(m, motion), times=np.sort(np.concatenate([t, mid])))
    assert np.max(np.abs(qm - fine.q[1::2])[:10]) < 1e-6
    traj = sim.sample(200.0)
    assert isinstance(traj, rc.Trajectory) and len(traj.t) == 101 and np.allclose(traj.q[-1], sim.q[-1])
    with pytest.raises(InputError, match="within the simulated"):
        sim.evaluate([0.6])


def _reference_tracking(mech, motion, feedforward_at, steps, wn, zeta, feedback=True):
    """The feedforward + PD RK4 loop as the verification harness wrote it before it moved into
    rpm_casadi.simulation.track: its own RK4, the stages at t_k, t_k + h/2, t_k + h."""
    n = mech.mode.dof
    h = motion.duration / steps
    M0 = mech.mass_matrix(motion.evaluate([motion.t0])[0][0])

    def rhs(k2, x):
        q, qd = x[:n], x[n:]
        F = feedforward_at(motion.t0 + k2 * h / 2)
        if feedback:
            qr, qdr, _ = motion.evaluate([motion.t0 + k2 * h / 2])
            tau = -M0 @ (wn**2 * (q - qr[0]) + 2 * zeta * wn * (qd - qdr[0]))
            J = mech.jacobian(q)
            F = F + J @ np.linalg.solve(J.T @ J, tau)  # pinv split, unit weights
        Mq = mech.mass_matrix(q)
        hq = mech.coriolis(q, qd) + mech.gravity(q)
        return np.concatenate([qd, np.linalg.solve(Mq, mech.jacobian(q).T @ F - hq)])

    q0, qd0, _ = motion.evaluate([motion.t0])
    x = np.concatenate([q0[0], qd0[0]])
    X = [x]
    for k in range(steps):
        k1 = rhs(2 * k, x)
        k2 = rhs(2 * k + 1, x + 0.5 * h * k1)
        k3 = rhs(2 * k + 1, x + 0.5 * h * k2)
        k4 = rhs(2 * k + 2, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        X.append(x)
    return np.array(X)


@pytest.mark.parametrize("feedback", [True, False])
def test_track_is_the_harness_loop_on_the_shared_rk4(feedback):
    """Issue 17, item 9: the tracking simulation moved onto simulation.rk4 gives the old loop's results."""
    from rpm_casadi.simulation import track
    from rpm_casadi.verification.harness.simulation import simulate as harness_simulate

    m = Mechanism("2R1T")
    motion = rc.paper_motion("2R1T", 0.5)

    def ff_at(tt):
        a, b, c = motion.evaluate([tt])
        return m.forces(a, b, c)[0]

    # Closed loop a feedforward 5 % off, so that the PD has something to correct (open loop it would fall).
    c = 1.05 if feedback else 1.0
    X = _reference_tracking(m, motion, lambda tt: c * ff_at(tt), 40, 2 * np.pi * 5, 1.0, feedback)
    r = track(m, motion, steps=40, feedback=feedback, feedforward=lambda t: c * m.forces(*motion.evaluate(t)))
    assert np.allclose(r.q, X[:, :3], rtol=0, atol=1e-12) and np.allclose(r.qd, X[:, 3:], rtol=0, atol=1e-10)
    assert (r.feedback_share > 0.01) == feedback
    # The harness (plant "model") is track with the model's feedforward: its old loop's numbers.
    X0 = _reference_tracking(m, motion, ff_at, 40, 2 * np.pi * 5, 1.0, feedback)
    h = harness_simulate(motion, steps=40, plant="model", feedback=feedback)
    assert np.allclose(h.q, X0[:, :3], rtol=0, atol=1e-12) and h.plant == "model"
