"""The compiled-library cache under damage and contention: digests, fallbacks, the build lock, the sweep.

Each test builds a tiny CasADi Function through :func:`compiled_library` in a fresh
subprocess (a crash such as SIGBUS must not take the test session with it), so that
compiling costs a fraction of a second, not the model core's many seconds.
"""

import os
import stat
import subprocess
import sys
import time

import pytest

from rpm_casadi.codegen import cache as cache_mod
from rpm_casadi.codegen.build import find_compiler

needs_cc = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Build (or load) a library holding tf(x) = 2 x + 1.25 and evaluate it at 3.
SCRIPT = r"""
import logging, os, sys, tempfile, casadi as ca
logging.basicConfig(format="rpm-casadi: %(message)s", level=logging.INFO)  # the package logs; show it
from rpm_casadi.codegen.core import compiled_library
def source():
    x = ca.SX.sym("x")
    cg = ca.CodeGenerator("tf.c")
    cg.add(ca.Function("tf", [x], [2 * x + 1.25]))
    with tempfile.TemporaryDirectory() as tmp:
        cg.generate(tmp + os.sep)
        return open(os.path.join(tmp, "tf.c")).read()
lib = compiled_library("test", sys.argv[1] if len(sys.argv) > 1 else "k", source, ["tf"])
if lib is None:
    print("SX", None)
else:
    print(lib.path, lib.compiled_now, float(lib["tf"](3.0)))
"""


def run(cache, *args, env=None, wait=True):
    e = dict(os.environ, RPM_CASADI_CACHE=str(cache), PYTHONPATH=ROOT, **(env or {}))
    p = subprocess.Popen([sys.executable, "-c", SCRIPT, *args], env=e, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    if not wait:
        return p
    out, err = p.communicate(timeout=120)
    return p.returncode, out.split(), err


@needs_cc
@pytest.mark.parametrize("damage", ["truncate", "patch"])
def test_a_damaged_library_is_detected_removed_and_rebuilt(tmp_path, damage):
    rc, out, err = run(tmp_path)
    assert rc == 0 and out[1:] == ["True", "7.25"], err
    lib = out[0]
    assert os.path.exists(lib + ".sha256")
    if damage == "truncate":
        os.truncate(lib, 1000)
    else:  # one byte changed in the middle, same size: only the hash can tell
        with open(lib, "r+b") as fh:
            fh.seek(os.path.getsize(lib) // 2)
            b = fh.read(1)
            fh.seek(-1, os.SEEK_CUR)
            fh.write(bytes([b[0] ^ 0xFF]))
    rc, out, err = run(tmp_path)
    assert rc == 0, (rc, err)  # no SIGBUS (rc -7)
    assert out[1:] == ["True", "7.25"], (out, err)
    lines = [ln for ln in err.splitlines() if ln.startswith("rpm-casadi: the cached library")]
    assert len(lines) == 1 and lib in lines[0], err
    assert "Traceback" not in err
    rc, out, err = run(tmp_path)  # and the rebuilt library is whole again
    assert rc == 0 and out[1:] == ["False", "7.25"] and "cached library" not in err, err


def _fallback_ok(rc, out, err):
    assert rc == 0, err
    assert out[0] == "SX", (out, err)
    lines = err.strip().splitlines()
    assert len(lines) <= 2 and sum("SX virtual machine" in ln for ln in lines) == 1, err
    assert "Traceback" not in err and ".py" not in err and "warn(" not in err, err


@needs_cc
@pytest.mark.parametrize("cc", ["false", "true", "fake"])
def test_a_failing_compiler_falls_back_to_sx_with_one_line(tmp_path, cc):
    if cc == "fake":  # a "compiler" that writes garbage where the library should be
        fake = tmp_path / "fakecc"
        fake.write_text('#!/bin/sh\nout=""\nwhile [ $# -gt 0 ]; do [ "$1" = -o ] && out="$2"; shift; done\n'
                        '[ -n "$out" ] && printf "garbage" > "$out"\nexit 0\n')
        fake.chmod(0o755)
        cc = str(fake)
    rc, out, err = run(tmp_path / "cache", env={"CC": cc})
    _fallback_ok(rc, out, err)
    assert not [f for f in os.listdir(tmp_path / "cache") if f.startswith(".build-") or f.endswith(".so")]


@needs_cc
@pytest.mark.parametrize("where", ["file", "under-file", "read-only"])
def test_an_unusable_cache_folder_falls_back_to_sx_with_one_line(tmp_path, where):
    f = tmp_path / "a-file"
    f.write_text("not a folder")
    if where == "file":
        cache = f
    elif where == "under-file":
        cache = f / "cache"
    else:
        if os.geteuid() == 0:
            pytest.skip("root writes into a read-only folder")
        cache = tmp_path / "ro"
        cache.mkdir()
        cache.chmod(stat.S_IRUSR | stat.S_IXUSR)
    _fallback_ok(*run(cache))


def test_the_api_falls_back_on_an_unusable_cache(tmp_path):
    """Mechanism and ForceController with the compiled core wanted, the cache a file: SX, no OSError."""
    f = tmp_path / "a-file"
    f.write_text("x")
    code = ("import logging; logging.basicConfig(format='%(message)s'); "
            "import numpy as np; from rpm_casadi import Mechanism; from rpm_casadi.control import ForceController; "
            "m = Mechanism('1R2T', compiled=True); q = [0.1, -0.02, 0.25]; z = np.zeros(3); "
            "c = ForceController(Mechanism('1R2T', compiled=True)); "
            "print(c.backend, np.allclose(m.forces(q, z, z), Mechanism('1R2T', compiled=False).forces(q, z, z)))")
    env = dict(os.environ, RPM_CASADI_CACHE=str(f), RPM_CASADI_COMPILE="1", PYTHONPATH=ROOT)
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split()[-1] == "True" and "SX virtual machine" in r.stdout
    assert "Traceback" not in r.stderr and ".py" not in r.stderr
    assert 1 <= sum("SX virtual machine" in ln for ln in r.stderr.splitlines()) <= 2, r.stderr  # model, split


@needs_cc
def test_two_processes_on_an_empty_cache_compile_once(tmp_path):
    procs = [run(tmp_path, "race", wait=False) for _ in range(2)]
    res = [(p.communicate(timeout=120), p.returncode) for p in procs]
    assert all(rc == 0 for _, rc in res), res
    outs = [o.split() for (o, _), _ in res]
    assert outs[0][0] == outs[1][0] and outs[0][2] == outs[1][2] == "7.25", outs
    assert sum("compiling" in e for (_, e), _ in res) == 1, res
    assert sorted(o[1] for o in outs) == ["False", "True"]
    assert not [f for f in os.listdir(tmp_path) if f.startswith(".") or f.endswith(".lock")]


def test_the_sweep_removes_stale_temporaries_but_not_a_live_build(tmp_path):
    old = time.time() - 2 * cache_mod.STALE_AFTER
    stale = tmp_path / ".build-rpm_model_aaaa-x1"
    stale.mkdir()
    (stale / "rpm_model.c").write_text("int x;")
    live = tmp_path / ".build-rpm_model_bbbb-x2"
    live.mkdir()
    fresh = tmp_path / ".build-rpm_model_cccc-x3"
    fresh.mkdir()
    tmpfile = tmp_path / ".rpm_model_dddd.index.1234abcd.tmp.index"
    tmpfile.write_text("")
    lib = tmp_path / "rpm_model_eeee.so"
    lib.write_text("a library")
    for p in (stale, stale / "rpm_model.c", live, tmpfile, lib):
        os.utime(p, (old, old))
    with cache_mod.build_lock(str(tmp_path), "rpm_model_bbbb"):
        # the sweep runs in another process, as it would at another start
        code = "import sys; from rpm_casadi.codegen.cache import sweep; print(sorted(sweep(sys.argv[1])))"
        r = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True,
                           env=dict(os.environ, PYTHONPATH=ROOT), timeout=60)
        assert r.returncode == 0, r.stderr
        assert live.exists()
    assert not stale.exists() and not tmpfile.exists()
    assert fresh.exists() and lib.exists()
    assert r.stdout.strip() == str(sorted([stale.name, tmpfile.name]))


@needs_cc
def test_first_use_of_the_cache_sweeps_it(tmp_path):
    stale = tmp_path / ".build-rpm_test_ffff-zz"
    stale.mkdir()
    old = time.time() - 2 * cache_mod.STALE_AFTER
    os.utime(stale, (old, old))
    rc, out, err = run(tmp_path)
    assert rc == 0 and out[2] == "7.25", err
    assert not stale.exists()
