"""Where an output path leads: standard output, a stream (FIFO, device) or a regular file.

Regular files are written whole: a temporary file in the folder of the file the path
finally names (symbolic links resolved, so a link stays a link and its target is
replaced), then a rename. Anything else that already exists and is not a regular file
(a FIFO, ``/dev/null``, a terminal) cannot be replaced and is written to as a stream.
``-`` and ``/dev/stdout`` mean standard output (file descriptor 1).
"""

from __future__ import annotations

import os
import stat

from ..errors import InputError

__all__ = ["STDOUT_NAMES", "is_stdout", "output_kind", "final_path", "check_output_paths"]

#: Paths that mean standard output.
STDOUT_NAMES = ("-", "/dev/stdout")


def is_stdout(path: str | os.PathLike) -> bool:
    """Whether ``path`` is ``-`` or ``/dev/stdout``."""
    return os.fspath(path) in STDOUT_NAMES


def output_kind(path: str | os.PathLike) -> str:
    """``"stdout"``, ``"stream"`` (exists and is not a regular file) or ``"file"`` (regular or new)."""
    if is_stdout(path):
        return "stdout"
    try:
        st = os.stat(path)  # follows symbolic links
    except OSError:
        return "file"
    return "file" if stat.S_ISREG(st.st_mode) else "stream"


def final_path(path: str | os.PathLike) -> str:
    """The absolute path of the file ``path`` names, symbolic links resolved (dangling ones too)."""
    return os.path.realpath(os.fspath(path))


def _identity(path: str) -> tuple:
    if is_stdout(path):
        return ("stdout",)
    try:
        st = os.stat(path)
        return ("inode", st.st_dev, st.st_ino)
    except OSError:
        return ("path", final_path(path))


def check_output_paths(outputs: list[tuple[str, str | os.PathLike]]) -> None:
    """Check ``(option, path)`` outputs before any work: each writable, no file named twice.

    Raises
    ------
    InputError
        A path is empty, names a folder, its folder does not exist or cannot be written, or two
        options name the same file (through any spelling or link).
    """
    seen: dict[tuple, str] = {}
    for option, raw in outputs:
        path = os.fspath(raw)
        if path.strip() == "":
            raise InputError(f"{option}: the path is empty; give a file name (or - for standard output)")
        if not is_stdout(path) and os.path.isdir(path):
            raise InputError(f"{option}: {path!r} is a folder; give a file name")
        kind = output_kind(path)
        if kind == "file":
            target = final_path(path)
            folder = os.path.dirname(target)
            if not os.path.isdir(folder):
                raise InputError(f"{option}: cannot write {path!r}: its folder {folder!r} does not exist")
            if not os.access(folder, os.W_OK | os.X_OK):
                raise InputError(f"{option}: cannot write {path!r}: its folder {folder!r} is not writable")
            if os.path.exists(target) and not os.access(target, os.W_OK) and os.geteuid() != 0:
                raise InputError(f"{option}: cannot write {path!r}: the file is read-only")
        elif kind == "stream" and not os.access(path, os.W_OK):
            raise InputError(f"{option}: cannot write to {path!r}")
        key = _identity(path)
        if key in seen:
            raise InputError(f"{seen[key]} and {option} name the same file ({path!r}); give each its own")
        seen[key] = option
