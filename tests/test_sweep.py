"""Parameter sweeps: the parametric model against the baked one, grids, metrics against direct calls,
failures as rows, interrupted and resumed sweeps."""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np
import pytest

import rpm_casadi as rc
from rpm_casadi.codegen.functions import export_functions
from rpm_casadi.codegen.parametric import parametric_export_functions
from rpm_casadi.errors import InputError, ParameterError
from rpm_casadi.model.dynamics import model_functions
from rpm_casadi.model.parametric import parameter_layout, parameter_vector, parametric_functions
from rpm_casadi.sweep import SweepOptions, designs, parse_vary, run_sweep, sweep
from rpm_casadi.sweep.evaluator import ParametricMechanism, sweep_core
from rpm_casadi.sweep.grid import apply_design, explicit_values
from rpm_casadi.sweep.table import read_sweep_csv
from rpm_casadi.trajectories.paper import PAPER_POSES

FAST = SweepOptions(rate=20.0, topp_grid=60, dme_grid=5)
SLOW20 = SweepOptions(rate=20.0)


def random_parameters(rng, k: int) -> list[rc.Parameters]:
    """Random valid parameter sets around the paper's (every field perturbed, inertias explicit)."""
    out = []
    for _ in range(k):
        inertia = np.diag(rng.uniform(2e-4, 8e-4, 3))
        inertia[0, 1] = inertia[1, 0] = rng.uniform(-5e-5, 5e-5)
        out.append(rc.Parameters(
            a=rng.uniform(0.07, 0.11), L=rng.uniform(0.30, 0.38), m_platform=rng.uniform(0.1, 0.4),
            m_links=tuple(rng.uniform(0.1, 0.5, 3)), m_sliders=tuple(rng.uniform(0.02, 0.08, 3)),
            I_platform=tuple(map(tuple, inertia)), I_links=tuple(rng.uniform(1e-3, 4e-3, 3)),
            I_rotor=rng.uniform(0, 3e-4), g=rng.uniform(9.0, 10.0)))
    return out


def samples(rng, mode: str, n: int):
    if mode == "1R2T":
        q = np.column_stack([rng.uniform(-0.15, 0.15, n), rng.uniform(-0.03, 0.03, n), rng.uniform(0.22, 0.26, n)])
    else:
        q = np.column_stack([rng.uniform(-0.15, 0.15, n), rng.uniform(-0.15, 0.15, n), rng.uniform(0.22, 0.26, n)])
    return q, rng.normal(size=(n, 3)) * 0.3, rng.normal(size=(n, 3))


def rel_err(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


# -- the parametric model --------------------------------------------------------------
def test_layout_follows_the_parameters_fields():
    names = [e.name for e in parameter_layout()]
    fields = [f.name for f in dataclasses.fields(rc.Parameters)]
    # every entry belongs to a field, in field order, and every numeric field of the model is there
    order = [fields.index(e.field) for e in parameter_layout()]
    assert order == sorted(order)
    for key in ("a", "L", "m_platform", "m_links[3]", "I_platform[2,3]", "I_rotor", "g"):
        assert key in names
    P = rc.Parameters(a=0.081, m_links=(0.1, 0.2, 0.3))
    p = parameter_vector(P)
    assert p[names.index("a")] == 0.081 and p[names.index("m_links[2]")] == 0.2
    assert p[names.index("I_platform[3,3]")] == P.I_platform[2][2]
    assert {e.unit for e in parameter_layout() if e.field == "a"} == {"m"}


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_parametric_model_equals_baked(rng, mode):
    for P in random_parameters(rng, 4):
        q, qd, qdd = samples(rng, mode, 5)
        fp = parametric_functions(mode)["kinematics4"]
        fb = model_functions(P, mode)["kinematics4"]
        pv = parameter_vector(P)
        for k in range(len(q)):
            for a, b in zip(fp(q[k], qd[k], qdd[k], pv), fb(q[k], qd[k], qdd[k]), strict=True):
                assert rel_err(a, b) < 1e-12


def test_parametric_exports_equal_baked(rng):
    P = random_parameters(rng, 1)[0]
    baked = {f.name(): f for f in export_functions(P)}
    q, qd, qdd = samples(rng, "1R2T", 3)
    w, lo, hi = np.array([1.0, 2.0, 1.0, 0.5]), -np.full(4, 50.0), np.full(4, 50.0)
    for f in parametric_export_functions():
        if not f.name().endswith("1r2t"):
            continue
        d = np.asarray(baked["rpm_ik_1r2t"](q[0])).ravel()
        args = {"q": q[0], "qd": qd[0], "qdd": qdd[0], "w": w, "fmin": lo, "fmax": hi, "d": d, "q0": q[0] + 2e-3}
        ins = [args[n] for n in f.name_in()[:-1]]
        for a, b in zip(f.call([*ins, parameter_vector(P)]), baked[f.name()].call(ins), strict=True):
            assert rel_err(a, b) < 1e-12, f.name()


@pytest.fixture(scope="module")
def compiled_core():
    core = sweep_core(True)
    if not core.compiled:
        pytest.skip("no C compiler")
    return core


@pytest.mark.slow
def test_compiled_parametric_core_equals_baked(rng, compiled_core):
    for P in random_parameters(rng, 3):
        for mode in ("1R2T", "2R1T"):
            q, qd, qdd = samples(rng, mode, 4)
            fb = model_functions(P, mode)["kinematics4"]
            fc = compiled_core.kinematics(mode, True)
            for k in range(len(q)):
                for a, b in zip(fc(q[k], qd[k], qdd[k], parameter_vector(P)), fb(q[k], qd[k], qdd[k]),
                                strict=True):
                    assert rel_err(a, b) < 1e-12


# -- grids -----------------------------------------------------------------------------
def test_grid_ranges_lists_and_vector_keys():
    axes = parse_vary(["a=0.08:0.10:3", "L=0.3,0.33", "m_links=0.2,0.3", "m_sliders[2]=0.05,0.06"])
    assert [ax.name for ax in axes] == ["a", "L", "m_links", "m_sliders[2]"]
    np.testing.assert_allclose(axes[0].values, [0.08, 0.09, 0.10], rtol=0, atol=1e-15)
    D = designs(axes)
    assert D.shape == (3 * 2 * 2 * 2, 4)
    assert len({tuple(r) for r in D}) == len(D)
    P = apply_design({}, axes, D[-1])
    assert P.a == 0.10 and P.L == 0.33 and P.m_links == (0.3, 0.3, 0.3)
    assert P.m_sliders == (rc.DEFAULT_PARAMETERS.m_sliders[0], 0.06, rc.DEFAULT_PARAMETERS.m_sliders[2])
    # the derived inertias follow the design (thin disc, slender rods)
    assert P.I_platform[2][2] == pytest.approx(P.m_platform * 0.10 ** 2 / 2, rel=1e-14)
    assert P.I_links[0] == pytest.approx(0.3 * 0.33 ** 2 / 12, rel=1e-14)


def test_grid_units_through_the_command_line_reader():
    from rpm_casadi.cli.sweep_cmd import quantity

    axes = parse_vary(["a=80mm:100mm:3", "m_platform=200g,0.3kg", "I_rotor=1e-4,2e-4"], quantity)
    np.testing.assert_allclose(axes[0].values, [0.08, 0.09, 0.10], rtol=1e-15)
    np.testing.assert_allclose(axes[1].values, [0.2, 0.3], rtol=1e-15)
    with pytest.raises(InputError, match="unit"):
        parse_vary(["a=80deg:100deg:3"], quantity)


@pytest.mark.parametrize("text, match", [
    ("b=1,2", "unknown key"), ("I_platform=1,2", "tensor"), ("a=0.1:0.2:1", "at least 2"),
    ("a=0.2:0.1:3", "exceed"), ("a=0.1,0.1", "twice"), ("m_links[4]=0.1,0.2", "out of range"),
    ("a=x:0.1:3", "cannot read"), ("a=", "no values"),
])
def test_grid_errors(text, match):
    with pytest.raises(InputError, match=match):
        parse_vary([text])


def test_the_same_element_twice_is_refused():
    with pytest.raises(InputError, match="both set"):
        parse_vary(["m_links=0.1,0.2", "m_links[1]=0.3,0.4"])


def test_latin_hypercube_uses_every_stratum_once_and_is_seeded():
    axes = parse_vary(["a=0.08:0.10:2", "L=0.30:0.36:2"])
    D = designs(axes, samples=10, seed=3)
    assert D.shape == (10, 2)
    for k, (lo, hi) in enumerate([(0.08, 0.10), (0.30, 0.36)]):
        strata = np.floor((D[:, k] - lo) / (hi - lo) * 10).astype(int)
        assert sorted(strata.tolist()) == list(range(10))
    np.testing.assert_array_equal(D, designs(axes, samples=10, seed=3))
    assert not np.array_equal(D, designs(axes, samples=10, seed=4))


def test_explicit_values_keep_given_inertias():
    inertia = ((3e-4, 0, 0), (0, 3e-4, 0), (0, 0, 5e-4))
    base = explicit_values(rc.Parameters(I_platform=inertia, a=0.1))
    assert base["I_platform"] == [list(r) for r in inertia] and base["a"] == 0.1 and "L" not in base
    P = apply_design(base, parse_vary(["a=0.08,0.09"]), [0.08])
    assert P.I_platform == inertia


# -- metrics against direct calls ------------------------------------------------------
AXES = {"a": "0.085,0.095", "L": "0.32,0.34"}


def test_peak_force_equals_solve_trajectory():
    t = sweep({"a": "0.085,0.095"}, metrics=["peak-force"], options=SLOW20)
    task = [m.sample(FAST.rate) for m in rc.paper_scenario()]
    for row in t:
        sols = rc.solve_trajectories(task, params=rc.Parameters(a=float(row["a"])))
        for i in range(4):
            peak = max(abs(p[i][0]) for p in (s.peaks() for s in sols))
            assert row[f"peak_f{i + 1}"] == pytest.approx(peak, rel=1e-12)
        assert row["status"] == "ok"


def test_waypoint_file_task_is_the_spline_of_solve_path(tmp_path):
    """A waypoint CSV task (the format of solve --path) is the quintic-timed C2 spline through it."""
    f = tmp_path / "wp.csv"
    f.write_text("theta,x,z\n0.0,0.0,0.23\n0.05,0.01,0.24\n0.1,0.0,0.25\n")
    t = sweep({"a": "0.085,0.095"}, metrics=["peak-force"], task=str(f), options=SLOW20)
    W = np.array([[0.0, 0.0, 0.23], [0.05, 0.01, 0.24], [0.1, 0.0, 0.25]])
    traj = rc.Motion(rc.SplinePath(W, mode="1R2T"), rc.QuinticLaw(rc.trajectories.PAPER_DURATION),
                     mode="1R2T").sample(FAST.rate)
    for row in t:
        sol = rc.solve_trajectory(traj.mode, traj, params=rc.Parameters(a=float(row["a"])))
        for i in range(4):
            assert row[f"peak_f{i + 1}"] == pytest.approx(np.abs(sol.F[:, i]).max(), rel=1e-12)
        assert row["status"] == "ok"


def test_time_optimal_and_dme_equal_direct_calls():
    t = sweep({"L": "0.32,0.34"}, metrics=["time-optimal", "dme"], split=rc.ForceSplit(fmin=-20, fmax=20), options=FAST)
    for row in t:
        P = rc.Parameters(L=float(row["L"]))
        total = sum(rc.time_optimal(rc.SegmentPath(*PAPER_POSES[m], mode=m), rc.Mechanism(m, P),
                                    split=rc.ForceSplit("exact", fmin=-20, fmax=20), grid=FAST.topp_grid).duration
                    for m in ("1R2T", "2R1T"))
        assert row["time_optimal_duration"] == pytest.approx(total, rel=1e-9)
        om = rc.dme_map("2R1T", grid=FAST.dme_grid, params=P).field("omega_R")
        assert row["dme_2r1t_omega_R_max"] == pytest.approx(np.nanmax(om), rel=1e-9)
        assert row["dme_2r1t_omega_R_mean"] == pytest.approx(np.nanmean(om), rel=1e-9)


def test_parametric_mechanism_has_the_mechanisms_attributes():
    # It is built without Mechanism.__init__ (no graphs per design): it must set everything that sets.
    m, pm = rc.Mechanism("1R2T"), ParametricMechanism("1R2T", rc.DEFAULT_PARAMETERS)
    assert set(vars(m)) <= set(vars(pm))
    q = [0.1, -0.02, 0.25]
    np.testing.assert_allclose(pm.inverse_dynamics(q, [0.1, 0, 0], [1, 0, 0]),
                               m.inverse_dynamics(q, [0.1, 0, 0], [1, 0, 0]), rtol=1e-12)
    with pytest.raises(rc.WorkspaceError, match="limb"):
        ParametricMechanism("1R2T", rc.Parameters(L=0.2)).ik(q)


# -- failures --------------------------------------------------------------------------
def test_failing_designs_are_rows_with_their_reason():
    t = sweep({"L": "0.2,0.33", "a": "-0.01,0.09"}, metrics=["peak-force", "time-optimal"],
              split=rc.ForceSplit(fmin=-0.5, fmax=0.5), options=FAST)
    status = {(float(r["L"]), float(r["a"])): str(r["status"]) for r in t}
    assert status[(0.2, 0.09)].startswith("peak-force: out of reach") and "limb" in status[(0.2, 0.09)]
    assert status[(0.33, -0.01)].startswith("invalid parameters") and "a" in status[(0.33, -0.01)]
    # the paper's design with bounds too tight to hold the platform: peak forces fine, TOPP infeasible
    ok_peak = status[(0.33, 0.09)]
    assert ok_peak.startswith("time-optimal: infeasible")
    row = t[(t["L"] == 0.33) & (t["a"] == 0.09)][0]
    assert np.isfinite(row["peak_f1"]) and math.isnan(row["time_optimal_duration"])
    assert np.all(np.isnan([t[(t["L"] == 0.2) & (t["a"] == 0.09)][0][f"peak_f{i}"] for i in range(1, 5)]))


def test_metrics_are_checked_before_work():
    with pytest.raises(InputError, match="fmin and fmax"):
        sweep(AXES, metrics=["time-optimal"])
    with pytest.raises(InputError, match="unknown metric"):
        sweep(AXES, metrics=["speed"])
    with pytest.raises(InputError, match="fmin and fmax"):
        sweep(AXES, metrics=["capability"])


def test_capability_metric_is_the_maps_of_each_design(params):
    """Each row's capability statistics are those of the maps of that design's parameters."""
    t = sweep({"L": [0.32, 0.34]}, metrics=["capability"], split=rc.ForceSplit(fmin=-3.0, fmax=3.0),
              options=SweepOptions(dme_grid=7))
    assert len(t) == 2 and len({float(r["cap_feasible_fraction"]) for r in t}) == 2  # the designs differ
    for row in t:
        maps = [rc.capability_map(m, split=rc.ForceSplit(fmin=-3.0, fmax=3.0), params=params.replace(L=float(row["L"])),
                                  grid=7)
                for m in ("1R2T", "2R1T")]
        feasible = sum(m.counts()["feasible"] for m in maps)
        reachable = sum(m.counts()["reachable"] for m in maps)
        assert row["status"] == "ok"
        assert row["cap_feasible_fraction"] == pytest.approx(feasible / reachable, rel=1e-12)
        assert row["cap_margin_min"] == pytest.approx(min(np.nanmin(m.values("margin")) for m in maps), rel=1e-12)


def test_bad_base_parameters_name_the_key():
    with pytest.raises(ParameterError, match="m_links"):
        sweep(AXES, options=SweepOptions(base={"m_links": [1, 2]}))


# -- interrupted and resumed -----------------------------------------------------------
class Stop(Exception):
    pass


def test_interrupted_and_resumed_sweep_equals_uninterrupted(tmp_path):
    kw = dict(vary={"a": "0.085:0.095:3", "L": "0.32,0.34"}, metrics=["peak-force"], options=SLOW20)
    full = tmp_path / "full.csv"
    part = tmp_path / "part.csv"
    ref = sweep(out=full, **kw)

    def stop_after_2(done, total):
        if done >= 2:
            raise Stop()

    with pytest.raises(Stop):
        sweep(out=part, on_rows=stop_after_2, **kw)
    header, rows = read_sweep_csv(part)
    assert len(rows) == 2
    # a kill in the middle of a write leaves a partial line: it is dropped on resume
    with open(part, "a") as fh:
        fh.write("0.095,0.3")
    seen = []
    res = sweep(out=part, resume=True, on_rows=lambda d, n: seen.append((d, n)), **kw)
    assert seen[-1] == (4, 4)
    assert part.read_bytes() == full.read_bytes()
    assert res.tolist() == ref.tolist()


def test_resume_refuses_another_header(tmp_path):
    out = tmp_path / "s.csv"
    sweep({"a": "0.085,0.09"}, metrics=["peak-force"], options=SLOW20, out=out)
    with pytest.raises(InputError, match="header"):
        sweep({"L": "0.32,0.34"}, metrics=["peak-force"], options=SLOW20, out=out, resume=True)
    assert os.path.getsize(out) > 0


def test_resume_of_a_finished_sweep_evaluates_nothing(tmp_path):
    out = tmp_path / "s.csv"
    sweep({"a": "0.085,0.09"}, metrics=["peak-force"], options=SLOW20, out=out)
    r = run_sweep({"a": "0.085,0.09"}, metrics=["peak-force"], options=SLOW20, out=out, resume=True)
    assert r.evaluated == 0 and r.skipped == 2 and len(r.table) == 2


@pytest.mark.parametrize("change, named", [
    (dict(options=SweepOptions(rate=25.0)), "rate"),
    (dict(options=SweepOptions(rate=20.0, duration=4.0)), "task"),
    (dict(task="1R2T:theta=0,x=0,z=0.23:theta=0.05,x=0.01,z=0.25"), "task"),
    (dict(split=rc.ForceSplit(fmin=-30.0, fmax=30.0)), "fmax, fmin"),
    (dict(split="min-max"), "method"),
    (dict(options=SweepOptions(rate=20.0, base={"m_platform": 0.3})), "parameters"),
])
def test_resume_refuses_rows_computed_for_another_sweep(tmp_path, change, named):
    """Issue 18, item 4: the same header but another task, duration, rate, bounds, method or parameters."""
    out = tmp_path / "s.csv"
    kw = dict(metrics=["peak-force"], options=SLOW20)
    sweep({"a": "0.085,0.09"}, out=out, **kw)
    before = out.read_bytes()
    with pytest.raises(InputError, match=rf"--resume: the rows of .* were computed for another {named} "):
        sweep({"a": "0.085,0.09,0.095"}, out=out, resume=True, **{**kw, **change})
    assert out.read_bytes() == before


def test_resume_refuses_another_code_version_and_a_file_without_record(tmp_path):
    out = tmp_path / "s.csv"
    sweep({"a": "0.085,0.09"}, metrics=["peak-force"], options=SLOW20, out=out)
    text = out.read_text()
    assert text.startswith("# rpm-casadi sweep: {") and f'"version": "{rc.__version__}"' in text.splitlines()[0]
    out.write_text(text.replace(f'"version": "{rc.__version__}"', '"version": "0.0.1"'))
    with pytest.raises(InputError, match="another version"):
        sweep({"a": "0.085,0.09"}, metrics=["peak-force"], options=SLOW20, out=out, resume=True)
    out.write_text("".join(text.splitlines(keepends=True)[1:]))  # the header and rows of an older version
    with pytest.raises(InputError, match="no record"):
        sweep({"a": "0.085,0.09"}, metrics=["peak-force"], options=SLOW20, out=out, resume=True)


def test_a_huge_range_is_refused_before_its_values_are_made():
    """Issue 18, item 11: a=0.08:0.10:100000000 allocated 3.7 GB before failing; now refused at once."""
    import time

    t0 = time.perf_counter()
    with pytest.raises(InputError, match="100000000, more than the 1000000 designs"):
        sweep({"a": "0.08:0.10:100000000"})
    with pytest.raises(InputError, match="designs, more than"):
        sweep({"a": "0.08:0.10:1000", "L": "0.3:0.34:1001"})
    assert time.perf_counter() - t0 < 1.0


def test_codegen_parametric_documents_the_vector(tmp_path):
    from rpm_casadi.cli.main import main

    assert main(["codegen", "--parametric", "--out", str(tmp_path / "pgen")]) == 0
    h = (tmp_path / "pgen" / "rpm_casadi_gen.h").read_text()
    n = len(parameter_layout())
    for e in parameter_layout():
        assert f"p[{e.index:2d}]  {e.name:<16} [{e.unit}]" in h
    assert f"rpm_forces_<m>(q[3], qd[3], qdd[3], w[4], p[{n}]) -> f[4], tau[3]" in h
    assert "rpm_forces_1r2t" in h
    assert main(["codegen", "--parametric", "--params", "x.toml", "--out", str(tmp_path / "q")]) == 2
