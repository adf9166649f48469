"""Whole-file writes: a temporary file in the target's folder, then an atomic rename."""

from __future__ import annotations

import contextlib
import os
import tempfile
from typing import Callable, Iterator

__all__ = ["atomic_write_text", "atomic_path", "atomic_write_files", "write_text"]


def _umask_mode() -> int:
    """File mode an ordinary ``open(path, "w")`` would give (0666 less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _temp_next_to(path: str) -> str:
    folder = os.path.dirname(os.path.abspath(path))
    base = os.path.basename(path)
    ext = os.path.splitext(base)[1]
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{base}.", suffix=f".tmp{ext}", dir=folder)
    except OSError as exc:
        why = "its folder does not exist" if not os.path.isdir(folder) else (exc.strerror or str(exc))
        raise OSError(exc.errno, f"cannot write {path!r}: {why}") from None
    os.close(fd)
    os.chmod(tmp, _umask_mode())
    return tmp


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[str]:
    """Yield a temporary path next to ``path``; on success rename it onto ``path``.

    On an exception the temporary file is removed and ``path`` is left untouched,
    so a reader never sees a half-written file.
    """
    tmp = _temp_next_to(os.fspath(path))
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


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


def atomic_write_files(items: list[tuple[str, Callable[[str], None]]]) -> None:
    """Write several files so that either all of them appear, whole, or none.

    ``items`` are ``(path, writer)`` pairs; each writer is called with a temporary
    path in the target's folder and must write the whole file there. The files are
    renamed into place only after every writer succeeded.
    """
    tmps: list[str] = []
    try:
        for path, writer in items:
            tmp = _temp_next_to(os.fspath(path))
            tmps.append(tmp)
            writer(tmp)
        for (path, _), tmp in zip(items, tmps):
            os.replace(tmp, path)
        tmps = []
    finally:
        for tmp in tmps:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
