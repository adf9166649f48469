"""Bad input gets a package error naming what is wrong, never a traceback or a silent NaN."""


import numpy as np
import pytest

import rpm_casadi as rc
from rpm_casadi import InputError, Mechanism, ParameterError, WorkspaceError, load_parameters

# -- parameters ---------------------------------------------------------------------------


def test_non_utf8_parameter_file_names_file_and_offset(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_bytes(b"a = 0.09\nL = 0.33 # \xff\xfe\n")
    with pytest.raises(ParameterError) as exc:
        load_parameters(f)
    msg = str(exc.value)
    assert str(f) in msg and "UTF-8" in msg
    assert "byte 20" in msg  # offset of the first invalid byte, 0-based


def test_non_utf8_parameter_file_cli_exit_2(tmp_path, run_cli):
    f = tmp_path / "bad.toml"
    f.write_bytes(b"\xc3\x28 = 1\n")
    r = run_cli(["solve", "--params", str(f)], tmp_path)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and "byte 0" in r.stderr


def test_unknown_parameter_keyword_is_a_parameter_error():
    with pytest.raises(ParameterError) as exc:
        rc.Parameters(bogus=1)
    assert exc.value.key == "bogus"
    assert "m_platform" in str(exc.value) and "I_rotor" in str(exc.value)
    with pytest.raises(ParameterError, match="bogus"):
        rc.DEFAULT_PARAMETERS.replace(bogus=1)
    with pytest.raises(ParameterError, match="at most"):
        rc.Parameters(*range(40))


def test_parameters_still_pickle_and_copy():
    import copy
    import pickle

    p = rc.Parameters(a=0.1)
    assert pickle.loads(pickle.dumps(p)) == p and copy.deepcopy(p) == p


# -- numeric inputs -----------------------------------------------------------------------


@pytest.mark.parametrize("bad", [
    "abc", "0.1", ["0.1", "0", "0.25"], [0.1j, 0.0, 0.25], np.array([0.1, 0, 0.25], dtype=complex),
    [True, False, True], np.array([1, 0, 1], dtype=bool), None, [None, 0.0, 0.25], [0.1, 0.0, object()],
])
def test_non_real_inputs_are_rejected(bad):
    m = Mechanism("1R2T")
    with pytest.raises(InputError, match="q"):
        m.ik(bad)
    with pytest.raises(InputError, match="q"):
        m.forces(bad, np.zeros(3), np.zeros(3))
    with pytest.raises(InputError, match="qd"):
        m.inverse_dynamics([0.1, -0.02, 0.25], bad, np.zeros(3))


def test_real_inputs_of_any_numeric_type_are_accepted():
    m = Mechanism("1R2T")
    ref = m.ik([0.1, -0.02, 0.25])
    q32 = np.array([0.1, -0.02, 0.25], dtype=np.float32)
    assert np.array_equal(m.ik(q32), m.ik(q32.astype(float)))
    assert np.array_equal(m.ik(np.array([1, 0, 0]) * 0 + np.array([0.1, -0.02, 0.25])), ref)
    assert np.array_equal(m.ik(np.array([0.1, -0.02, 0.25], dtype=object)), ref)
    assert np.array_equal(m.ik([np.float64(0.1), -0.02, 0.25]), ref)
    m.ik([0, 0, 1 // 4 + 0.25])  # ints mixed in


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_still_rejected(bad):
    with pytest.raises(InputError, match="finite"):
        Mechanism("1R2T").ik([0.1, bad, 0.25])


# -- one reach check at every entry point ---------------------------------------------------

ENTRY_POINTS = {
    "ik": lambda m, q, z: m.ik(q),
    "inverse_dynamics": lambda m, q, z: m.inverse_dynamics(q, z, z),
    "state": lambda m, q, z: m.state(q, z, z),
    "state-nobase": lambda m, q, z: m.state(q, z, z, base=False),
    "forces": lambda m, q, z: m.forces(q, z, z),
    "distribute": lambda m, q, z: m.distribute(q, z, z, split="exact"),
    "zero-reaction": lambda m, q, z: m.forces(q, z, z, split="zero-reaction"),
}


@pytest.mark.parametrize("entry", ENTRY_POINTS)
@pytest.mark.parametrize("pose", [[0.0, 0.0, 0.0], [0.0, 0.0, 0.5]], ids=["link3-parallel-y", "too-high"])
def test_every_entry_point_names_the_limb(entry, pose):
    m = Mechanism("1R2T")
    with pytest.raises(WorkspaceError) as exc:
        ENTRY_POINTS[entry](m, pose, np.zeros(3))
    assert exc.value.limb in (1, 2, 3) and "limb" in str(exc.value)


def test_solve_trajectory_at_the_base_names_the_limb():
    motion = rc.QuinticMotion("1R2T", (0.0, 0.0, 0.0), (0.0, 0.0, 0.23), duration=1.0)
    with pytest.raises(WorkspaceError, match=r"t = 0 s.*limb 3"):
        rc.solve_trajectory("1R2T", motion.sample(50))


def test_cli_start_at_the_base_names_the_limb(tmp_path, run_cli):
    r = run_cli(["solve", "--mode", "1R2T", "--start", "theta=0,x=0,z=0", "--end", "theta=0,x=0,z=230mm",
                 "--out", "f.csv", "--no-compile"], tmp_path)
    assert r.returncode != 0
    assert "limb 3" in r.stderr and "nan" not in r.stderr.lower(), r.stderr


# -- time laws ------------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [np.nan, np.inf, [0.0, np.nan], "x", None])
def test_quintic_rejects_non_finite(bad):
    with pytest.raises(InputError, match="u"):
        rc.quintic(bad)


@pytest.mark.parametrize("bad", [np.nan, -np.inf, [0.0, 1.0, np.nan], "x", None])
def test_motion_evaluate_rejects_non_finite(bad):
    with pytest.raises(InputError, match="t"):
        rc.paper_motion("1R2T").evaluate(bad)


def test_motion_evaluate_accepts_scalars_and_arrays():
    mo = rc.paper_motion("1R2T")
    q, qd, qdd = mo.evaluate(2.5)
    assert q.shape == (1, 3)
    assert mo.evaluate([0.0, 5.0])[0].shape == (2, 3)
