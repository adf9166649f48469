"""Whole-file writes: a temporary file next to the target, then an atomic rename.

What a path names decides how it is written (see :mod:`rpm_casadi.io.targets`):

* a regular file, or a new one: written whole. A symbolic link is followed, so the
  link stays a link and the file it names is replaced; an existing file keeps its
  permission bits (a 600 file stays 600). A file with several hard links is
  replaced too, so the path given gets the new content and the other names keep the
  old one: writing through the link in place would lose the whole-file guarantee
  (a reader or an interrupt could meet half a file), and that guarantee is the
  point of these functions. Ownership is not kept (a new file belongs to the writer).
* anything else that exists (a FIFO, ``/dev/null``, a terminal): it cannot be
  replaced, so the content is made in a temporary file and then copied to it.
* ``-`` and ``/dev/stdout``: copied to file descriptor 1.

Several files are written as one transaction (:class:`AtomicFiles`): each is staged
in its temporary file, and only when every one is complete are they put in place:
first the streams (which cannot be taken back), then the renames of the regular
files. If a stream or a rename fails, the files already renamed get their old
content back, so a failure leaves every old file as it was. An error names the path
the user gave (``cannot write 'x.png': No space left on device``), never only an
errno or a temporary file.

A temporary file's name is recorded before the file is made, so an interrupt (an
exception such as ``KeyboardInterrupt`` at any point) never leaves one behind: the
clean-up runs for any exception and removes what was recorded. SIGINT and SIGTERM
are held while several files are renamed into place, so that they appear together.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import signal
import stat
import sys
import tempfile
from collections.abc import Callable, Iterator

from ..errors import InputError
from .targets import final_path, output_kind

__all__ = ["AtomicFiles", "atomic_write_text", "atomic_path", "atomic_write_files", "write_text"]

_HELD = tuple(s for s in (getattr(signal, "SIGINT", None), getattr(signal, "SIGTERM", None)) if s is not None)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM (delivered when the block ends) where the platform allows."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _umask_mode() -> int:
    """File mode an ordinary ``open(path, "w")`` would give (0666 less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


class _Target:
    """One output: how it is written, the temporary file, and how it is put in place."""

    def __init__(self, path: str | os.PathLike):
        self.path = os.fspath(path)
        if self.path.strip() == "":
            raise InputError("an output path is empty; give a file name (or - for standard output)")
        self.kind = output_kind(self.path)
        self.file = final_path(self.path) if self.kind == "file" else None
        self.tmp: str | None = None
        self.saved: str | None = None  # the old file, kept while a transaction commits

    def make_temp(self) -> str:
        base = os.path.basename(self.file or self.path) or "output"
        ext = os.path.splitext(base)[1]
        folder = os.path.dirname(self.file) if self.file else tempfile.gettempdir()
        while True:
            tmp = os.path.join(folder, f".{base}.{secrets.token_hex(4)}.tmp{ext}")
            self.tmp = tmp  # recorded first: an interrupt from here on finds it
            try:
                fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            except FileExistsError:
                self.tmp = None
                continue
            except OSError as exc:
                self.tmp = None
                why = "its folder does not exist" if not os.path.isdir(folder) else (exc.strerror or str(exc))
                raise _named(exc, self.path, why) from None
            break
        os.close(fd)
        mode = _umask_mode()
        if self.file is not None:
            with contextlib.suppress(OSError):
                mode = stat.S_IMODE(os.stat(self.file).st_mode)
        os.chmod(tmp, mode)
        return tmp

    def commit(self) -> None:
        """Put the staged file in place: a rename for a regular file, a copy for a stream."""
        assert self.tmp is not None
        try:
            if self.file is not None:
                os.replace(self.tmp, self.file)
            else:
                with open(self.tmp, "rb") as src:
                    if self.kind == "stdout":
                        sys.stdout.flush()
                        with open(1, "wb", closefd=False) as dst:
                            shutil.copyfileobj(src, dst)
                    else:
                        with open(self.path, "wb") as dst:
                            shutil.copyfileobj(src, dst)
                os.unlink(self.tmp)
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise _named(exc, self.path) from None
        self.tmp = None

    def backup(self) -> None:
        """Keep the file now at the target under a temporary name (a hard link, else a copy), for :meth:`restore`."""
        if self.file is None or not os.path.lexists(self.file):
            return
        folder, base = os.path.dirname(self.file), os.path.basename(self.file)
        saved = os.path.join(folder, f".{base}.{secrets.token_hex(4)}.old")
        self.saved = saved  # recorded first, as for the temporary file
        try:
            os.link(self.file, saved)
        except OSError:
            try:
                shutil.copy2(self.file, saved)
            except OSError as exc:
                self.saved = None
                with contextlib.suppress(OSError):
                    os.unlink(saved)
                raise _named(exc, self.path, f"cannot keep the old file while replacing it "
                                             f"({exc.strerror or exc})") from None

    def restore(self) -> None:
        """Undo a commit of a regular file: the old file back (or none, if there was none)."""
        assert self.file is not None
        with contextlib.suppress(OSError):
            if self.saved is not None:
                os.replace(self.saved, self.file)
                self.saved = None
            else:
                os.unlink(self.file)

    def forget(self) -> None:
        """Remove the kept old file (after a commit that stays)."""
        saved, self.saved = self.saved, None
        if saved is not None:
            with contextlib.suppress(OSError):
                os.unlink(saved)

    def discard(self) -> None:
        """Remove the temporary file and the kept old file, if any are left."""
        if self.tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(self.tmp)
            self.tmp = None
        self.forget()


def _writing(exc: OSError, tmp: str) -> bool:
    """Whether ``exc`` is a failure to write the temporary file ``tmp`` (no other file named, no broken pipe).

    Such an error is re-raised naming the output; others (a compiler not found while
    building into ``tmp``) pass unchanged.
    """
    return not isinstance(exc, BrokenPipeError) and exc.filename in (None, tmp)


def _named(exc: OSError, path: str, why: str | None = None) -> OSError:
    """An OSError whose message names ``path`` (``cannot write 'x.csv': No space left on device``), errno kept."""
    err = OSError(f"cannot write {path!r}: {why or exc.strerror or exc}")
    err.errno = exc.errno
    return err


class AtomicFiles:
    """Several output files written as one: all appear, whole, or none changes.

    Use as a context manager: :meth:`stage` gives a temporary path for an output,
    which the caller writes whole; leaving the block without an exception commits
    every staged file (see the module docstring), an exception discards them and
    leaves every output as it was.

    ::

        with AtomicFiles() as tx:
            write_csv(tx.stage("forces.csv"))
            draw_png(tx.stage("forces.png"))

    A failure to write a staged file in :meth:`write` (an ``OSError`` about it, e.g. a
    full disc) is re-raised naming the output, not the temporary file.
    """

    def __init__(self) -> None:
        self.targets: list[_Target] = []

    def stage(self, path: str | os.PathLike) -> str:
        """A new temporary path for output ``path`` (made, empty, with the mode the file will have)."""
        target = _Target(path)
        self.targets.append(target)
        return target.make_temp()

    def write(self, path: str | os.PathLike, writer: Callable[[str], None]) -> None:
        """Stage ``path`` and call ``writer(tmp)`` to write it whole; an OSError names ``path``."""
        tmp = self.stage(path)
        try:
            writer(tmp)
        except OSError as exc:
            if not _writing(exc, tmp):
                raise
            raise _named(exc, os.fspath(path)) from None

    def commit(self) -> None:
        """Put every staged output in place: the streams first, then the renames; undo the renames on a failure."""
        for target in self.targets:
            if target.file is None:
                target.commit()
        done: list[_Target] = []
        with _signals_held():
            try:
                for target in self.targets:
                    if target.file is not None:
                        target.backup()
                        target.commit()
                        done.append(target)
            except BaseException:
                for target in reversed(done):
                    target.restore()
                raise
        for target in done:
            target.forget()

    def discard(self) -> None:
        """Remove every temporary file left (the outputs stay as they were)."""
        for target in self.targets:
            target.discard()

    def __enter__(self) -> AtomicFiles:
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        try:
            if exc_type is None:
                self.commit()
        finally:
            self.discard()


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[str]:
    """Yield a temporary path for ``path``; on success put it in place (see the module docstring).

    On an exception the temporary file is removed and ``path`` is left untouched,
    so a reader never sees a half-written file. An OSError raised while writing the
    temporary file (a full disc) is re-raised naming ``path``.
    """
    with AtomicFiles() as tx:
        tmp = tx.stage(path)
        try:
            yield tmp
        except OSError as exc:
            if not _writing(exc, tmp):
                raise
            raise _named(exc, os.fspath(path)) from None


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` whole or not at all."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8, no newline translation) to ``path``, e.g. a writer's temporary file."""
    with open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())


def atomic_write_files(items: list[tuple[str, Callable[[str], None]]]) -> None:
    """Write several files so that either all of them appear, whole, or none changes.

    ``items`` are ``(path, writer)`` pairs; each writer is called with a temporary
    path and must write the whole file there. Only after every writer succeeded are
    the outputs put in place (:class:`AtomicFiles`): the streams (standard output,
    FIFOs, devices), then the renames of the regular files, undone if one fails.
    """
    with AtomicFiles() as tx:
        for path, writer in items:
            tx.write(path, writer)
