"""``animate``: a motion as a GIF or MP4, the mechanism moving in 3-D over a time line of its forces.

Each frame shows the mechanism at the frame's time (one or two views), the time, the phase
and the mode (and when the pose is the switch configuration) in the title, and below it the
time line: f1-f3 [N] (f4 [N m] on the right axis) against time, the switches marked and a
cursor at the frame's time. A file without forces shows the base coordinates instead. The
figure is made once and its artists are moved frame by frame; each frame goes straight to
the writer (:mod:`.writers`), so memory does not grow with the length. The file is written
whole (a temporary file, then a rename).
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..description.modes import get_mode
from ..description.parameters import DEFAULT_PARAMETERS, Parameters
from ..errors import InputError
from ..io.atomic import atomic_path
from ..logs import progress_bar
from ..mechanism.mechanism import Mechanism
from ..plotting.backend import pyplot
from .drawing import LIMB_COLOURS, ForceScale, MechanismDrawing, drawing_bounds, set_view, view_names
from .points import MOVING_POINTS, points_q4
from .pose import pose_title
from .record import MotionRecord, motion_record
from .writers import check_video_format, frame_writer

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["animate", "frame_times", "MAX_FRAMES"]

LOGGER = logging.getLogger(__name__)

#: The most frames one animation may have (a lower --fps or a higher --speed makes fewer).
MAX_FRAMES = 20_000
_SWITCH_TOL = 1e-6   # |theta|, |phi| [rad] and |x| [m] below this: the switch configuration


def frame_times(record: MotionRecord, fps: float, speed: float) -> NDArray[np.float64]:
    """The motion times [s] of the frames: every ``speed / fps`` seconds from the start, the end included."""
    if not (math.isfinite(fps) and fps > 0):
        raise InputError(f"fps must be a positive number, got {fps}")
    if not (math.isfinite(speed) and speed > 0):
        raise InputError(f"speed must be a positive number, got {speed}")
    step = speed / fps
    n = int(math.floor(record.duration / step + 1e-9)) + 1
    if n > MAX_FRAMES:
        raise InputError(f"the animation would have {n} frames (more than {MAX_FRAMES}): lower fps or raise speed")
    times = record.t0 + step * np.arange(n)
    return np.minimum(times, record.t[-1])


def _check_poses(record: MotionRecord, params: Parameters) -> None:
    """Every sample within reach and the limits (a WorkspaceError names the limb and the sample)."""
    Mechanism("4DOF", params).check_reach(record.q4)


class _TimeLine:
    """The time line under the mechanism: the forces (or coordinates) against time, switches, a cursor."""

    def __init__(self, ax: Axes, record: MotionRecord) -> None:
        t = record.t
        if record.F is not None:
            for i in range(3):
                ax.plot(t, record.F[:, i], color=LIMB_COLOURS[i], lw=1.3, label=f"$f_{i + 1}$ [N]")
            ax.set_ylabel("f1-f3 [N]", fontsize=8)
            right = ax.twinx()
            right.plot(t, record.F[:, 3], color="k", lw=1.1, ls="--", label="$f_4$ [N m] (right)")
            right.set_ylabel("f4 [N m]", fontsize=8)
        else:
            for j, name in ((0, "θ"), (1, "φ")):
                ax.plot(t, np.degrees(record.q4[:, j]), lw=1.3, label=f"{name} [deg]")
            ax.set_ylabel("θ, φ [deg]", fontsize=8)
            right = ax.twinx()
            for j, name in ((2, "x"), (3, "z")):
                right.plot(t, 1e3 * record.q4[:, j], lw=1.1, ls="--", label=f"{name} [mm] (right)")
            right.set_ylabel("x, z [mm]", fontsize=8)
        modes = record.phase_modes()
        for k, ts in enumerate(record.phase_starts(), start=1):
            ax.axvline(ts, color="0.3", ls=":", lw=1.0)
            label = f"switch {modes[k - 1]} → {modes[k]}" if modes[k] != modes[k - 1] else f"phase {k + 1}"
            ax.annotate(label, (ts, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -10),
                        textcoords="offset points", fontsize=7)
        ax.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1.0)
        ax.set_xlabel("time t [s]", fontsize=8)
        ax.grid(True, alpha=0.3)
        for a in (ax, right):
            a.tick_params(labelsize=7)
        lines = [ln for ln in ax.get_lines() + right.get_lines() if not str(ln.get_label()).startswith("_")]
        ax.legend(lines, [str(ln.get_label()) for ln in lines], fontsize=7, loc="upper left",
                  bbox_to_anchor=(1.07, 1.0), borderaxespad=0.0)
        self.cursor = ax.axvline(t[0], color="k", lw=1.6)

    def update(self, t: float) -> None:
        self.cursor.set_xdata([t, t])


def _title(record: MotionRecord, t: float, q4: NDArray[np.float64], phase: int) -> str:
    mode = record.phase_modes()[phase]
    m = get_mode(mode)
    if m.name == "4DOF":
        q = q4
    else:
        index = {"theta": 0, "phi": 1, "x": 2, "z": 3}
        q = np.array([q4[index[c]] for c in m.coordinates])
    switch = bool(np.all(np.abs(q4[:3]) < _SWITCH_TOL))
    where = " · switch configuration" if switch else ""
    return f"t = {t:.3f} s · phase {phase + 1} of {record.n_phases}\n{pose_title(m, q)}{where}"


def _figure(n_views: int, size: tuple[float, float] | None, dpi: int) -> tuple[Figure, list[Any], Axes]:
    plt = pyplot()
    fig = plt.figure(figsize=size or ((7.5, 7.0) if n_views == 1 else (12.0, 7.0)), dpi=dpi, layout="constrained")
    grid = fig.add_gridspec(2, n_views, height_ratios=(3.2, 1.0))
    views = [fig.add_subplot(grid[0, k], projection="3d") for k in range(n_views)]
    line = fig.add_subplot(grid[1, :])
    return fig, views, line


def animate(motion: Any, path: str | os.PathLike, *, params: Parameters | None = None, fps: float = 20.0,
            speed: float = 1.0, forces: bool = False, views: int | str | Sequence[str] = 1, dpi: int = 80,
            size: tuple[float, float] | None = None, progress: bool = False) -> int:
    """Write an animation of ``motion`` to ``path`` (``.gif`` or ``.mp4``); returns the number of frames.

    Parameters
    ----------
    motion : path, MotionRecord or ForceSolution(s)
        A motion CSV as the toolkit writes it (``solve``, ``optimize``, ...; see
        :func:`~rpm_casadi.visualization.read_motion_record`), or the solutions of
        :func:`~rpm_casadi.solve_trajectories` (one per phase).
    path : str or PathLike
        ``.gif`` (Pillow) or ``.mp4`` (the ``video`` extra, imageio-ffmpeg); written whole.
    params : Parameters, optional
        The mechanism the motion is for (default the paper's).
    fps : float
        Frames per second of the video.
    speed : float
        Motion seconds per video second (2: twice as fast as real time).
    forces : bool
        Draw the forces as arrows on the mechanism (the time line shows them anyway).
    views : 1, 2, a view name or names
        The 3-D views (``iso``, ``front``, ``side``, ``top``); 1 is iso, 2 iso and front.
    dpi : int
        Resolution: pixels per inch of the figure (``size`` in inches, default 7.5 x 7 for one view).
    progress : bool
        Draw a progress bar (on a terminal) while frames render.

    Frames are every ``speed / fps`` seconds of the motion from its start, its end included:
    ``floor(duration fps / speed) + 1`` of them. Raises :class:`~rpm_casadi.errors.InputError`
    for a bad file or option, :class:`~rpm_casadi.errors.WorkspaceError` for a pose out of reach.
    """
    fmt = check_video_format(path, "path")
    if not (isinstance(dpi, int) and 10 <= dpi <= 600):
        raise InputError(f"dpi must be an integer in [10, 600], got {dpi!r}")
    p = DEFAULT_PARAMETERS if params is None else params
    record = motion_record(motion)
    names = view_names(views)
    if len(names) > 2:
        raise InputError(f"an animation shows one or two views, got {len(names)}")
    times = frame_times(record, fps, speed)
    _check_poses(record, p)
    q4, F, phase = record.at(times)
    if forces and F is None:
        raise InputError("forces: the motion has no forces (columns f1..f4) to draw")
    moving = points_q4(p, q4)                                    # (K, 13, 3)
    bounds = drawing_bounds(p, moving)
    scale = ForceScale.of(record.F, p) if record.F is not None else None
    plt = pyplot()
    fig, axes, line_ax = _figure(len(names), size, dpi)
    try:
        drawings = []
        for name, ax in zip(names, axes, strict=True):
            drawings.append(MechanismDrawing(ax, p, bounds, forces=forces))
            set_view(ax, name)
        timeline = _TimeLine(line_ax, record)
        title = fig.suptitle(" \n ", fontsize=10)
        animated = [timeline.cursor, title] + [a for d in drawings for a in d.moving]
        for artist in animated:
            artist.set_animated(True)
        fig.canvas.draw()                       # the still background, laid out once
        fig.set_layout_engine("none")
        background = fig.canvas.copy_from_bbox(fig.bbox)  # type: ignore[attr-defined]
        LOGGER.info("animating %d frames (%.3g s of motion at %g fps, speed %g) into %s", len(times),
                    record.duration, fps, speed, os.fspath(path))
        with atomic_path(path) as tmp, progress_bar(len(times), desc="frames", progress=progress,
                                                    unit="frame") as bar:
            writer = frame_writer(tmp, fmt, fps)
            try:
                for k, t in enumerate(times):
                    pts = {n: moving[k, j] for j, n in enumerate(MOVING_POINTS)}
                    for d in drawings:
                        d.update(pts, None if F is None or not forces else F[k], scale)
                    timeline.update(float(t))
                    title.set_text(_title(record, float(t), q4[k], int(phase[k])))
                    fig.canvas.restore_region(background)  # type: ignore[attr-defined]
                    for d in drawings:
                        d.draw_moving()
                    line_ax.draw_artist(timeline.cursor)
                    fig.draw_artist(title)
                    writer.write(np.asarray(fig.canvas.buffer_rgba()))   # type: ignore[attr-defined]
                    bar.update(1)
            finally:
                writer.close()
    finally:
        plt.close(fig)
    return len(times)
