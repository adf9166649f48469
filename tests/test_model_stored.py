"""The model's Functions serialised in the user cache: loaded by the next process, equal to the built ones."""

from __future__ import annotations

import os

import numpy as np
import pytest

from rpm_casadi.description import DEFAULT_PARAMETERS, Parameters
from rpm_casadi.model import dynamics, stored


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("RPM_CASADI_CACHE", str(tmp_path))
    dynamics.model_functions.cache_clear()
    yield tmp_path
    dynamics.model_functions.cache_clear()


def _outputs(f, args):
    out = f(*args)
    return [np.asarray(o) for o in (out if isinstance(out, (list, tuple)) else [out])]


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_loaded_functions_equal_the_built_ones_bit_for_bit(cache, monkeypatch, mode):
    params = Parameters(m_platform=0.31)
    dynamics.model_functions(params, mode)
    path = stored.stored_path(params, mode)
    assert os.path.isfile(path) and path.startswith(str(cache))
    dynamics.model_functions.cache_clear()

    def no_build(*args):
        raise AssertionError("the stored Functions must be loaded, not built")

    monkeypatch.setattr(dynamics, "functions_of", no_build)
    loaded = dynamics.model_functions(params, mode)
    monkeypatch.undo()
    built = dynamics.functions_of(dynamics.symbolic_model(params, mode))
    assert loaded.keys() == built.keys()
    rng = np.random.default_rng(19)
    q0 = np.array([0.05, -0.01, 0.24]) if mode == "1R2T" else np.array([0.05, 0.04, 0.24])
    for name, f in built.items():
        for _ in range(3):
            args = [q0 + 0.05 * rng.standard_normal(3)] + [rng.standard_normal(3) for _ in range(f.n_in() - 1)]
            for a, b in zip(_outputs(loaded[name], args), _outputs(f, args), strict=True):
                assert np.array_equal(a, b, equal_nan=True), name


def test_other_parameters_or_modes_get_their_own_file(cache):
    paths = {stored.stored_path(p, m) for p in (DEFAULT_PARAMETERS, Parameters(m_platform=0.31))
             for m in ("1R2T", "2R1T")}
    assert len(paths) == 4


def test_a_damaged_file_is_rebuilt_and_replaced(cache):
    params = Parameters(m_platform=0.32)
    path = stored.stored_path(params, "1R2T")
    os.makedirs(os.path.dirname(path))
    with open(path, "w") as fh:
        fh.write('{"ik": "not a serialised function"')
    f = dynamics.model_functions(params, "1R2T")
    q = np.array([0.05, -0.01, 0.24])
    assert np.array_equal(np.asarray(f["ik"](q)),
                          np.asarray(dynamics.functions_of(dynamics.symbolic_model(params, "1R2T"))["ik"](q)))
    dynamics.model_functions.cache_clear()
    again = stored.stored_functions(params, "1R2T", lambda: pytest.fail("the replaced file must load"))
    assert again.keys() == f.keys()


def test_the_folder_keeps_the_files_written_last(cache, monkeypatch):
    monkeypatch.setattr(stored, "KEEP", 2)
    import casadi as ca

    x = ca.SX.sym("x")
    for k in range(4):
        stored.stored_functions(Parameters(m_platform=0.3 + k / 100), "1R2T",
                                lambda k=k: {"f": ca.Function("f", [x], [x * k])})
        os.utime(stored.stored_path(Parameters(m_platform=0.3 + k / 100), "1R2T"), (k, k))
    left = sorted(os.listdir(os.path.join(cache, "model")))
    kept = sorted(os.path.basename(stored.stored_path(Parameters(m_platform=0.3 + k / 100), "1R2T"))
                  for k in (2, 3))
    assert left == kept


def test_an_unwritable_cache_only_costs_the_build(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("RPM_CASADI_CACHE", str(blocker))  # a file, not a folder: nothing can be stored
    import casadi as ca

    x = ca.SX.sym("x")
    got = stored.stored_functions(DEFAULT_PARAMETERS, "1R2T", lambda: {"f": ca.Function("f", [x], [2 * x])})
    assert float(got["f"](3.0)) == 6.0
