"""The package logs (never prints): a user silences or captures it; the CLI shows it on stderr (-q, -v)."""

import logging

import pytest

from rpm_casadi import Parameters
from rpm_casadi.backend import select
from rpm_casadi.cli.main import main
from rpm_casadi.codegen import core
from rpm_casadi.codegen.core import compiled_library


def _no_compiler_note(monkeypatch, tmp_path):
    """Ask for a compiled library without a C compiler: the package's one warning, once."""
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setattr(core, "_warned", set())
    assert compiled_library("logtest", "k", lambda: "int x;", ["f"]) is None


def test_the_library_prints_nothing_and_logs_a_warning(monkeypatch, tmp_path, capfd, caplog):
    _no_compiler_note(monkeypatch, tmp_path)
    assert capfd.readouterr() == ("", "")
    rec = [r for r in caplog.records if r.name.startswith("rpm_casadi.")]
    assert len(rec) == 1 and rec[0].levelno == logging.WARNING and "no C compiler" in rec[0].getMessage()
    assert rec[0].name == "rpm_casadi.codegen.core"  # a child of the package's logger


def test_a_user_silences_the_library(monkeypatch, tmp_path, capfd, caplog):
    pkg = logging.getLogger("rpm_casadi")
    before = pkg.level
    pkg.setLevel(logging.CRITICAL)  # what a user writes
    try:
        _no_compiler_note(monkeypatch, tmp_path)
    finally:
        pkg.setLevel(before)
    assert not [r for r in caplog.records if r.name.startswith("rpm_casadi")]
    assert capfd.readouterr() == ("", "")


def _solve(tmp_path, monkeypatch, *opts):
    """A small in-process solve that meets no compiler: the one note of the run, on stderr."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("RPM_CASADI_COMPILE", "1")
    monkeypatch.setenv("RPM_CASADI_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setattr(select, "_announced", [])
    monkeypatch.setattr(select, "_NOT_READY", set())
    monkeypatch.setattr(core, "_warned", set())
    Parameters(m_platform=0.2547).save(tmp_path / "p.toml")  # a parameter set no test loads a core of
    return main([*opts, "solve", "--mode", "1R2T", "--rate", "50", "--no-plot", "--out", "f.csv",
                 "--params", "p.toml"])


@pytest.mark.parametrize("opts, shown", [((), {"note"}), (("-q",), set()), (("--quiet",), set()),
                                         (("-v",), {"note", "debug"}), (("--verbose",), {"note", "debug"})])
def test_the_cli_shows_notes_by_default_none_with_quiet_more_with_verbose(tmp_path, monkeypatch, capsys, opts,
                                                                           shown):
    assert _solve(tmp_path, monkeypatch, *opts) == 0
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    got = set()
    for ln in lines:
        assert ln.startswith("rpm-casadi: "), lines  # plain lines, as before the logging
        if "no C compiler" in ln and "SX virtual machine" in ln:
            got.add("note")
        elif "rpm-casadi solve: rpm-casadi" in ln:
            got.add("debug")
    assert got == shown and len(lines) == len(shown), lines
    assert "peak" in cap.out  # the results are not log messages: -q keeps them
    assert logging.getLogger("rpm_casadi").handlers[-1].__class__ is logging.NullHandler  # the handler is gone


def test_quiet_and_verbose_exclude_each_other(capsys):
    with pytest.raises(SystemExit) as ei:
        main(["-q", "-v", "params"])
    assert ei.value.code == 2
    assert "not allowed with" in capsys.readouterr().err
