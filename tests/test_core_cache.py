"""The compiled core's cache: a library is named by its C source, compiler and flags only."""

import os

import pytest

from rpm_casadi.codegen import core
from rpm_casadi.codegen.build import find_compiler

needs_cc = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")

SOURCE = "int rpm_test_answer(void) { return 42; }\n"


@needs_cc
def test_library_named_by_the_c_source_and_found_without_generating_it(tmp_path, monkeypatch):
    monkeypatch.setenv("RPM_CASADI_CACHE", str(tmp_path))
    calls = []

    def make(text=SOURCE):
        calls.append(text)
        return text

    a = core.compiled_library("test", "k", make, [])
    assert a.compiled_now and len(calls) == 1
    # A later start: the index names the library, the C is not generated again.
    b = core.compiled_library("test", "k", make, [])
    assert not b.compiled_now and b.path == a.path and len(calls) == 1
    # An edit of the package's sources (a docstring, say) that leaves the C unchanged: the C is
    # generated again (new fingerprint), and its hash finds the same library, nothing is compiled.
    monkeypatch.setattr(core, "source_fingerprint", lambda: "the sources after a docstring edit")
    c = core.compiled_library("test", "k", make, [])
    assert not c.compiled_now and c.path == a.path and len(calls) == 2
    # Other C (here: other inputs, so another fingerprint) is another library.
    d = core.compiled_library("test", "k2", lambda: make(SOURCE + "/* other */\n"), [])
    assert d.compiled_now and d.path != a.path
    # An index whose library is gone is not trusted: the C is generated and compiled again.
    os.unlink(a.path)
    e = core.compiled_library("test", "k", make, [])
    assert e.compiled_now and e.path == a.path


@needs_cc
def test_other_flags_from_the_environment_build_another_library(tmp_path, monkeypatch):
    from rpm_casadi.codegen.build import CFLAGS, cflags

    monkeypatch.setenv("RPM_CASADI_CACHE", str(tmp_path))
    monkeypatch.setenv("RPM_CASADI_CFLAGS", "")
    assert cflags() == CFLAGS  # empty: the defaults
    monkeypatch.setenv("RPM_CASADI_CFLAGS", "-std=c99 -O0")
    assert cflags() == ("-std=c99", "-O0")
    a = core.compiled_library("flags", "k", lambda: SOURCE, [])
    monkeypatch.setenv("RPM_CASADI_CFLAGS", "-std=c99  -O1 -DRPM_TEST='a b'")
    assert cflags() == ("-std=c99", "-O1", "-DRPM_TEST=a b")  # split like a shell would
    b = core.compiled_library("flags", "k", lambda: SOURCE, [])
    assert a.compiled_now and b.compiled_now and a.path != b.path
    monkeypatch.setenv("RPM_CASADI_CFLAGS", "-std=c99 -O0")
    c = core.compiled_library("flags", "k", lambda: SOURCE, [])
    assert not c.compiled_now and c.path == a.path
