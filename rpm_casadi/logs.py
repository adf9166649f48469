"""The package's logger and its progress bars (bottom layer: no other part of the package is imported).

Library code never prints: messages go to ``logging.getLogger("rpm_casadi")`` (child loggers
``rpm_casadi.<module>`` through ``logging.getLogger(__name__)``), which has a ``NullHandler`` so an
embedding program decides what is shown. The CLI installs a stderr handler (``-v``, ``-q``).

Long runs show a tqdm progress bar when their caller asks (``progress=True`` in the Python API; the
CLI always asks) and standard error is a terminal: nothing reaches pipes, files or CI logs.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from typing import Any, Protocol, TypeVar

__all__ = ["LOGGER", "Progress", "progress_bar", "progress_iter", "shows_progress"]

#: The package's root logger.
LOGGER = logging.getLogger("rpm_casadi")
LOGGER.addHandler(logging.NullHandler())

T = TypeVar("T")


class Progress(Protocol):
    """What a progress bar offers: ``update(n)`` advances it by n steps; ``set_postfix_str`` adds a note."""

    def update(self, n: float = 1) -> Any: ...

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> Any: ...


class _NoBar:
    def update(self, n: float = 1) -> None:
        return None

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        return None


def shows_progress(progress: bool) -> bool:
    """Whether a bar asked for with ``progress`` is drawn: asked for, and standard error is a terminal."""
    if not progress:
        return False
    stream = sys.stderr
    try:
        return bool(stream is not None and stream.isatty())
    except (AttributeError, ValueError):  # closed or replaced stream
        return False


@contextmanager
def progress_bar(total: float | None, *, desc: str, progress: bool = False, unit: str = "it") -> Iterator[Progress]:
    """A progress bar of ``total`` steps (None: unknown), drawn only when :func:`shows_progress`.

    Use as ``with progress_bar(n, desc="dme", progress=progress) as bar: ... bar.update()``.
    """
    if not shows_progress(progress):
        yield _NoBar()
        return
    from tqdm.auto import tqdm

    bar = tqdm(total=total, desc=desc, unit=unit, leave=False, file=sys.stderr, dynamic_ncols=True)
    try:
        yield bar
    finally:
        bar.close()


def progress_iter(items: Iterable[T], *, desc: str, progress: bool = False, total: int | None = None,
                  unit: str = "it") -> Iterator[T]:
    """Iterate ``items``, advancing a progress bar (see :func:`progress_bar`) by one per item."""
    if total is None:
        try:
            total = len(items)  # type: ignore[arg-type]
        except TypeError:
            total = None
    with progress_bar(total, desc=desc, progress=progress, unit=unit) as bar:
        for item in items:
            yield item
            bar.update(1)
