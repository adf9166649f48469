"""Frame writers that stream: each frame goes to the file as it comes, none is kept.

- GIF through Pillow: every frame is quantised to the palette of the first frame (the
  drawing's colours do not change between frames) and appended to the file with Pillow's GIF
  encoder (``getheader``/``getdata``), so memory stays one frame whatever the length.
  (matplotlib's PillowWriter keeps every frame until the end.) GIF delays are whole
  hundredths of a second; they are rounded so that the total stays on the frame rate.
- MP4 (H.264) through imageio-ffmpeg, whose wheel ships the encoder (the ``video`` extra).
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Generator
from typing import IO, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError

__all__ = ["FrameWriter", "GifWriter", "Mp4Writer", "FORMATS", "check_video_format", "frame_writer", "has_mp4"]

#: Extensions :func:`frame_writer` writes.
FORMATS = ("gif", "mp4")


class FrameWriter(Protocol):
    def write(self, frame: NDArray[np.uint8]) -> None: ...
    def close(self) -> None: ...


def has_mp4() -> bool:
    """Whether MP4 can be written (imageio-ffmpeg is installed: ``pip install "rpm-casadi[video]"``)."""
    return importlib.util.find_spec("imageio_ffmpeg") is not None


def check_video_format(path: str | os.PathLike, option: str = "--out") -> str:
    """The format of ``path`` (``gif`` or ``mp4``), or :class:`InputError` naming what is wrong."""
    ext = os.path.splitext(os.fspath(path))[1].lstrip(".").lower()
    if ext not in FORMATS:
        raise InputError(f"{option} {os.fspath(path)!r}: an animation is a .gif or .mp4 file")
    if ext == "mp4" and not has_mp4():
        raise InputError(f"{option} {os.fspath(path)!r}: MP4 needs imageio-ffmpeg: pip install \"rpm-casadi[video]\" "
                         "(or write a .gif)")
    return ext


class GifWriter:
    """A looping GIF at ``fps`` frames per second, written frame by frame to ``path``."""

    def __init__(self, path: str, fps: float) -> None:
        self.path, self.fps = path, fps
        self._fh: IO[bytes] | None = None
        self._palette: Any = None
        self._clock = 0.0      # seconds of frames written so far
        self._centis = 0       # hundredths of a second given to them
        self.frames = 0

    def _delay(self) -> int:
        self._clock += 1.0 / self.fps
        d = max(2, round(self._clock * 100) - self._centis)   # browsers slow delays below 2 down
        self._centis += d
        return d

    def write(self, frame: NDArray[np.uint8]) -> None:
        from PIL import GifImagePlugin, Image

        img = Image.fromarray(np.ascontiguousarray(frame[..., :3]), "RGB")
        if self._palette is None:
            self._palette = img.quantize(colors=256, method=Image.Quantize.MEDIANCUT)
            quant = self._palette
            self._fh = open(self.path, "wb")  # noqa: SIM115 (closed in close())
            header, _ = GifImagePlugin.getheader(quant, info={"loop": 0})
            for chunk in header:
                self._fh.write(chunk)
        else:
            quant = img.quantize(palette=self._palette, dither=Image.Dither.NONE)
        assert self._fh is not None
        for chunk in GifImagePlugin.getdata(quant, duration=self._delay() * 10):
            self._fh.write(chunk)
        self._fh.flush()     # the frame is in the file now; nothing waits for the end
        self.frames += 1

    def close(self) -> None:
        if self._fh is not None:
            self._fh.write(b";")
            self._fh.close()
            self._fh = None


class Mp4Writer:
    """An H.264 MP4 at ``fps`` through imageio-ffmpeg; frames are cropped to even sizes (yuv420p)."""

    def __init__(self, path: str, fps: float) -> None:
        self.path, self.fps = path, fps
        self._gen: Generator[None, Any, None] | None = None
        self.frames = 0

    def write(self, frame: NDArray[np.uint8]) -> None:
        h, w = frame.shape[0] // 2 * 2, frame.shape[1] // 2 * 2
        if self._gen is None:
            import imageio_ffmpeg

            self._gen = imageio_ffmpeg.write_frames(self.path, (w, h), fps=self.fps, macro_block_size=2,
                                                    quality=7, ffmpeg_log_level="error")
            self._gen.send(None)
        self._gen.send(np.ascontiguousarray(frame[:h, :w, :3]).tobytes())
        self.frames += 1

    def close(self) -> None:
        if self._gen is not None:
            self._gen.close()
            self._gen = None


def frame_writer(path: str, fmt: str, fps: float) -> GifWriter | Mp4Writer:
    """The writer of format ``fmt`` (``gif`` or ``mp4``) into ``path``."""
    return Mp4Writer(path, fps) if fmt == "mp4" else GifWriter(path, fps)
