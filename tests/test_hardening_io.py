"""Whole-file writes to what a path names: symlinks, file modes, hard links, FIFOs, devices."""

import os
import stat
import threading

import pytest

from rpm_casadi.errors import InputError
from rpm_casadi.io import atomic_write_files, atomic_write_text
from rpm_casadi.io.targets import check_output_paths, is_stdout, output_kind


def _read_fifo(path, out):
    with open(path, "rb") as fh:
        out.append(fh.read())


def _fifo_reader(path):
    got: list[bytes] = []
    th = threading.Thread(target=_read_fifo, args=(path, got), daemon=True)
    th.start()
    return th, got


def test_symlink_target_replaced_link_kept(tmp_path):
    target = tmp_path / "run42.csv"
    target.write_text("old\n")
    link = tmp_path / "latest.csv"
    link.symlink_to("run42.csv")
    atomic_write_text(link, "new\n")
    assert link.is_symlink() and os.readlink(link) == "run42.csv"
    assert target.read_text() == "new\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["latest.csv", "run42.csv"]


def test_dangling_symlink_creates_its_target(tmp_path):
    link = tmp_path / "latest.csv"
    link.symlink_to("run43.csv")
    atomic_write_text(link, "x\n")
    assert link.is_symlink() and (tmp_path / "run43.csv").read_text() == "x\n"


def test_existing_mode_is_kept(tmp_path):
    p = tmp_path / "secret.csv"
    p.write_text("old\n")
    os.chmod(p, 0o600)
    atomic_write_text(p, "new\n")
    assert stat.S_IMODE(os.stat(p).st_mode) == 0o600 and p.read_text() == "new\n"
    atomic_write_files([(str(p), lambda tmp: open(tmp, "w").write("newer\n"))])
    assert stat.S_IMODE(os.stat(p).st_mode) == 0o600 and p.read_text() == "newer\n"


def test_hard_link_is_replaced_not_written_through(tmp_path):
    """The documented choice: the path named gets a new file (whole); other names keep the old one."""
    p, other = tmp_path / "a.csv", tmp_path / "b.csv"
    p.write_text("old\n")
    os.link(p, other)
    atomic_write_text(p, "new\n")
    assert p.read_text() == "new\n" and other.read_text() == "old\n"


def test_fifo_is_streamed_to_not_replaced(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    th, got = _fifo_reader(fifo)
    atomic_write_text(fifo, "a,b\n1,2\n")
    th.join(10)
    assert got == [b"a,b\n1,2\n"]
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]


def test_symlink_to_fifo_with_a_regular_file(tmp_path):
    """A link to a FIFO (as /dev/stdout is a link to a pipe or a terminal) is streamed to, the link kept."""
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    link = tmp_path / "out.csv"
    link.symlink_to(fifo)
    th, got = _fifo_reader(fifo)

    def text(s):
        return lambda tmp: open(tmp, "w").write(s)

    atomic_write_files([(str(link), text("streamed\n")), (str(tmp_path / "f.txt"), text("file\n"))])
    th.join(10)
    assert got == [b"streamed\n"] and link.is_symlink() and stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert (tmp_path / "f.txt").read_text() == "file\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt", "out.csv", "pipe"]


def test_output_kinds(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    assert is_stdout("-") and is_stdout("/dev/stdout") and not is_stdout("x.csv")
    assert output_kind("-") == "stdout"
    assert output_kind(str(fifo)) == "stream" and output_kind("/dev/null") == "stream"
    assert output_kind(str(tmp_path / "new.csv")) == "file"


def test_check_output_paths_same_file(tmp_path):
    (tmp_path / "a.png").write_bytes(b"")
    (tmp_path / "link.png").symlink_to("a.png")
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        for a, b in [("x.png", "x.png"), ("./x.png", "x.png"), ("link.png", "a.png"),
                     (str(tmp_path / "x.png"), "sub/../x.png"), ("-", "/dev/stdout")]:
            with pytest.raises(InputError, match="same file"):
                check_output_paths([("--out", a), ("--plot", b)])
        check_output_paths([("--out", "x.csv"), ("--plot", "x.png")])
        with pytest.raises(InputError, match="folder"):
            check_output_paths([("--out", "missing/x.csv")])
        with pytest.raises(InputError, match="is a folder"):
            check_output_paths([("--out", str(tmp_path))])
    finally:
        os.chdir(cwd)


# -- issue 18: transactions, named write errors, empty paths, bounded reads, BOM, rates -------
import io  # noqa: E402
import logging  # noqa: E402
import sys  # noqa: E402

import numpy as np  # noqa: E402

from rpm_casadi.io import AtomicFiles, read_input_bytes, read_motion_csv, read_table  # noqa: E402
from rpm_casadi.io.motion_csv import warn_inconsistent_rates  # noqa: E402

MODES = {"1R2T": ("theta", "x", "z"), "2R1T": ("theta", "phi", "z")}


def _writer(text):
    def write(tmp):
        with open(tmp, "w") as fh:
            fh.write(text)
    return write


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_failed_stream_leaves_the_first_file_as_it_was(tmp_path):
    """issue 18.2: a second output that fails (a full device) must not replace the first."""
    first = tmp_path / "x.csv"
    first.write_text("old\n")
    with pytest.raises(OSError) as info:
        atomic_write_files([(str(first), _writer("new\n")), ("/dev/full", _writer("figure" * 1000))])
    assert first.read_text() == "old\n"
    assert "/dev/full" in str(info.value) and "Errno" not in str(info.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.csv"]


def test_failed_rename_puts_the_renamed_files_back(tmp_path):
    """A rename that fails after another succeeded: the one renamed gets its old content back."""
    a, b, c = tmp_path / "a.csv", tmp_path / "b.png", tmp_path / "c.png"
    a.write_text("old a\n")
    os.link(a, tmp_path / "a-link.csv")  # the old file keeps its inode and its other name

    def sabotage(tmp):  # b.png becomes a non-empty folder after it was staged: its rename fails
        open(tmp, "w").write("new b\n")
        b.mkdir()
        (b / "keep").write_text("x")

    with pytest.raises(OSError) as info:
        atomic_write_files([(str(a), _writer("new a\n")), (str(c), _writer("new c\n")), (str(b), sabotage)])
    assert a.read_text() == "old a\n" and os.path.samefile(a, tmp_path / "a-link.csv")
    assert not c.exists()  # it did not exist before, so it does not after
    assert "b.png" in str(info.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-link.csv", "a.csv", "b.png"]


def test_write_error_names_the_output(tmp_path):
    def full(tmp):
        raise OSError(28, "No space left on device")

    target = tmp_path / "x.png"
    with pytest.raises(OSError) as info:
        atomic_write_files([(str(target), full)])
    assert str(info.value) == f"cannot write {str(target)!r}: No space left on device"
    assert info.value.errno == 28 and list(tmp_path.iterdir()) == []


def test_transaction_commits_all_or_none(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    with AtomicFiles() as tx:
        open(tx.stage(a), "w").write("A")
        open(tx.stage(b), "w").write("B")
        assert not a.exists() and not b.exists()  # nothing in place before the block ends
    assert a.read_text() == "A" and b.read_text() == "B"
    with pytest.raises(RuntimeError):
        with AtomicFiles() as tx:
            open(tx.stage(a), "w").write("A2")
            raise RuntimeError("stop")
    assert a.read_text() == "A" and sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]


@pytest.mark.parametrize("path", ["", " "])
def test_empty_output_path_is_refused(tmp_path, monkeypatch, path):
    """issue 18.1: an empty path names the current folder; it must be an error, writing nothing."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError, match="empty"):
        atomic_write_text(path, "x")
    with pytest.raises(InputError, match="empty"):
        check_output_paths([("--out", path)])
    assert list(tmp_path.iterdir()) == []


def _returns_within(seconds, fn, *args, **kw):
    """Run fn in a thread; fail (not hang) if it does not return in time. Returns its exception or value."""
    box = []

    def call():
        try:
            box.append(fn(*args, **kw))
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            box.append(exc)

    th = threading.Thread(target=call, daemon=True)
    th.start()
    th.join(seconds)
    assert box, f"{fn.__name__} did not return within {seconds} s"
    return box[0]


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_endless_device_and_fifo_are_refused_at_once(tmp_path):
    """issue 18.12: /dev/zero would be read forever, a FIFO without a writer would block."""
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    for path, kind in (("/dev/zero", "a device"), (str(fifo), "a FIFO"), (str(tmp_path), "a folder")):
        got = _returns_within(10, read_input_bytes, path, limit=1000, what="--params")
        assert isinstance(got, InputError) and kind in str(got) and "--params" in str(got), got


def test_input_size_cap_and_stdin(tmp_path, monkeypatch):
    big = tmp_path / "big.csv"
    big.write_bytes(b"x" * 1001)
    with pytest.raises(InputError, match="larger than"):
        read_input_bytes(big, limit=1000)
    assert read_input_bytes(big, limit=1001) == b"x" * 1001
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"from stdin")))
    assert read_input_bytes("-", limit=100) == b"from stdin"
    with pytest.raises(InputError, match="empty"):
        read_input_bytes("", limit=100)


def test_byte_order_mark_is_accepted(tmp_path):
    """issue 18.15: a spreadsheet's UTF-8 BOM must not become part of the first column's name."""
    f = tmp_path / "w.csv"
    f.write_bytes("\ufefftheta,x,z\n0,0,0.23\n0.1,0.01,0.24\n".encode())
    t = read_motion_csv(f, MODES)
    assert t.mode == "1R2T" and t.q.tolist() == [[0, 0, 0.23], [0.1, 0.01, 0.24]]
    g = tmp_path / "t.csv"
    g.write_bytes("\ufeffa,b\n1,2\n".encode())
    assert read_table(g)["a"].tolist() == [1.0]


def _quintic(t, T):
    s = t / T
    return 10 * s**3 - 15 * s**4 + 6 * s**5, (30 * s**2 - 60 * s**3 + 30 * s**4) / T, \
        (60 * s - 180 * s**2 + 120 * s**3) / T**2


def _trajectory_file(path, t, scale_v=1.0, scale_a=1.0, time_factor=1.0):
    """A 1R2T trajectory CSV along a quintic between two poses, with its exact rates (scaled)."""
    s, sd, sdd = _quintic(t, t[-1])
    q0, dq = np.array([0.0, -0.02, 0.23]), np.array([0.1, 0.04, 0.02])
    rows = ["t,theta,x,z,dtheta,dx,dz,ddtheta,ddx,ddz"]
    for k in range(len(t)):
        q = q0 + s[k] * dq
        rows.append(",".join(repr(float(v)) for v in [t[k] * time_factor, *q, *(scale_v * sd[k] * dq),
                                                      *(scale_a * sdd[k] * dq)]))
    path.write_text("\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize("n", [11, 1001])
def test_consistent_rates_give_no_warning(tmp_path, caplog, n):
    f = _trajectory_file(tmp_path / "ok.csv", np.linspace(0, 2.0, n))
    with caplog.at_level(logging.WARNING, logger="rpm_casadi"):
        assert warn_inconsistent_rates(read_motion_csv(f, MODES, timed=True), str(f)) == []
    assert not caplog.records


@pytest.mark.parametrize("kw, what", [({"scale_v": 2.0}, "velocities"), ({"scale_a": 2.0}, "accelerations"),
                                      ({"time_factor": 1000.0}, "velocities")])
def test_inconsistent_rates_are_warned_with_the_worst_line(tmp_path, caplog, kw, what):
    """issue 18.16: velocities twice the derivative, or times in ms, were accepted without a word."""
    t = np.linspace(0, 2.0, 201)
    f = _trajectory_file(tmp_path / "bad.csv", t, **kw)
    with caplog.at_level(logging.WARNING, logger="rpm_casadi"):
        msgs = warn_inconsistent_rates(read_motion_csv(f, MODES, timed=True), str(f))
    assert any(what in m for m in msgs) and [r.getMessage() for r in caplog.records] == msgs
    # The worst line, independently: the given rates are a multiple of the true ones, so they
    # depart most where the true rate peaks (the quintic's acceleration peaks twice).
    s, sd, sdd = _quintic(t, t[-1])
    true = sdd if what == "accelerations" else sd
    if kw.get("time_factor"):
        true = sd / 1000.0  # the derivative the file's (ms) times imply; the given rates are 1000x it
    line = int(next(m for m in msgs if what in m).split("worst on line ")[1].split(",")[0])
    assert abs(true[line - 2]) >= 0.98 * np.max(np.abs(true)), line  # line 1 is the header


def test_stdin_is_read_once_and_reused(monkeypatch):
    """A command that reads its input twice (the mode from the header, then the data) sees it both times."""
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"theta,x,z\n0,0,0.23\n0.1,0.01,0.24\n")))
    first = read_motion_csv("-", MODES)
    again = read_motion_csv("-", MODES, option="--trajectory")
    assert first.q.tolist() == again.q.tolist() == [[0, 0, 0.23], [0.1, 0.01, 0.24]]


def test_errors_about_other_files_pass_unchanged(tmp_path):
    """A writer's error about another file (a compiler not found) is not relabelled as the output's."""
    def missing_tool(tmp):
        raise FileNotFoundError(2, "No such file or directory", "/usr/bin/no-such-cc")

    with pytest.raises(FileNotFoundError) as info:
        atomic_write_files([(str(tmp_path / "lib.so"), missing_tool)])
    assert info.value.filename == "/usr/bin/no-such-cc" and list(tmp_path.iterdir()) == []
