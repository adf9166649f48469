"""Reading an input file whole, within a size cap: a regular file, or standard input (``-``).

A parameter file or a motion CSV is read into memory before it is parsed. Reading an
endless device (``/dev/zero``) would never end and a FIFO with no writer would block
forever, so an input must be a regular file (symbolic links followed) or ``-`` (or
``/dev/stdin``) for standard input, and at most ``limit`` bytes long. The file is opened without
blocking (``O_NONBLOCK``) and checked on the open descriptor, so a FIFO is refused
without waiting for a writer. Text is decoded as UTF-8; a leading byte-order mark
(what spreadsheets write) is dropped.
"""

from __future__ import annotations

import os
import stat
import sys

from ..errors import InputError

__all__ = ["PARAMETER_FILE_LIMIT", "MOTION_FILE_LIMIT", "STDIN_NAMES", "read_input_bytes", "read_input_text"]

#: Largest parameter file read [bytes] (a printed parameter file is about 4 kB).
PARAMETER_FILE_LIMIT = 256 * 1024
#: Largest motion CSV read [bytes] (about a million rows of a force CSV's size; parsing
#: takes several times the file's size in memory).
MOTION_FILE_LIMIT = 64 * 1024 * 1024
#: The names that mean standard input (``/dev/stdin`` is often a pipe, which is no regular file).
STDIN_NAMES = ("-", "/dev/stdin")


def _size(n: int) -> str:
    return f"{n / 1024**2:g} MiB" if n >= 1024**2 else f"{n / 1024:g} KiB"


_stdin_read: list[tuple[object, bytes]] = []


def _stdin_bytes(limit: int) -> bytes:
    """Standard input, read once: a command that reads its input twice (to find the mode, then
    the data) gets the same bytes again."""
    stream = sys.stdin
    if _stdin_read and _stdin_read[0][0] is stream:
        data = _stdin_read[0][1]
        if len(data) <= limit:
            return data
    data = stream.buffer.read(limit + 1)
    _stdin_read[:] = [(stream, data)]
    return data


def read_input_bytes(path: str | os.PathLike, *, limit: int, what: str = "input file") -> bytes:
    """The bytes of ``path`` (``-``: standard input), at most ``limit`` of them.

    Parameters
    ----------
    path : file name, or ``-`` for standard input
    limit : int
        Largest accepted size [bytes].
    what : str
        What the file is, for the messages (e.g. ``"--params"``).

    Raises
    ------
    InputError
        An empty name, a file that does not exist or cannot be read, one that is not a
        regular file (a folder, a FIFO, a device), or one larger than ``limit``.
    """
    name = os.fspath(path)
    if name == "":
        raise InputError(f"{what}: the file name is empty")
    if name in STDIN_NAMES:
        data = _stdin_bytes(limit)
        where = "standard input"
    else:
        where = repr(name)
        try:
            fd = os.open(name, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        except OSError as exc:
            raise InputError(f"{what}: cannot read {where}: {exc.strerror or exc}") from None
        try:
            mode = os.fstat(fd).st_mode
            if not stat.S_ISREG(mode):
                kind = ("a folder" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
                        else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "not a regular file")
                raise InputError(f"{what}: cannot read {where}: it is {kind}; give a regular file "
                                 f"(or - for standard input)")
            if hasattr(os, "set_blocking"):
                os.set_blocking(fd, True)
            with os.fdopen(fd, "rb", closefd=False) as fh:
                data = fh.read(limit + 1)
        except OSError as exc:
            raise InputError(f"{what}: cannot read {where}: {exc.strerror or exc}") from None
        finally:
            os.close(fd)
    if len(data) > limit:
        raise InputError(f"{what}: {where} is larger than {_size(limit)}, the most this input may be")
    return data


def read_input_text(path: str | os.PathLike, *, limit: int, what: str = "input file") -> str:
    """The text of ``path`` as :func:`read_input_bytes` reads it, decoded as UTF-8 (a leading BOM dropped).

    Raises
    ------
    InputError
        As :func:`read_input_bytes`, and for bytes that are not UTF-8 (naming the first
        bad byte and its offset).
    """
    data = read_input_bytes(path, limit=limit, what=what)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"{what}: {os.fspath(path)!r} is not UTF-8 text: invalid byte "
                         f"0x{exc.object[exc.start]:02x} at byte {exc.start} (0-based); save the file as UTF-8"
                         ) from None
