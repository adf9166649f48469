"""The matplotlib set-up shared by the figures: Agg canvas, file format, whole-file output.

The figures are :class:`matplotlib.figure.Figure` objects on an Agg canvas of their own
(:func:`new_figure`), not pyplot figures: pyplot's import, backend selection and figure
registry cost start-up time and nothing here displays a window. :func:`pyplot` remains for
the drawings that need it (the animations). :data:`FIGURE_FORMATS` lists the formats that
matplotlib writes, so that an output path is checked before matplotlib is imported.
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable
from types import ModuleType
from typing import TYPE_CHECKING, Any, BinaryIO

from ..errors import InputError
from ..io.atomic import atomic_path

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["FIGURE_FORMATS", "checked_figure_format", "figure_bytes", "figure_format", "new_figure", "pyplot",
           "save_figure", "write_figure"]

#: The file formats matplotlib writes (``FigureCanvasBase.get_supported_filetypes()`` of the matplotlib
#: installed; spelled out so that checking ``--plot`` imports no matplotlib; tests/test_cli_startup.py
#: checks the two agree).
FIGURE_FORMATS = ("avif", "eps", "gif", "jpeg", "jpg", "pdf", "pgf", "png", "ps", "raw", "rgba", "svg", "svgz",
                  "tif", "tiff", "webp")

#: zlib level of the PNG files: 1 writes a figure of lines several times faster than the default 6,
#: for a file a little larger.
PNG_COMPRESS_LEVEL = 1


def pyplot() -> ModuleType:
    """``matplotlib.pyplot`` on the non-interactive Agg backend (unless one was chosen already)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def new_figure(**kwargs: Any) -> Figure:
    """A :class:`~matplotlib.figure.Figure` (``kwargs``: its arguments, e.g. ``figsize``) on an Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def figure_format(path: str | os.PathLike) -> str:
    """The matplotlib format named by a file's extension (default png)."""
    return os.path.splitext(os.fspath(path))[1].lstrip(".").lower() or "png"


def checked_figure_format(path: str | os.PathLike, option: str = "--plot") -> str:
    """:func:`figure_format`, raising :class:`InputError` if matplotlib cannot write that format."""
    fmt = figure_format(path)
    if fmt not in FIGURE_FORMATS:
        raise InputError(f"{option}: cannot write figures of format {fmt!r} ({os.fspath(path)!r}); "
                         f"use one of {', '.join(sorted(FIGURE_FORMATS))}")
    return fmt


def figure_bytes(fig: Figure, fmt: str = "png", dpi: int = 120) -> bytes:
    """The file of ``fig`` in format ``fmt``, in memory (see :func:`save_figure`)."""
    buf = io.BytesIO()
    save_figure(fig, buf, fmt, dpi)
    return buf.getvalue()


def save_figure(fig: Figure, path: str | BinaryIO, fmt: str = "png", dpi: int = 120) -> None:
    """Save ``fig`` straight into ``path`` (or a binary file) in format ``fmt`` and close it (not atomic).

    A PNG is compressed at :data:`PNG_COMPRESS_LEVEL`. A pyplot figure is closed (taken out of
    pyplot's registry); one of :func:`new_figure` needs no closing.
    """
    extra: dict[str, Any] = {"pil_kwargs": {"compress_level": PNG_COMPRESS_LEVEL}} if fmt == "png" else {}
    try:
        fig.savefig(path, format=fmt, dpi=dpi, **extra)
    finally:
        if getattr(fig.canvas, "manager", None) is not None:
            pyplot().close(fig)


def write_figure(render: Callable[[str, str], None], path: str | os.PathLike) -> None:
    """Call ``render(tmp_path, fmt)`` on a temporary file, then rename it onto ``path``."""
    with atomic_path(path) as tmp:
        render(tmp, figure_format(path))
