import os
import shutil
import sys
import tempfile

import numpy as np
import pytest

from rpm_casadi import DEFAULT_PARAMETERS

# The run's processes keep the bytecode of what they compile (pytest's rewritten test modules, the package's
# modules), even where PYTHONDONTWRITEBYTECODE is set, in the __pycache__ folders git ignores: a later run in
# the same checkout then collects in about half the time (each xdist worker imports and rewrites every test
# module; the cached form is checked against the source's size and mtime, so an edit is never missed).
sys.dont_write_bytecode = False

_CACHE_ENV = "RPM_CASADI_CACHE"
#: The session's cache folder and the value RPM_CASADI_CACHE had before (None: unset).
_session_cache: dict[str, str | None] = {}


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


@pytest.fixture
def params():
    return DEFAULT_PARAMETERS


#: Set by the controlling process for its xdist workers: the one cache folder of the whole run.
_SHARED_ENV = "RPM_CASADI_TEST_SESSION_CACHE"


def pytest_configure(config):
    """Tests use the SX virtual machine unless they ask for the compiled core explicitly
    (compiling a core per parameter variant costs many seconds each), compile it at -O0, and
    the compiled libraries go to a per-run cache folder, not the user's, removed when the run ends.

    Under pytest-xdist (``-n``) the controlling process makes the folder before its workers
    start and they share it: a core is compiled once for the whole run, the cache's build
    lock making concurrent first uses wait for one build, and only the controller removes it.
    """
    os.environ.setdefault("RPM_CASADI_COMPILE", "0")
    os.environ.setdefault("RPM_CASADI_FIGURE_HELPER", "0")  # figures drawn in-process (rpm_casadi.plotting.helper)
    # The tests that compile the core check its results and its cache, not its speed: -O0 builds it
    # about four times faster than the default -O2 (the C package is still compiled once with the
    # shipped flags and -Werror in test_codegen). Set RPM_CASADI_CFLAGS to test other flags.
    os.environ.setdefault("RPM_CASADI_CFLAGS", "-std=c99 -Wall -Wextra -O0")
    shared = os.environ.get(_SHARED_ENV) if os.environ.get("PYTEST_XDIST_WORKER") else None
    if shared:
        os.environ[_CACHE_ENV] = shared  # a worker: the controller's folder, not removed here
        return
    _session_cache["previous"] = os.environ.get(_CACHE_ENV)
    _session_cache["folder"] = os.environ[_CACHE_ENV] = tempfile.mkdtemp(prefix="rpm-casadi-test-cache-")
    os.environ[_SHARED_ENV] = _session_cache["folder"]


def pytest_unconfigure(config):
    folder = _session_cache.pop("folder", None)
    if folder is None:
        return
    os.environ.pop(_SHARED_ENV, None)
    previous = _session_cache.pop("previous", None)
    if previous is None:
        os.environ.pop(_CACHE_ENV, None)
    else:
        os.environ[_CACHE_ENV] = previous
    shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture
def run_cli(monkeypatch, capfd):
    """``run_cli(args, cwd)``: the CLI's ``main(args)`` in this process, in folder ``cwd``: a
    ``subprocess.CompletedProcess`` with its exit status and what it wrote to the file descriptors
    1 and 2 (so ``--out /dev/stdout`` is seen too). For the tests where no real process matters
    (signals, pipes, memory limits and fresh caches start their own)."""
    import subprocess

    from rpm_casadi.cli.main import main

    def call(args, cwd):
        monkeypatch.chdir(cwd)
        capfd.readouterr()
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:  # usage errors found by argparse itself
            code = exc.code
        out, err = capfd.readouterr()
        return subprocess.CompletedProcess(list(args), code, out, err)

    return call
