"""The drives: motor, transmission, friction and torque-speed limits of the four actuators (numpy only).

:class:`Drives` (four :class:`Drive`), :func:`load_drives` (the TOML drives file), the motor
quantities of a motion (:func:`drive_outputs`), the sizing table (:func:`sizing`), the force box
a drive envelope admits per sample (:func:`force_box`) and the drive-derived pinv weights
(:func:`drive_weights`). The model is in :mod:`.model` and ``docs/drives.md``.
"""

from .files import EXAMPLE_DRIVES_TOML, drives_toml, example_drives, load_drives
from .model import DRIVE_KEYS, Drive, DriveOutputs, Drives, drive_outputs, drive_weights, force_box
from .sizing import DriveSizing, SizingTable, sizing

__all__ = ["DRIVE_KEYS", "Drive", "DriveOutputs", "DriveSizing", "Drives", "EXAMPLE_DRIVES_TOML",
           "SizingTable", "drive_outputs", "drives_toml", "drive_weights", "example_drives", "force_box", "load_drives",
           "sizing"]
