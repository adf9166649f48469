"""The compiled fast core: the controller object, the cache, the fallback, the CLI switch."""

import os
import subprocess
import sys

import numpy as np
import pytest

import reference as ref
from rpm_casadi import ForceSplit, Mechanism, Parameters, distribute_state, paper_motion
from rpm_casadi.codegen import core
from rpm_casadi.codegen.build import find_compiler
from rpm_casadi.control import CONTROLLER_METHODS, ForceController
from rpm_casadi.distribution.force_split import UNWEIGHTED_METHODS
from rpm_casadi.errors import WorkspaceError
from rpm_casadi.io import read_forces_csv

# The tests that use the compiled core are marked slow: the first of them in a session compiles it.
needs_cc = pytest.mark.skipif(find_compiler() is None, reason="no C compiler on this machine")
BOUNDS = dict(fmin=-2.45, fmax=2.45)


def _kw(method):
    return BOUNDS if method in ("exact", "max-margin", "min-max") else {}


@needs_cc
@pytest.mark.slow
@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
@pytest.mark.parametrize("method", list(CONTROLLER_METHODS))
def test_controller_matches_distribute(mode, method, rng):
    split = ForceSplit(method, weights=None if method in UNWEIGHTED_METHODS else [1, 1.5, 1, 2], **_kw(method))
    ctrl = ForceController(Mechanism(mode, compiled=True), split)
    assert ctrl.backend == "compiled C"
    Q = ref.random_poses(mode, rng, 40)
    QD, QDD = rng.normal(size=(40, 3)), rng.normal(size=(40, 3))
    mech = Mechanism(mode, compiled=False)
    expected = distribute_state(mech.state(Q, QD, QDD), split=split, compiled=False)
    for k in range(40):
        F = ctrl(Q[k], QD[k], QDD[k])
        assert np.allclose(F, expected.F[k], rtol=1e-12, atol=1e-12), (k, F, expected.F[k])
        if method in ("exact", "max-margin", "min-max"):
            assert ctrl.feasible == bool(expected.feasible[k])
    batch = ctrl.batch(Q, QD, QDD)
    assert np.allclose(batch.F, expected.F, rtol=1e-12, atol=1e-12)
    assert np.array_equal(batch.feasible, expected.feasible) and batch.F.shape == (40, 4) and batch.s.shape == (40,)


@needs_cc
@pytest.mark.slow
def test_controller_step_reads_its_buffers_and_errors_are_clear():
    ctrl = ForceController(Mechanism("1R2T", compiled=True))
    ctrl.q[:] = [0.1, -0.02, 0.25]
    F = ctrl.step().copy()
    assert np.allclose(ctrl.tau, Mechanism("1R2T", compiled=False).inverse_dynamics(ctrl.q, ctrl.qd, ctrl.qdd))
    assert np.allclose(Mechanism("1R2T", compiled=False).jacobian(ctrl.q).T @ F, ctrl.tau, atol=1e-12)
    with pytest.raises(WorkspaceError, match="limb 1"):
        ctrl([0.0, 0.0, 0.5], [0, 0, 0], [0, 0, 0])
    with pytest.raises(WorkspaceError):
        ctrl.batch(np.array([[0.0, 0.0, 0.23], [0.0, 0.0, 0.5]]), np.zeros((2, 3)), np.zeros((2, 3)))


@needs_cc
@pytest.mark.slow
def test_compiled_mechanism_and_solve_equal_the_sx_path():
    tr = paper_motion("2R1T", 0.5).sample(500)
    a = Mechanism("2R1T", compiled=True)
    b = Mechanism("2R1T", compiled=False)
    assert not a.uses_compiled() or a.load_compiled()  # reports only: never compiles on its own
    assert a.load_compiled() and a.uses_compiled() and not b.load_compiled() and not b.uses_compiled()
    sa, sb = a.state(tr.q, tr.qd, tr.qdd), b.state(tr.q, tr.qd, tr.qdd)
    for name in ("q4", "d", "J", "tau", "J4", "tau4", "grad_g"):
        assert np.allclose(getattr(sa, name), getattr(sb, name), rtol=1e-12, atol=1e-12), name
    for method in ("pinv", "exact", "max-margin", "min-max", "zero-reaction"):
        ra = distribute_state(sa, split=ForceSplit(method, **BOUNDS), compiled=True)
        rb = distribute_state(sb, split=ForceSplit(method, **BOUNDS), compiled=False)
        assert np.allclose(ra.F, rb.F, rtol=1e-12, atol=1e-12) and np.array_equal(ra.feasible, rb.feasible)


def _load_in_subprocess(cache):
    """A new process loading the split core (compiling it if the cache lacks it): prints its path and whether
    it compiled it. (The split core: the smaller of the two real cores, compiled in a third of the model
    core's time through the same cache, lock and index.)"""
    code = ("from rpm_casadi.codegen.core import split_core; "
            "c = split_core(); print(c.path, c.compiled_now)")
    env = dict(os.environ, RPM_CASADI_CACHE=str(cache), RPM_CASADI_COMPILE="1")
    return subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


@needs_cc
@pytest.mark.slow
def test_cache_concurrent_build_reuse_and_rebuild(tmp_path):
    cache = tmp_path / "cache"
    # Two processes start at once on an empty cache: both succeed with the same library.
    procs = [_load_in_subprocess(cache) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    paths = {o[0].split()[0] for o in outs}
    assert len(paths) == 1
    path = paths.pop()
    assert os.path.basename(path).startswith("rpm_split_")
    assert sorted(o[0].split()[1] for o in outs) == ["False", "True"]  # one compiled it, the other waited
    mtime = os.stat(path).st_mtime_ns
    assert not [f for f in os.listdir(cache) if f.startswith(".")]  # no temporary left behind
    # A second start reuses it: no compilation.
    p = _load_in_subprocess(cache)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0 and out.split() == [path, "False"], err
    assert os.stat(path).st_mtime_ns == mtime
    # (That other C, as other parameters give, builds another library: test_core_cache, without a compile here.)


def test_without_a_compiler_falls_back_and_warns_once(monkeypatch, capfd, caplog):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    monkeypatch.setattr(core, "_warned", set())
    params = Parameters(m_platform=0.2541)  # a parameter set no other test compiled
    capfd.readouterr()
    ctrl = ForceController(Mechanism("1R2T", params, compiled=True))
    ForceController(Mechanism("2R1T", params, compiled=True))
    core._model_core.cache_clear()
    assert ctrl.backend == "SX virtual machine"
    assert capfd.readouterr().err == ""  # the library prints nothing: it logs
    notes = [r for r in caplog.records if r.name.startswith("rpm_casadi")]
    assert len(notes) == 1 and "no C compiler" in notes[0].getMessage() and notes[0].levelname == "WARNING", notes
    F = ctrl([0.1, 0.0, 0.25], [0, 0, 0], [0, 0, 0])
    want = Mechanism("1R2T", params, compiled=False).forces([0.1, 0.0, 0.25], np.zeros(3), np.zeros(3))
    assert np.allclose(F, want)


@needs_cc
@pytest.mark.slow
def test_solve_compiled_and_no_compile_agree(tmp_path):
    env = dict(os.environ, RPM_CASADI_COMPILE="1", RPM_CASADI_BACKGROUND_BUILD="0")  # compiled in the run

    def run(extra, out):
        return subprocess.run(
            [sys.executable, "-m", "rpm_casadi", "solve", "--mode", "1R2T", "--rate", "100", "--no-plot",
             "--method", "exact", "--fmin", "-2.4", "--fmax", "2.4", "--out", out] + extra,
            cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)

    a, b = run([], "a.csv"), run(["--no-compile"], "b.csv")
    assert a.returncode == 0 and b.returncode == 0, (a.stderr, b.stderr)
    ca_, cb = read_forces_csv(tmp_path / "a.csv"), read_forces_csv(tmp_path / "b.csv")
    for k in ("f1", "f2", "f3", "f4", "s"):
        assert np.allclose(ca_[k], cb[k], rtol=1e-12, atol=1e-12)
