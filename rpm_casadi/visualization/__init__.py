"""3-D pictures and animations of the mechanism (matplotlib's 3-D axes; GIF by Pillow, MP4 by imageio-ffmpeg).

- :func:`pose_points`: every drawn point of a pose, from the model's kinematics;
- :func:`plot_pose` / :func:`write_pose`: the mechanism at a pose in one to four views, forces optional;
- :func:`animate`: a motion (a force CSV, or solutions) as a GIF or MP4 over a time line of its forces.
"""

from .animation import MAX_FRAMES, animate, frame_times
from .drawing import VIEWS, ForceScale, MechanismDrawing, view_names
from .points import FIXED_POINTS, MOVING_POINTS, POINT_NAMES, fixed_points, points_q4, pose_points
from .pose import plot_pose, pose_title, write_pose
from .record import MotionRecord, motion_record, read_motion_record
from .writers import FORMATS, check_video_format, has_mp4

__all__ = [
    "FIXED_POINTS", "FORMATS", "MAX_FRAMES", "MOVING_POINTS", "POINT_NAMES", "VIEWS", "ForceScale",
    "MechanismDrawing", "MotionRecord", "animate", "check_video_format", "fixed_points", "frame_times", "has_mp4",
    "motion_record", "plot_pose", "points_q4", "pose_points", "pose_title", "read_motion_record", "view_names",
    "write_pose",
]
