"""The cache folder of the compiled libraries: where it is, its locks, digests and sweep.

- :func:`cache_dir`: ``RPM_CASADI_CACHE``, else ``$XDG_CACHE_HOME/rpm-casadi`` or
  ``~/.cache/rpm-casadi`` (created if missing).
- :func:`build_lock`: an exclusive ``fcntl.flock`` on ``<name>.lock`` in the folder, held
  while one library is built, so that a second process waits and reuses the result.
- :func:`write_digest` and :func:`digest_ok`: ``<library>.sha256`` next to each library
  records its SHA-256 and size; a library whose file no longer matches (truncated,
  patched) is not loaded (loading a truncated shared object can kill the process with
  SIGBUS, a patched constant would give silently wrong numbers).
- :func:`sweep`: removes what interrupted runs left (``.build-*`` folders and temporary
  files older than an hour, lock files of no live build), never a folder a live build holds.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import shutil
import time
from collections.abc import Iterator

from ..io.atomic import atomic_write_text
from ..io.cache_folder import cache_dir

__all__ = ["cache_dir", "build_lock", "try_build_lock", "lock_held", "write_digest", "digest_ok",
           "sweep", "STALE_AFTER", "BUILD_PREFIX"]

#: Age [s] after which a temporary left in the cache is taken for the litter of a dead run.
STALE_AFTER = 3600.0
#: Prefix of the temporary build folders; the library's lock name follows it, then a random tail.
BUILD_PREFIX = ".build-"


def _lock_path(folder: str, name: str) -> str:
    return os.path.join(folder, f"{name}.lock")


def _acquire(path: str, blocking: bool) -> int | None:
    """An fd holding an exclusive flock on ``path`` (created if missing), or None if held elsewhere.

    The lock file may be removed by :func:`sweep` between the open and the lock; the lock
    is then on a file no other process finds, so it is taken again on the new file.
    """
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            os.close(fd)
            return None
        except BaseException:
            os.close(fd)
            raise
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)


def _release(path: str, fd: int) -> None:
    """Remove the lock file (still holding it, so a waiter takes the lock on a new file), then release."""
    with contextlib.suppress(OSError):
        os.unlink(path)
    os.close(fd)


@contextlib.contextmanager
def build_lock(folder: str, name: str) -> Iterator[None]:
    """Hold the build lock of library ``name`` in ``folder`` (waiting for another holder)."""
    path = _lock_path(folder, name)
    fd = _acquire(path, True)
    assert fd is not None
    try:
        yield
    finally:
        _release(path, fd)


@contextlib.contextmanager
def try_build_lock(folder: str, name: str) -> Iterator[bool]:
    """Take the build lock of ``name`` if it is free: yields whether it was taken (never waits)."""
    path = _lock_path(folder, name)
    fd = _acquire(path, False)
    try:
        yield fd is not None
    finally:
        if fd is not None:
            _release(path, fd)


def lock_held(folder: str, name: str) -> bool:
    """Whether a live process holds the build lock of ``name`` now."""
    path = _lock_path(folder, name)
    if not os.path.exists(path):
        return False
    with try_build_lock(folder, name) as taken:
        return not taken


def _digest(path: str) -> tuple[str, int]:
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
            size += len(chunk)
    return h.hexdigest(), size


def write_digest(library: str, digest_of: str | None = None) -> None:
    """Write ``<library>.sha256`` (hash and size of ``digest_of``, default the library) atomically."""
    digest, size = _digest(digest_of or library)
    atomic_write_text(library + ".sha256", f"{digest} {size}\n")


def digest_ok(library: str) -> tuple[bool, str]:
    """Whether ``library`` matches its recorded digest, and why not (an empty reason if it does)."""
    try:
        with open(library + ".sha256", encoding="utf-8") as fh:
            digest, size_text = fh.read().split()
        size = int(size_text)
    except (OSError, ValueError):
        return False, "its digest file is missing or unreadable"
    try:
        actual_size = os.stat(library).st_size
        if actual_size != size:
            return False, f"its size is {actual_size} bytes, {size} were recorded"
        if _digest(library)[0] != digest:
            return False, "its SHA-256 differs from the one recorded"
    except OSError as exc:
        return False, f"it cannot be read ({exc.strerror or exc})"
    return True, ""


def sweep(folder: str, now: float | None = None) -> list[str]:
    """Remove stale temporaries of dead runs from ``folder``; returns the names removed.

    A ``.build-<lock name>-*`` folder or a ``.*.tmp*`` file older than :data:`STALE_AFTER`
    goes unless its library's build lock is held; an unheld ``*.lock`` file and a build failure
    record (``*.failed``) older than that go too. Errors (a file removed meanwhile, no permission) are ignored.
    """
    now = time.time() if now is None else now
    removed: list[str] = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for e in entries:
        try:
            if now - e.stat(follow_symlinks=False).st_mtime > STALE_AFTER and _remove_stale(folder, e):
                removed.append(e.name)
        except OSError:
            continue
    return removed


def _remove_stale(folder: str, e: os.DirEntry) -> bool:
    """Remove one old entry if it is a temporary of no live build; whether it was removed."""
    if e.name.startswith(BUILD_PREFIX) and e.is_dir(follow_symlinks=False):
        with try_build_lock(folder, e.name[len(BUILD_PREFIX):].rsplit("-", 1)[0]) as free:
            if free:
                shutil.rmtree(e.path)
            return free
    if not e.is_file(follow_symlinks=False):
        return False
    if (e.name.startswith(".") and ".tmp" in e.name) or e.name.endswith(".failed"):
        os.unlink(e.path)
        return True
    if e.name.endswith(".lock"):
        with try_build_lock(folder, e.name[:-len(".lock")]) as free:
            if free:
                os.unlink(e.path)
            return free
    return False
