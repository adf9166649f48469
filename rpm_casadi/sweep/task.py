"""The task every design of a sweep is evaluated on: straight segments between poses, per mode.

- ``paper``: the paper's scenario, the 1R2T segment of Eq. (37) then the 2R1T segment of Eq. (38).
- ``MODE:POSE:POSE[:POSE...]``, e.g. ``1R2T:theta=0,x=0,z=0.23:theta=0.1,x=0.01,z=0.25``:
  segments from each pose to the next in one mode (poses as ``solve --start`` takes them;
  units like ``230mm``, ``5deg`` are read if a ``pose`` reader is given, as the command line does).
- A file holding such lines (one task line a line, ``#`` starts a comment), all segments in order.

For the forces each segment is a quintic rest-to-rest motion of ``duration`` seconds
(the paper's law), sampled at ``rate``; for the time-optimal duration it is the
straight path (:class:`~rpm_casadi.trajectories.SegmentPath`) between the same poses.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..description.modes import OPERATION_MODES, Mode, get_mode
from ..errors import InputError
from ..io.inputs import MOTION_FILE_LIMIT, read_input_text
from ..io.motion_csv import read_motion_csv
from ..trajectories.laws import QuinticLaw
from ..trajectories.motion import Motion
from ..trajectories.paper import PAPER_DURATION, PAPER_POSES
from ..trajectories.paths import SegmentPath, SplinePath
from ..trajectories.quintic import QuinticMotion
from ..trajectories.trajectory import Trajectory

__all__ = ["Segment", "Task", "parse_task"]

PoseReader = Callable[[str, Mode], tuple]


@dataclass(frozen=True)
class Segment:
    """A straight segment of one mode: start and end poses (n,) [rad, m]; with ``waypoints``
    (a waypoint file) the C2 spline through them instead (``start``, ``end`` its first and last)."""

    mode: str
    start: tuple
    end: tuple
    waypoints: tuple | None = None

    def path(self) -> SegmentPath | SplinePath:
        """The segment (or spline) as a path q(s), s in [0, 1]."""
        if self.waypoints is None:
            return SegmentPath(self.start, self.end, mode=self.mode)
        return SplinePath(np.array(self.waypoints), mode=self.mode)


@dataclass(frozen=True)
class Task:
    """Segments run one after the other, each a rest-to-rest motion of ``duration`` [s]."""

    name: str
    segments: tuple[Segment, ...]
    duration: float = PAPER_DURATION

    def trajectories(self, rate: float) -> list[Trajectory]:
        """Each segment as a quintic motion sampled at ``rate`` [Hz], one after the other in time."""
        out = []
        for k, s in enumerate(self.segments):
            t0 = k * self.duration
            if s.waypoints is None:
                out.append(QuinticMotion(get_mode(s.mode), s.start, s.end, duration=self.duration, t0=t0).sample(rate))
            else:
                out.append(Motion(s.path(), QuinticLaw(self.duration), t0=t0, mode=s.mode).sample(rate))
        return out

    def paths(self) -> list[SegmentPath | SplinePath]:
        """Each segment as a path q(s), s in [0, 1]."""
        return [s.path() for s in self.segments]


def _pose_numbers(text: str, mode: Mode) -> tuple:
    values: dict[str, float] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        key, _, val = part.partition("=")
        key = key.strip().lower()
        if key not in mode.coordinates or not val:
            raise InputError(f"task pose {text!r}: expected {','.join(c + '=...' for c in mode.coordinates)}")
        try:
            values[key] = float(val)
        except ValueError:
            raise InputError(f"task pose {text!r}: {val!r} is not a number (SI units: rad, m)") from None
    if set(values) != set(mode.coordinates):
        raise InputError(f"task pose {text!r}: give every coordinate of {mode.name} once: "
                         f"{','.join(c + '=...' for c in mode.coordinates)}")
    return tuple(values[c] for c in mode.coordinates)


def _line_segments(line: str, pose: PoseReader) -> list[Segment]:
    parts = [p.strip() for p in line.split(":")]
    if len(parts) < 3:
        raise InputError(f"task {line!r}: expected MODE:POSE:POSE (e.g. 1R2T:theta=0,x=0,z=0.23:"
                         "theta=0.1,x=0.01,z=0.25), 'paper' or a file of such lines")
    if parts[0].upper() not in OPERATION_MODES:
        raise InputError(f"task {line!r}: the mode must be one of {', '.join(OPERATION_MODES)}, got {parts[0]!r}")
    mode = get_mode(parts[0])
    poses = [pose(p, mode) for p in parts[1:]]
    segs = []
    for a, b in zip(poses[:-1], poses[1:], strict=True):
        if np.allclose(a, b, rtol=0, atol=0):
            raise InputError(f"task {line!r}: two consecutive poses are equal")
        segs.append(Segment(mode.name, tuple(map(float, a)), tuple(map(float, b))))
    return segs


def parse_task(spec: str | Task = "paper", *, duration: float = PAPER_DURATION,
               pose: PoseReader | None = None) -> Task:
    """The task named by ``spec``: ``paper``, ``MODE:POSE:POSE...``, a file of such lines, or a
    waypoint CSV (``*.csv``, the format of ``solve --path``: a header naming the mode's
    coordinates, SI) whose C2 spline is the task's one motion."""
    if isinstance(spec, Task):
        return spec
    if not (np.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be a positive number of seconds, got {duration}")
    read = pose or _pose_numbers
    text = str(spec).strip()
    if text.lower() == "paper":
        segs = tuple(Segment(m, *PAPER_POSES[m]) for m in ("1R2T", "2R1T"))
        return Task("paper", segs, float(duration))
    if os.path.isfile(text) and text.lower().endswith(".csv"):
        return Task(text, (_waypoint_segment(text),), float(duration))
    if os.path.isfile(text):
        lines = [ln.split("#", 1)[0].strip()
                 for ln in read_input_text(text, limit=MOTION_FILE_LIMIT, what="--task").splitlines()]
        segs_list = [s for ln in lines if ln for s in _line_segments(ln, read)]
        if not segs_list:
            raise InputError(f"task file {text!r} holds no segment (lines MODE:POSE:POSE)")
        return Task(text, tuple(segs_list), float(duration))
    return Task(text, tuple(_line_segments(text, read)), float(duration))


def _waypoint_segment(file: str) -> Segment:
    """The spline task of a waypoint CSV (header ``theta,x,z`` or ``theta,phi,z``, SI)."""
    table = read_motion_csv(file, {m: get_mode(m).coordinates for m in OPERATION_MODES}, option="--task")
    q = np.asarray(table.q, dtype=float)
    SplinePath(q, mode=table.mode)  # rejects too few or repeated waypoints with an InputError
    return Segment(table.mode, tuple(map(float, q[0])), tuple(map(float, q[-1])),
                   waypoints=tuple(tuple(map(float, row)) for row in q))
