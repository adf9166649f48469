"""The figure helper process (rpm_casadi.plotting.helper): jobs run there, their errors come back as
they were raised, an interrupted wait kills and reaps it, and a helper that cannot do a job leaves
the drawing to the caller."""

from __future__ import annotations

import errno
import os
import pickle
import threading

import pytest

from rpm_casadi.plotting import helper as fh


@pytest.fixture
def helper(monkeypatch):
    monkeypatch.setattr(fh, "wanted", lambda: True)  # the test process has matplotlib imported already
    h = fh.FigureHelper.start()  # nothing preloaded: no matplotlib in the child either
    assert h is not None and h.running
    yield h
    h.close()


def test_a_job_runs_in_the_helper_and_its_error_comes_back(helper, tmp_path):
    src, dst = tmp_path / "a.txt", tmp_path / "b.txt"
    src.write_text("whole\n")
    assert helper.call("shutil:copyfile", str(src), str(dst)) == str(dst)  # its value comes back
    assert dst.read_text() == "whole\n"
    wait = fh.started(helper, "os.path:join", "a", "b")  # sent now, waited for when needed
    assert wait() == os.path.join("a", "b")
    with pytest.raises(FileNotFoundError) as exc:  # the same exception, errno and file name kept
        helper.call("shutil:copyfile", str(tmp_path / "missing"), str(dst))
    assert exc.value.errno == errno.ENOENT and exc.value.filename == str(tmp_path / "missing")
    assert helper.running  # an error in a job does not end the helper
    with pytest.raises(fh.HelperLost, match="do not pickle"):
        helper.call("shutil:copyfile", threading.Lock(), str(dst))


def test_an_interrupted_wait_kills_and_reaps_the_helper(helper, monkeypatch):
    process = helper._process

    def interrupted(stream):
        raise KeyboardInterrupt

    monkeypatch.setattr(fh, "_receive", interrupted)
    with pytest.raises(KeyboardInterrupt):
        helper.call("time:sleep", 30)
    assert process.returncode is not None and not helper.running  # killed and waited for: no zombie
    helper.close()  # twice: nothing more to do


def test_draw_falls_back_to_this_process(helper, tmp_path):
    seen = []
    helper.close()
    fh.draw(helper, f"{__name__}:_record", seen, 1)  # the helper is gone: drawn here
    fh.draw(None, f"{__name__}:_record", seen, 2)
    assert fh.started(helper, f"{__name__}:_record", seen, 3)() is None
    assert seen == [1, 2, 3]


def _record(seen: list, value: int) -> None:
    seen.append(value)


def test_the_helper_is_not_started_where_it_cannot_pay(monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, "matplotlib", None)  # imported here: no helper
    monkeypatch.setenv(fh.ENV, "1")
    assert not fh.wanted()
    monkeypatch.delitem(__import__("sys").modules, "matplotlib")
    assert fh.wanted()  # forced
    monkeypatch.setenv(fh.ENV, "0")
    assert not fh.wanted() and fh.FigureHelper.start() is None
    monkeypatch.delenv(fh.ENV)
    for cpus, others, expected in ((1, 0, False), (2, 0, True), (2, 1, True), (2, 2, False), (2, None, True)):
        monkeypatch.setattr(fh, "_cpus", lambda c=cpus: c)
        monkeypatch.setattr(fh, "_others_running", lambda o=others: o)
        assert fh.wanted() is expected, (cpus, others)
    with fh.figure_helper(enabled=False) as h:
        assert h is None


def test_the_force_figure_data_unpickle_with_numpy_alone():
    """What the CLI sends the helper: plain arrays, not the solutions (whose classes import the model)."""
    from rpm_casadi import ForceSplit, solve_trajectory
    from rpm_casadi.plotting.forces import forces_figure
    from rpm_casadi.trajectories import paper_motion

    sol = solve_trajectory("1R2T", paper_motion("1R2T", 0.5).sample(50), split=ForceSplit("exact", fmin=-2.0,
                                                                                             fmax=2.0))
    data = pickle.dumps(forces_figure([sol]))
    assert b"rpm_casadi.mechanism" not in data and b"rpm_casadi.distribution" not in data
    back = pickle.loads(data)
    assert back.phases[0].F.tolist() == sol.F.tolist() and back.fmin == (-2.0,) * 4
    outside = [bool(b) for b in back.phases[0].outside]
    assert outside == [bool(((sol.F[:, i] < -2.0 - 1e-6) | (sol.F[:, i] > 2.0 + 1e-6)).any()) for i in range(4)]
