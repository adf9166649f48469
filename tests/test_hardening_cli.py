"""The command line under hostile use: where outputs go, signals, pipes, memory, odd options."""

import os
import resource
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from rpm_casadi.io import read_forces_csv, read_table

HEADER = ("t,mode,theta,phi,x,z,d1,d2,d3,d4,tau1,tau2,tau3,f1,f2,f3,f4,feasible,s,reaction,"
          "dtheta,dphi,dx,dz,ddtheta,ddphi,ddx,ddz")
CMD = [sys.executable, "-m", "rpm_casadi"]


def run_process(args, cwd, timeout=120, **kw):
    """A real ``python -m rpm_casadi`` process: for what needs one (signals, pipes, memory limits)."""
    return subprocess.run([*CMD, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, **kw)


@pytest.fixture
def run(run_cli):
    return run_cli


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))


def _litter(folder):
    return [p.name for p in folder.iterdir() if ".tmp" in p.name]


def _one_line_error(r, code, *texts):
    assert r.returncode == code, (r.returncode, r.stdout[-500:], r.stderr[-2000:])
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    for text in texts:
        assert text in lines[0], lines[0]
    return lines[0]


# -- 1. where the output goes -------------------------------------------------------------
@pytest.mark.parametrize("target", ["-", "/dev/stdout"])
def test_csv_to_stdout_summary_to_stderr(tmp_path, target, run):
    r = run(["solve", "--mode", "1R2T", "--rate", "20", "--no-plot", "--out", target], tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == HEADER and len(lines) == 1 + 101
    assert "peak |f_i|" in r.stderr and "peak" not in r.stdout
    assert list(tmp_path.iterdir()) == []


def test_csv_to_a_fifo_is_streamed(tmp_path, run):
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    got = []
    th = threading.Thread(target=lambda: got.append(open(fifo, "rb").read()), daemon=True)
    th.start()
    r = run(["solve", "--mode", "1R2T", "--rate", "20", "--plot", "f.png", "--out", "pipe.csv"], tmp_path)
    th.join(10)
    assert r.returncode == 0, r.stderr
    assert got[0].decode().splitlines()[0] == HEADER
    assert os.path.exists(tmp_path / "f.png") and sorted(p.name for p in tmp_path.iterdir()) == ["f.png", "pipe.csv"]


def test_symlinked_output_and_mode(tmp_path, run):
    (tmp_path / "run42.csv").write_text("old\n")
    os.chmod(tmp_path / "run42.csv", 0o600)
    (tmp_path / "latest.csv").symlink_to("run42.csv")
    r = run(["solve", "--mode", "1R2T", "--rate", "20", "--no-plot", "--out", "latest.csv"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "latest.csv").is_symlink()
    assert (tmp_path / "run42.csv").read_text().splitlines()[0] == HEADER
    assert os.stat(tmp_path / "run42.csv").st_mode & 0o777 == 0o600


# -- 2. the same file twice ---------------------------------------------------------------
@pytest.mark.parametrize("cmd", [["solve", "--mode", "1R2T", "--rate", "20"], ["dme", "--grid", "5"]])
@pytest.mark.parametrize("out, plot", [("same.png", "same.png"), ("./same.png", "same.png"), ("link.png", "a.png")])
def test_same_output_twice_is_refused(tmp_path, cmd, out, plot, run):
    (tmp_path / "link.png").symlink_to("a.png")
    r = run([*cmd, "--out", out, "--plot", plot], tmp_path)
    _one_line_error(r, 2, "same file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.png"]


# -- 6. signals -----------------------------------------------------------------------------
@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_during_write_leaves_no_litter(tmp_path, sig, code):
    env = dict(os.environ, RPM_CASADI_COMPILE="0")
    p = subprocess.Popen([*CMD, "solve", "--rate", "20000", "--duration", "2", "--no-plot"], cwd=tmp_path, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 100
    while not _litter(tmp_path) and p.poll() is None and time.time() < deadline:
        time.sleep(0.005)
    assert _litter(tmp_path), "no temporary file seen"
    p.send_signal(sig)
    out, err = p.communicate(timeout=60)
    assert p.returncode == code, (p.returncode, err)
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    left = [x.name for x in tmp_path.iterdir()]
    # Normally the CSV never appears; on a loaded machine the write may just have finished.
    assert left == [] or (left == ["forces.csv"] and len(read_forces_csv(tmp_path / "forces.csv")["t"]) == 80002), left


def _rss_mb(pid):
    with open(f"/proc/{pid}/status") as fh:
        return next(int(line.split()[1]) for line in fh if line.startswith("VmRSS")) / 1024


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs /proc")
def test_sigint_while_solving(tmp_path):
    """Ctrl-C while solving (the interpreter's own start-up, before main, is not covered)."""
    p = subprocess.Popen([*CMD, "solve", "--rate", "20000", "--no-plot", "--no-compile"], cwd=tmp_path,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 100
    while p.poll() is None and _rss_mb(p.pid) < 250 and time.time() < deadline:  # well above what the imports take
        time.sleep(0.01)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, (p.returncode, err)
    assert err.strip().splitlines() == ["rpm-casadi solve: interrupted"]
    assert list(tmp_path.iterdir()) == []


# -- 7. memory --------------------------------------------------------------------------------
@pytest.mark.parametrize("args", [["solve", "--rate", "1e6"], ["solve", "--duration", "1e4"],
                                  ["solve", "--mode", "2R1T", "--rate", "1e6", "--compare-methods"],
                                  ["verify", "--rate", "1e6"], ["dme", "--grid", "1001"]])
def test_too_large_runs_refused_quickly(tmp_path, args):
    t0 = time.perf_counter()
    r = run_process([*args, "--no-plot"], tmp_path, timeout=60, preexec_fn=_limit_memory)
    line = _one_line_error(r, 2, "GB", "bytes")
    assert "samples" in line or "cells" in line
    assert time.perf_counter() - t0 < 30
    assert list(tmp_path.iterdir()) == []


def test_min_duration_static_load_first(tmp_path):
    """The weight alone (tau3 ~ 6.7 N) breaks |f| <= 0.5 N: exit 3 at once, not after stretching to 10^4 s."""
    t0 = time.perf_counter()
    r = run_process(["solve", "--min-duration", "--fmin", "-0.5", "--fmax", "0.5", "--no-plot"], tmp_path,
                    timeout=60, preexec_fn=_limit_memory)
    _one_line_error(r, 3, "static load")
    assert time.perf_counter() - t0 < 30


# -- 11. outputs checked before any work -------------------------------------------------------
@pytest.mark.parametrize("args, text", [
    (["verify", "--plot", "v.bogus"], "'bogus'"),
    (["verify", "--plot", "missing/v.png"], "folder"),
    (["solve", "--out", "missing/x.csv"], "folder"),
    (["dme", "--plot", "missing/d.png"], "folder"),
    (["solve", "--compare-methods", "--out", "missing/c.csv"], "folder"),
    (["codegen", "--out", "missing/sub/pkg"], "folder"),
])
def test_bad_output_paths_fail_at_once(tmp_path, args, text, run):
    """(Paths in a missing folder inside tmp_path: as root, /nonexistent/... could be created.)"""
    t0 = time.perf_counter()
    r = run(args, tmp_path)
    _one_line_error(r, 2, text)
    assert time.perf_counter() - t0 < 5  # refused before the work
    assert list(tmp_path.iterdir()) == []


# -- 12. a missing QP solver names its extra --------------------------------------------------
def test_missing_qp_solver_names_the_extra(tmp_path, monkeypatch, capsys):
    import qpsolvers

    from rpm_casadi.cli.main import main

    monkeypatch.setattr(qpsolvers, "available_solvers", [s for s in qpsolvers.available_solvers if s != "daqp"])
    monkeypatch.chdir(tmp_path)
    code = main(["solve", "--mode", "1R2T", "--rate", "20", "--no-plot", "--method", "qp:daqp"])
    err = capsys.readouterr().err
    assert code == 2 and "pip install 'rpm-casadi[daqp]'" in err, err
    assert list(tmp_path.iterdir()) == []


# -- 13. smaller ones ---------------------------------------------------------------------------
@pytest.mark.parametrize("extra", [[], ["--out", "-"]])
def test_broken_pipe_exits_quietly(tmp_path, extra):
    with open(tmp_path / "err.txt", "w+") as err:
        p = subprocess.Popen([*CMD, "solve", "--mode", "1R2T", "--rate", "200", "--no-plot", *extra], cwd=tmp_path,
                             stdout=subprocess.PIPE, stderr=err)
        p.stdout.close()  # the reader is gone before anything is written, as in `rpm-casadi solve | true`
        p.wait(60)
        err.seek(0)
        text = err.read()
    assert p.returncode == 141, (p.returncode, text)
    assert text == ""
    assert sorted(x.name for x in tmp_path.iterdir()) == ["err.txt"] + ([] if extra else ["forces.csv"])


def test_compare_methods_writes_the_table(tmp_path, run):
    r = run(["solve", "--mode", "1R2T", "--rate", "50", "--compare-methods", "--fmin", "-5", "--fmax", "5",
             "--out", "cmp.csv"], tmp_path)
    assert r.returncode == 0, r.stderr
    c = read_table(tmp_path / "cmp.csv", text_columns=("method",))
    assert list(c)[:7] == ["method", "peak_f1", "peak_f2", "peak_f3", "peak_f4", "peak_reaction", "reaction_inf"]
    assert {"pinv", "exact", "max-margin"} <= set(c["method"])
    ref = run(["solve", "--mode", "1R2T", "--rate", "50", "--no-plot", "--out", "pinv.csv"], tmp_path)
    F = read_forces_csv(tmp_path / "pinv.csv")
    k = list(c["method"]).index("pinv")
    for i in range(4):
        assert c[f"peak_f{i + 1}"][k] == pytest.approx(np.max(np.abs(F[f"f{i + 1}"])), rel=1e-12), ref.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cmp.csv", "pinv.csv"]


def test_compare_methods_without_out_writes_nothing(tmp_path, run):
    r = run(["solve", "--mode", "1R2T", "--rate", "20", "--compare-methods"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_codegen_refuses_a_non_empty_folder(tmp_path, run):
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "mine.c").write_text("keep me")
    r = run(["codegen", "--out", "pkg"], tmp_path)
    _one_line_error(r, 2, "--force", "not empty")
    assert os.listdir(tmp_path / "pkg") == ["mine.c"]
    r = run(["codegen", "--out", "pkg", "--force"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "pkg" / "rpm_casadi_gen.c").exists() and (tmp_path / "pkg" / "mine.c").read_text() == "keep me"


def test_cond_max_option(tmp_path, run):
    args = ["solve", "--mode", "1R2T", "--rate", "20", "--no-plot", "--weights", "1e-12,1,1,1"]
    r = run(args, tmp_path)
    _one_line_error(r, 1, "--cond-max")
    r = run([*args, "--cond-max", "1e30"], tmp_path)
    assert r.returncode == 0, r.stderr
    r = run([*args, "--cond-max", "0.5"], tmp_path)
    _one_line_error(r, 2, "--cond-max")


def test_dme_mode_lists_only_its_modes(tmp_path, run):
    line = _one_line_error(run(["dme", "--mode", "garbage"], tmp_path), 2, "1R2T", "2R1T")
    assert "4DOF" not in line


@pytest.mark.parametrize("cmd", ["solve", "dme", "verify", "codegen", "params"])
def test_unknown_option_names_the_subcommand(tmp_path, cmd, run):
    r = run([cmd, *(["--out", "pkg"] if cmd == "codegen" else []), "--bogus"], tmp_path)
    assert r.returncode == 2 and list(tmp_path.iterdir()) == []
    assert r.stderr.startswith(f"rpm-casadi {cmd}: error: unrecognized arguments: --bogus"), r.stderr


def test_params_print_clean_and_round_trip(tmp_path, run):
    from rpm_casadi.description import DEFAULT_PARAMETERS, load_parameters

    r = run(["params"], tmp_path)
    assert r.returncode == 0
    assert "99999" not in r.stdout and "00000000" not in r.stdout, r.stdout
    (tmp_path / "p.toml").write_text(r.stdout)
    assert load_parameters(tmp_path / "p.toml") == DEFAULT_PARAMETERS
    r2 = run(["params", "--params", "p.toml"], tmp_path)
    assert r2.stdout == r.stdout


@pytest.mark.parametrize("args, count", [(["--rate", "1e-9"], "2 samples"), (["--duration", "0.001"], "2 samples")])
@pytest.mark.parametrize("cmd", ["solve", "verify"])
def test_too_few_samples_refused(tmp_path, cmd, args, count, run):
    r = run([cmd, "--mode", "1R2T", "--no-plot", *args], tmp_path)
    _one_line_error(r, 2, count)


# -- issue 18, in-process: empty paths, several outputs, bounds, --vmax, trajectory rates ----------
def _main(argv, capsys):
    """``main(argv)`` in this process: (exit status, stderr); argparse's usage errors included."""
    from rpm_casadi.cli.main import main

    try:
        code = main(argv)
    except SystemExit as exc:  # usage errors found by argparse itself
        code = exc.code
    return code, capsys.readouterr().err


@pytest.mark.parametrize("argv", [["codegen", "--out", ""], ["codegen", "--out", "", "--force"],
                                  ["solve", "--mode", "1R2T", "--out", ""], ["solve", "--mode", "1R2T", "--plot", ""],
                                  ["dme", "--out", ""], ["capability", "--fmin", "-3", "--fmax", "3", "--plot", ""],
                                  ["optimize", "--out", ""], ["sweep", "--vary", "a=0.08,0.09", "--out", ""],
                                  ["verify", "--plot", ""]])
def test_empty_output_path_is_a_usage_error_before_any_work(tmp_path, monkeypatch, capsys, argv):
    """``codegen --out ""`` wrote into the current folder and replaced its README.md and Makefile."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "README.md").write_text("mine\n")
    (tmp_path / "Makefile").write_text("all:\n")
    t0 = time.perf_counter()
    code, err = _main(argv, capsys)
    assert code == 2 and "empty" in err and "Traceback" not in err, err
    assert time.perf_counter() - t0 < 5  # refused while parsing, not after the work
    assert sorted(p.name for p in tmp_path.iterdir()) == ["Makefile", "README.md"]
    assert (tmp_path / "README.md").read_text() == "mine\n" and (tmp_path / "Makefile").read_text() == "all:\n"


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize("outputs, named", [(["--out", "x.csv", "--plot", "/dev/full"], "/dev/full"),
                                            (["--out", "/dev/full", "--plot", "f.png"], "/dev/full")])
def test_a_failed_output_leaves_every_old_file(tmp_path, monkeypatch, capsys, outputs, named):
    """``solve --out x.csv --plot /dev/full`` exited 1 after x.csv was replaced; --out /dev/full said [Errno 28]."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "x.csv").write_text("old csv\n")
    (tmp_path / "f.png").write_bytes(b"old png")
    code, err = _main(["solve", "--mode", "1R2T", "--rate", "20", *outputs], capsys)
    assert code == 1, err
    line = err.strip().splitlines()[-1]
    assert f"cannot write {named!r}: No space left on device" in line and "Errno" not in line, line
    assert (tmp_path / "x.csv").read_text() == "old csv\n" and (tmp_path / "f.png").read_bytes() == b"old png"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.png", "x.csv"]


@pytest.mark.parametrize("argv, text", [
    (["solve", "--mode", "1R2T", "--duration", "1e300"], "--duration 1e+300 s is not a plausible duration"),
    (["solve", "--mode", "1R2T", "--duration", "1e-6"], "not a plausible duration"),
    (["solve", "--mode", "1R2T", "--rate", "1e300"], "--rate 1e+300 Hz is not a plausible sample rate"),
    (["verify", "--duration", "1e300", "--no-plot"], "not a plausible duration"),
    (["sweep", "--vary", "a=0.08,0.09", "--rate", "1e12", "--serial"], "not a plausible sample rate"),
    (["dme", "--theta-range", "-1e300,1e300"], "--theta-range: -1e+300,1e+300 rad is not a plausible range"),
    (["capability", "--fmin", "-3", "--fmax", "3", "--x-range", "-1km,1"], "unit"),
    (["capability", "--fmin", "-3", "--fmax", "3", "--x-range", "-50,50"], "not a plausible range"),
])
def test_implausible_numbers_at_the_cli_are_refused(tmp_path, monkeypatch, capsys, argv, text):
    """``--duration 1e300`` printed a sample count with hundreds of digits."""
    monkeypatch.chdir(tmp_path)
    code, err = _main(argv, capsys)
    assert code == 2 and text in err and len(err.strip().splitlines()) == 1, err
    assert not any(len(tok) > 30 for tok in err.split()), err  # no number of hundreds of digits
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("text, want", [("1e-2", [0.01] * 4), ("2E-1", [0.2] * 4), ("inf", [np.inf] * 4),
                                        ("0.5", [0.5] * 4), (".5e0", [0.5] * 4)])
def test_vmax_single_value_in_exponent_notation(text, want):
    """``--vmax 1e-2`` was refused as "takes no unit" (the e of the exponent counted as a unit)."""
    from rpm_casadi.cli.time_optimal_run import parse_vmax

    assert parse_vmax(text).tolist() == want


@pytest.mark.parametrize("text", ["0.2m/s", "200mm/s", "1e-2x"])
def test_vmax_single_value_with_a_unit_is_still_refused(text):
    from rpm_casadi.cli.time_optimal_run import parse_vmax
    from rpm_casadi.errors import InputError

    with pytest.raises(InputError, match="takes no unit"):
        parse_vmax(text)


def test_trajectory_with_doubled_rates_is_warned(tmp_path, monkeypatch, capsys, caplog):
    """``solve --trajectory`` with velocities twice the positions' derivative was accepted without a word."""
    import logging

    monkeypatch.chdir(tmp_path)
    t = np.linspace(0.0, 1.0, 101)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    sd = 30 * t**2 - 60 * t**3 + 30 * t**4
    rows = ["t,theta,x,z,dtheta,dx,dz"]
    rows += [",".join(str(float(v)) for v in (t[k], 0.1 * s[k], 0.0, 0.23 + 0.02 * s[k], 0.2 * sd[k], 0.0,
                                              0.04 * sd[k])) for k in range(len(t))]
    (tmp_path / "tr.csv").write_text("\ufeff" + "\n".join(rows) + "\n")  # a spreadsheet's BOM too
    with caplog.at_level(logging.WARNING, logger="rpm_casadi"):
        code, err = _main(["solve", "--trajectory", "tr.csv", "--no-plot", "--out", "f.csv"], capsys)
    assert code == 0, err
    warned = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warned) == 1 and "velocities" in warned[0] and "tr.csv" in warned[0] and "line" in warned[0]
    assert (tmp_path / "f.csv").exists()


def test_cli_doc_names_every_command_without_a_count():
    """docs/cli.md said "seven commands" and left out optimize."""
    import re

    from rpm_casadi.cli.main import build_parser

    doc = open(os.path.join(os.path.dirname(__file__), "..", "docs", "cli.md"), encoding="utf-8").read()
    intro = doc.split("\n## ", 1)[0]
    commands = set(build_parser().parse_args(["params"])._subparsers)
    assert "optimize" in commands
    for name in commands:
        assert f"`{name}`" in intro, f"docs/cli.md's opening paragraph does not name {name}"
        assert f"\n## `rpm-casadi {name}`" in doc, f"docs/cli.md has no section for {name}"
    counts = r"\b(two|three|four|five|six|seven|eight|nine|ten|eleven|twelve|\d+) (sub)?commands\b"
    assert not re.search(counts, intro, re.IGNORECASE), "the command count would go stale"
