"""Figures drawn in a helper process that imports matplotlib while the caller works.

A command line run that draws a figure spends about half a second importing matplotlib and
the figure modules, on one core, while the other core idles. :meth:`FigureHelper.start`
starts a second interpreter (``python -m rpm_casadi.plotting.helper``) that imports them at
once, in parallel with the caller's own imports and solve. A job is a function named
``"module:function"`` and its arguments, pickled: :meth:`FigureHelper.submit` sends it and
:meth:`FigureHelper.result` waits for its value (:meth:`FigureHelper.call` does both). The CLI
sends the figure's data as soon as it has it and gets the figure back as bytes
(:func:`started`), so that the helper draws while the command writes its CSV, and only the
command writes files (whole, see :mod:`rpm_casadi.io.atomic`).

Robustness:

* the helper ignores SIGINT (Ctrl-C reaches the whole process group): the caller decides. If
  a wait is interrupted (KeyboardInterrupt, SIGTERM turned into an exception, any error) the
  helper is killed and reaped before the exception goes on;
* an error in a job is raised in the caller as the same exception (an ``OSError`` keeps its
  errno and file name); one that cannot be pickled becomes a ``RuntimeError`` naming it;
* a helper that cannot start, dies, or is given arguments that cannot be pickled raises
  :class:`HelperLost`; :func:`draw` and :func:`started` then do the job in the calling process;
* :meth:`FigureHelper.close` (also on leaving :func:`figure_helper`) kills a helper still
  running and waits for it: no zombie is left. A helper whose caller dies sees its input
  close and exits.

It is used only where it can win (:func:`wanted`): with a CPU free for it (more than one CPU,
and fewer other tasks running at that moment than CPUs: on a machine whose cores are all busy
the helper gains no time and adds the imports it repeats), when matplotlib is not imported yet
in the calling process (else drawing there costs no import), and unless the environment
variable ``RPM_CASADI_FIGURE_HELPER`` is ``0`` (the tests set it, so that the many figures they
draw in one process do not each start an interpreter); ``1`` skips the CPU tests.
"""

from __future__ import annotations

import contextlib
import gc
import importlib
import os
import pickle
import queue
import signal
import struct
import subprocess
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import IO, Any

__all__ = ["ENV", "FigureHelper", "HelperLost", "draw", "figure_helper", "started", "wanted"]

#: The environment variable that turns the helper off (``0``).
ENV = "RPM_CASADI_FIGURE_HELPER"

_HEADER = struct.Struct("<Q")


class HelperLost(Exception):
    """The helper process cannot do the drawing (not started, gone, or the arguments do not pickle)."""


def _frame(obj: object) -> bytes:
    """One message: ``obj`` pickled, after its length."""
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    return _HEADER.pack(len(data)) + data


def _send(stream: IO[bytes], obj: object) -> None:
    stream.write(_frame(obj))
    stream.flush()


def _read(stream: IO[bytes]) -> bytes:
    """The next message's bytes; EOFError when the other side closed the pipe."""
    head = stream.read(_HEADER.size)
    if len(head) < _HEADER.size:
        raise EOFError("the pipe closed")
    (size,) = _HEADER.unpack(head)
    data = stream.read(size)
    if len(data) < size:
        raise EOFError("the pipe closed in a message")
    return data


def _receive(stream: IO[bytes]) -> Any:
    """The next message; EOFError when the other side closed the pipe."""
    return pickle.loads(_read(stream))


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _others_running() -> int | None:
    """How many other tasks are runnable now (Linux's ``/proc/loadavg``; None where unknown)."""
    try:
        with open("/proc/loadavg", encoding="ascii") as f:
            return int(f.read().split()[3].split("/")[0]) - 1  # this process is one of them
    except (OSError, ValueError, IndexError):
        return None


def wanted() -> bool:
    """Whether a helper can pay: not turned off by :data:`ENV` (``0``), matplotlib not imported in this
    process, and a CPU free for it: more than one, and fewer other tasks running now than CPUs
    (on a machine whose cores are all busy the helper only adds the imports it repeats).
    ``RPM_CASADI_FIGURE_HELPER=1`` skips the CPU tests."""
    setting = os.environ.get(ENV, "").strip()
    if setting == "0" or "matplotlib" in sys.modules:
        return False
    if setting == "1":
        return True
    cpus, others = _cpus(), _others_running()
    return cpus > 1 and (others is None or others < cpus)


class FigureHelper:
    """A running helper process (see the module's text); make one with :meth:`start`."""

    def __init__(self, process: subprocess.Popen[bytes]) -> None:
        self._process: subprocess.Popen[bytes] | None = process
        self._pending = False

    @classmethod
    def start(cls, preload: Sequence[str] = ()) -> FigureHelper | None:
        """Start a helper that imports matplotlib and the modules ``preload`` (names, e.g.
        ``"rpm_casadi.plotting.forces"``: those of the drawing functions and of the classes their
        arguments unpickle into); None where :func:`wanted` says no or the process cannot start."""
        if not wanted():
            return None
        root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)}
        try:
            process = subprocess.Popen([sys.executable, "-m", __name__, *preload], stdin=subprocess.PIPE,
                                       stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env)
        except (OSError, ValueError):
            return None
        return cls(process)

    @property
    def running(self) -> bool:
        return self._process is not None and self._process.poll() is None

    def submit(self, target: str, *args: Any, **kwargs: Any) -> None:
        """Send the job ``target(*args, **kwargs)`` (``target``: ``"module:function"``) without waiting;
        :meth:`result` waits for it. One job at a time. Raises :class:`HelperLost` if the helper cannot take it."""
        process = self._process
        if process is None or process.poll() is not None:
            raise HelperLost("the figure helper is not running")
        if self._pending:
            raise RuntimeError("the figure helper has a job already: wait for its result first")
        assert process.stdin is not None
        try:
            job = _frame((target, args, kwargs))
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            raise HelperLost(f"the job's arguments do not pickle: {exc}") from None
        try:
            process.stdin.write(job)
            process.stdin.flush()
        except (OSError, ValueError) as exc:
            self.close()
            raise HelperLost(f"the figure helper stopped: {exc}") from None
        except BaseException:  # interrupted: the helper stops before the caller cleans up
            self.close()
            raise
        self._pending = True

    def result(self) -> Any:
        """Wait for the job sent last and return what it returned; raises its exception (the same one),
        or :class:`HelperLost` if the helper stopped. Interrupted (Ctrl-C, any exception), the helper is
        killed and reaped before the exception goes on."""
        process = self._process
        if process is None or not self._pending:
            raise HelperLost("the figure helper has no job")
        assert process.stdout is not None
        try:
            status, value = _receive(process.stdout)
        except (OSError, EOFError, pickle.UnpicklingError, ValueError) as exc:
            self.close()
            raise HelperLost(f"the figure helper stopped: {exc}") from None
        except BaseException:
            self.close()
            raise
        self._pending = False
        if status != "ok":
            raise value
        return value

    def call(self, target: str, *args: Any, **kwargs: Any) -> Any:
        """:meth:`submit` then :meth:`result`: run ``target`` in the helper and return its value."""
        self.submit(target, *args, **kwargs)
        return self.result()

    def close(self) -> None:
        """Stop the helper (killed if it still runs) and reap it; closing twice does nothing."""
        process, self._process = self._process, None
        if process is None:
            return
        for stream in (process.stdin, process.stdout):
            with contextlib.suppress(OSError):
                if stream is not None:
                    stream.close()
        if process.poll() is None:
            with contextlib.suppress(OSError):
                process.kill()
        process.wait()


@contextlib.contextmanager
def figure_helper(preload: Sequence[str] = (), *, enabled: bool = True) -> Iterator[FigureHelper | None]:
    """A :class:`FigureHelper` (or None: not ``enabled``, not :func:`wanted`, cannot start) for the block;
    closed when the block ends, however it ends."""
    helper = FigureHelper.start(preload) if enabled else None
    try:
        yield helper
    finally:
        if helper is not None:
            helper.close()


def draw(helper: FigureHelper | None, target: str, *args: Any, **kwargs: Any) -> None:
    """``target(*args, **kwargs)`` (``target``: ``"module:function"``) in the helper, or here if there is
    none or it cannot (:class:`HelperLost`): :func:`started`, waited for at once."""
    started(helper, target, *args, **kwargs)()


def started(helper: FigureHelper | None, target: str, *args: Any, **kwargs: Any) -> Callable[[], Any]:
    """Start ``target(*args, **kwargs)`` in the helper now; the function returned waits for its value.

    Without a helper, or if it cannot do the job (:class:`HelperLost`, now or while waiting), the
    returned function computes the value in this process instead. Meant for a drawing returned as
    bytes (:func:`rpm_casadi.plotting.forces.render_forces_bytes`): the helper draws while the
    caller writes its other outputs, and writes no file itself.
    """
    def here() -> Any:
        return _function(target)(*args, **kwargs)

    if helper is None:
        return here
    try:
        helper.submit(target, *args, **kwargs)
    except HelperLost:
        return here

    def wait() -> Any:
        try:
            return helper.result()
        except HelperLost:
            return here()

    return wait


def _function(target: str) -> Any:
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)


def _warm_up() -> None:
    """Draw a small figure once, unseen, so that the fonts are found and cached before the first job."""
    from .backend import new_figure

    fig = new_figure(figsize=(2, 2))
    ax = fig.subplots()
    ax.plot([0.0, 1.0], [0.0, 1.0], label="x")
    ax.set_ylabel("f₁ [N]")
    ax.legend(loc="best", fontsize=8)
    fig.suptitle("warm-up")
    fig.canvas.draw()


def _reader(stream: IO[bytes], jobs: queue.SimpleQueue[bytes | None]) -> None:
    """Read the jobs as they come (a thread), so that the caller's write of a large job never waits
    for this process's imports; None after the last."""
    try:
        while True:
            jobs.put(_read(stream))
    except (EOFError, OSError, ValueError):
        jobs.put(None)


def _serve(preload: Sequence[str]) -> None:
    """The helper's loop: import, then run each job read from stdin and write its outcome to stdout.

    The cyclic garbage collector is off: the process lives for one command and draws a figure or
    two, and the collections it would run while matplotlib imports and draws cost about a tenth of
    that time for nothing (reference counting still frees what the jobs drop).
    """
    gc.disable()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    sys.stdout = sys.stderr  # a print in a job must not corrupt the replies
    jobs: queue.SimpleQueue[bytes | None] = queue.SimpleQueue()
    threading.Thread(target=_reader, args=(stdin, jobs), daemon=True).start()
    for name in preload:
        with contextlib.suppress(Exception):  # an error shows when a job needs the module
            importlib.import_module(name)
    if any(name.startswith(__package__ + ".") for name in preload) and jobs.empty():  # before a figure
        with contextlib.suppress(Exception):
            _warm_up()
    while (data := jobs.get()) is not None:
        try:
            target, args, kwargs = pickle.loads(data)
            reply: tuple[str, Any] = ("ok", _function(target)(*args, **kwargs))
        except Exception as exc:
            reply = ("error", exc)
        try:
            _send(stdout, reply)
        except (pickle.PicklingError, TypeError, AttributeError):
            _send(stdout, ("error", RuntimeError(f"the job failed: {type(reply[1]).__name__}: {reply[1]}")))


if __name__ == "__main__":  # pragma: no cover (run as the helper process)
    _serve(sys.argv[1:])
