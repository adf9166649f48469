"""The mechanism's range limits: one check at every entry point, errors naming the limit.

The limited quantities are recomputed here from the geometry of docs/model.md in plain numpy
(not the package's CasADi graph), and every entry point (Mechanism, solve, dme, the time-optimal
path, forward kinematics, the CLI) is shown to reject a pose just outside a tightened limit.
"""

import math
import sys

import numpy as np
import pytest

import rpm_casadi as rc
from rpm_casadi import Mechanism, Parameters, WorkspaceError
from rpm_casadi.analysis import dme_map
from rpm_casadi.description.workspace import LIMIT_LIMBS, LIMIT_NAMES
from rpm_casadi.trajectories.paper import paper_motion

DEG = math.pi / 180
P = rc.DEFAULT_PARAMETERS
POSE = {"1R2T": np.array([5 * DEG, -0.01, 0.24]), "2R1T": np.array([4 * DEG, 6 * DEG, 0.24])}


def reference_quantities(q4, p=P):
    """z, d1-d4, link-to-slider-axis and link-to-platform-normal angles, from docs/model.md alone."""
    theta, phi, x, z = q4
    ct, st, cp, sp = math.cos(theta), math.sin(theta), math.cos(phi), math.sin(phi)
    R = np.array([[ct, 0, st], [0, 1, 0], [-st, 0, ct]]) @ np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    o = np.array([x, 0.0, z])
    B = [o + R @ np.array(b) for b in ((-p.a, 0, 0), (p.a, 0, 0), (0, p.a, 0))]
    along = [math.sqrt(p.L**2 - B[0][2] ** 2), math.sqrt(p.L**2 - B[1][2] ** 2),
             math.sqrt(p.L**2 - B[2][0] ** 2 - B[2][2] ** 2)]
    d = [-B[0][0] + along[0], B[1][0] + along[1], B[2][1] + along[2], math.atan2(B[2][0], B[2][2])]
    P_ = [np.array([-d[0], 0, 0]), np.array([d[1], 0, 0]), np.array([0, d[2], 0])]
    n = [(B[i] - P_[i]) / p.L for i in range(3)]
    # Angle to the slider axis pointing towards the platform: limb 1 +x, limb 2 -x, limb 3 -y.
    axes = [np.array([1.0, 0, 0]), np.array([-1.0, 0, 0]), np.array([0, -1.0, 0])]
    base = [math.acos(np.clip(n[i] @ axes[i], -1, 1)) * (1 if i == 2 or n[i][2] >= 0 else -1) for i in range(3)]
    w = R[:, 2]
    top = [math.acos(np.clip(n[i] @ w, -1, 1)) for i in range(3)]
    return np.array([z, *d, *base, *top])


def unlimited():
    free = (-np.inf, np.inf)
    return Parameters(z_min=-np.inf, d1_range=free, d2_range=free, d3_range=free, d4_range=free,
                      base_joint_range=(free,) * 3, platform_joint_range=(free,) * 3)


def tightened(k, value, side, p=P, gap=1e-3):
    """Parameters whose limit k excludes ``value`` by ``gap`` on ``side`` ('hi': value above, 'lo': below)."""
    name = LIMIT_NAMES[k]
    if name == "z":
        return p.replace(z_min=value + gap)
    lo, hi = (value + gap, value + 2 * gap) if side == "lo" else (value - 2 * gap, value - gap)
    if k <= 4:
        return p.replace(**{f"d{k}_range": (lo, hi)})
    field = "base_joint_range" if k <= 7 else "platform_joint_range"
    rows = list(getattr(p, field))
    rows[(k - 5) % 3] = (lo, hi)
    return p.replace(**{field: tuple(rows)})


def test_the_model_graph_computes_the_reference_quantities(rng):
    for mode, lo, hi in (("1R2T", [-0.3, -0.05, 0.15], [0.3, 0.05, 0.3]),
                         ("2R1T", [-0.3, -0.3, 0.15], [0.3, 0.3, 0.3])):
        m = Mechanism(mode, unlimited())
        q = rng.uniform(lo, hi, size=(40, 3))
        fn = m.functions["limits"]
        for qi, q4 in zip(q, m.to_q4(q), strict=True):
            got = np.asarray(fn(qi)).ravel()
            assert np.allclose(got, reference_quantities(q4), atol=1e-12, rtol=0), (mode, qi)


@pytest.mark.parametrize("k", range(len(LIMIT_NAMES)))
@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_each_limit_triggers_at_every_entry_point_naming_it(mode, k):
    name = LIMIT_NAMES[k]
    q = POSE[mode]
    ref = reference_quantities(Mechanism(mode).to_q4(q))
    side = "lo" if name == "z" else ("hi" if k % 2 else "lo")
    p = tightened(k, ref[k], side)
    m = Mechanism(mode, p)
    with pytest.raises(WorkspaceError, match=f"limit {name}: {name} = ") as exc:
        m.ik(q)
    e = exc.value
    assert (e.limit, e.limb, e.index) == (name, LIMIT_LIMBS[k], None)
    assert e.value == pytest.approx(ref[k], abs=1e-12)
    assert e.shortfall == pytest.approx(1e-3, rel=1e-6) and "by " in str(e)
    # The same check in every method and entry point, batched with the sample index.
    batch = np.array([q, q])
    for call in (lambda: m.jacobian(batch), lambda: m.mass_matrix(batch), lambda: m.gravity(batch),
                 lambda: m.inverse_dynamics(batch, np.zeros(3), np.zeros(3)),
                 lambda: m.state(batch, np.zeros(3), np.zeros(3)),
                 lambda: m.forces(batch, np.zeros(3), np.zeros(3)), lambda: m.check_reach(batch)):
        with pytest.raises(WorkspaceError, match=f"limit {name}") as exc:
            call()
        assert exc.value.limit == name and exc.value.index == 0
    # Forward kinematics: d of the pose (computed without limits) has its solution outside them.
    d = Mechanism(mode, unlimited()).ik(q)
    with pytest.raises(WorkspaceError, match=f"forward kinematics .*limit {name}") as exc:
        m.fk(d, q)
    assert exc.value.limit == name


def test_solve_trajectory_and_time_optimal_path_name_the_limit():
    mode, q0 = "1R2T", POSE["1R2T"]
    p = tightened(1, reference_quantities(Mechanism(mode).to_q4(q0))[1], "hi")  # d1 above its stroke
    motion = rc.QuinticMotion(rc.get_mode(mode), tuple(q0), (0.0, 0.0, 0.23), duration=1.0)
    with pytest.raises(WorkspaceError, match=r"motion at t = 0 s: .*limit d1") as exc:
        rc.solve_trajectory(motion.mode, motion.sample(50), params=p)
    assert exc.value.limit == "d1" and exc.value.index == 0
    path = rc.SegmentPath(q0, [0.0, 0.0, 0.23], mode=mode)
    with pytest.raises(WorkspaceError, match=r"path position s = 0: .*limit d1") as exc:
        rc.time_optimal(path, Mechanism(mode, p), split=rc.ForceSplit("exact", fmin=-50, fmax=50), grid=20)
    assert exc.value.limit == "d1"


def test_below_the_base_and_tipped_over_are_rejected_by_default():
    m = Mechanism("1R2T")
    with pytest.raises(WorkspaceError, match="limit z") as exc:
        m.ik([0.1, -0.02, -0.25])  # the mirror image of a reachable pose below the base
    assert exc.value.limit == "z" and exc.value.limb is None and exc.value.shortfall == pytest.approx(0.25)
    with pytest.raises(WorkspaceError, match="limit platform_joint"):
        m.ik([90 * DEG, 0.0, 0.2])


def test_paper_motions_and_default_dme_grids_are_within_the_default_limits():
    for mode in ("1R2T", "2R1T"):
        traj = paper_motion(mode).sample(200)
        Mechanism(mode).check_reach(traj.q)
        rc.solve_trajectory(traj.mode, traj)
        c = dme_map(mode).counts()  # the default grid of rpm-casadi dme
        assert c["reachable"] == c["total"]


def test_limit_parameters_are_validated():
    for kw, text in (({"d1_range": (0.3, 0.2)}, "lower end"), ({"d4_range": (0.0,)}, "range"),
                     ({"base_joint_range": ((0, 1),) * 2}, "3 values"), ({"z_min": float("nan")}, "NaN"),
                     ({"platform_joint_range": ((0, float("nan")),) * 3}, "NaN"), ({"z_min": np.inf}, "below")):
        with pytest.raises(rc.ParameterError, match=text):
            Parameters(**kw)


CMD = [sys.executable, "-m", "rpm_casadi"]


@pytest.fixture
def _run(run_cli):
    return run_cli


def test_cli_solve_start_below_the_base_names_the_limit(tmp_path, _run):
    r = _run(["solve", "--mode", "1R2T", "--start", "theta=0,x=0,z=-10mm", "--end", "theta=0,x=0,z=230mm",
              "--out", "x.csv", "--no-plot"], tmp_path)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert "limit z: z = -0.01 m must be above z_min = 0 m" in r.stderr and "by 0.01 m" in r.stderr
    assert not (tmp_path / "x.csv").exists()


def test_a_toml_with_tightened_limits_is_honoured_and_round_trips(tmp_path, _run):
    p = P.replace(d4_range=(-5 * DEG, 5 * DEG), d1_range=(0.2, 0.45),
                  platform_joint_range=((0.0, 1.2), (0.1, 1.3), (0.0, 1.4)))
    (tmp_path / "tight.toml").write_text(p.to_toml())
    r = _run(["params", "--params", "tight.toml"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "# deg: -5, 5" in r.stdout and "admit the paper's workspace" in r.stdout
    (tmp_path / "again.toml").write_text(r.stdout)
    assert rc.load_parameters(tmp_path / "again.toml") == p
    # d4 = theta in 2R1T: the paper's 2R1T motion reaches 10 deg, beyond the tightened 5 deg.
    r = _run(["solve", "--mode", "2R1T", "--start", "theta=0,phi=0,z=230mm", "--end", "theta=10deg,phi=10deg,z=250mm",
              "--params", "tight.toml", "--out", "x.csv", "--no-plot"], tmp_path)
    assert r.returncode == 1 and "limit d4: d4 = " in r.stderr and "above its upper limit 0.0872665 rad (5 deg)" \
        in r.stderr, r.stderr
    r = _run(["dme", "--mode", "2R1T", "--grid", "11", "--params", "tight.toml", "--out", "m.csv", "--no-plot"],
             tmp_path)
    assert r.returncode == 0, r.stderr
    c = rc.io.read_dme_csv(tmp_path / "m.csv")
    inside = np.abs(c["theta"]) <= 5 * DEG + 1e-12  # d4 = theta in 2R1T
    assert np.array_equal(c["reachable"] == 1, inside)


@pytest.mark.parametrize("k", range(len(LIMIT_NAMES)))
def test_each_limit_through_solve_start(k, tmp_path, capsys, monkeypatch):
    from rpm_casadi.cli.main import main

    q = POSE["1R2T"]
    ref = reference_quantities(Mechanism("1R2T").to_q4(q))
    name = LIMIT_NAMES[k]
    (tmp_path / "p.toml").write_text(tightened(k, ref[k], "lo" if name == "z" else "hi").to_toml())
    monkeypatch.chdir(tmp_path)
    start = f"theta={q[0]},x={q[1]},z={q[2]}"
    code = main(["solve", "--mode", "1R2T", "--start", start, "--end", "theta=0,x=0,z=0.23", "--duration", "1",
                 "--rate", "20", "--params", "p.toml", "--out", "x.csv", "--no-plot"])
    err = capsys.readouterr().err
    assert code == 1 and f"limit {name}: {name} = " in err and "by 0.001" in err, err
    assert not (tmp_path / "x.csv").exists()
