"""The drives file (TOML, one table per actuator) and its commented example.

::

    [drive.1]                # slider 1
    lead = 0.01              # m/rev ...
    gear = 1.0
    efficiency = 0.9
    ...

Keys, units and meaning: :data:`~rpm_casadi.drives.model.DRIVE_KEYS`. Read through
:func:`rpm_casadi.io.inputs.read_input_text` like the parameter files (a regular file or ``-``
for standard input, at most :data:`~rpm_casadi.io.inputs.PARAMETER_FILE_LIMIT` bytes of UTF-8).
"""

from __future__ import annotations

import os
import sys

from ..errors import InputError, ParameterError
from ..io.inputs import PARAMETER_FILE_LIMIT, read_input_text
from .model import DRIVE_KEYS, Drives

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["EXAMPLE_DRIVES_TOML", "drives_toml", "example_drives", "load_drives"]

_SLIDER = """\
[drive.{i}]                  # slider {i}: 200 W servo on a 10 mm lead ball screw (EXAMPLE values)
lead = 0.01                  # m/rev, screw lead (with gear instead of ratio: r = 2 pi gear / lead)
gear = 1.0                   # -, motor turns per screw turn (direct coupling)
efficiency = 0.9             # -, ball screw efficiency, in (0, 1]
rotor_inertia = 2.0e-5       # kg m^2, rotor + coupling + screw, motor side
viscous = 1.0e-5             # N m s/rad, viscous friction, motor side
coulomb = 0.01               # N m, Coulomb friction, motor side
peak_torque = 1.91           # N m, peak torque up to corner_speed
rated_torque = 0.64          # N m, rated (RMS, continuous) torque
max_speed = 628.3            # rad/s (6000 rpm), maximum speed
corner_speed = 314.2         # rad/s (3000 rpm), the peak torque falls linearly to 0 at max_speed above it
torque_constant = 0.43       # N m/A, torque constant (optional)
resistance = 1.6             # ohm, winding resistance (optional)
"""

_ROTARY = """\
[drive.4]                    # rotary input: 200 W servo with a 20:1 gearbox (EXAMPLE values)
ratio = 20.0                 # rad/rad, motor rad per rad of the rotary input (the gear ratio)
efficiency = 0.85            # -, gearbox efficiency, in (0, 1]
rotor_inertia = 2.5e-5       # kg m^2, rotor + gearbox input, motor side
viscous = 2.0e-5             # N m s/rad, viscous friction, motor side
coulomb = 0.02               # N m, Coulomb friction, motor side
peak_torque = 1.91           # N m, peak torque up to corner_speed
rated_torque = 0.64          # N m, rated (RMS, continuous) torque
max_speed = 628.3            # rad/s (6000 rpm), maximum speed
corner_speed = 314.2         # rad/s (3000 rpm)
torque_constant = 0.43       # N m/A (optional)
resistance = 1.6             # ohm (optional)
"""

#: The complete, commented example ``rpm-casadi params --drives`` prints (plausible values, not the paper's hardware).
EXAMPLE_DRIVES_TOML = (
    "# rpm-casadi drives file: one table per actuator, SI units, motor side.\n"
    "# EXAMPLE ONLY: a plausible 200 W servo on a 10 mm lead screw per slider and a geared servo on the\n"
    "# rotary input; these are not the paper's hardware. Replace every value by your drives' data sheet.\n"
    "# Model: tm = F / (r eta) + Jm r d'' + b r d' + c sign(r d');  |w| <= max_speed;  |tm| <= peak_torque up to\n"
    "# corner_speed, falling linearly to 0 at max_speed;  RMS(tm) <= rated_torque;  i = tm / kt.\n\n"
    + "\n".join(_SLIDER.format(i=i) for i in (1, 2, 3)) + "\n" + _ROTARY
)


def _parse(text: str, source: str) -> Drives:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError("<file>", f"{source!r} is not valid TOML: {exc}") from exc
    return Drives.from_dict(data)


def load_drives(path: str | os.PathLike) -> Drives:
    """Read a drives file (TOML, ``[drive.1]`` ... ``[drive.4]``; see :data:`EXAMPLE_DRIVES_TOML`).

    Raises
    ------
    ParameterError
        The file cannot be read, is not a regular file (or ``-``), is too large, not UTF-8, not
        TOML, lacks a table or a key, holds an unknown key or a bad value (named ``drive.<i>.<key>``).
    """
    try:
        text = read_input_text(path, limit=PARAMETER_FILE_LIMIT, what="drives file")
    except InputError as exc:
        raise ParameterError("<file>", str(exc)) from None
    return _parse(text, os.fspath(path))


def example_drives() -> Drives:
    """The drives of :data:`EXAMPLE_DRIVES_TOML` (an example, not the paper's hardware)."""
    return _parse(EXAMPLE_DRIVES_TOML, "<example>")


def drives_toml(drives: Drives) -> str:
    """``drives`` as a drives file that :func:`load_drives` reads back to an equal :class:`Drives`.

    Every value is written exactly (``repr`` of the float), with its unit as a comment; the
    transmission as ``ratio`` (a ``lead``/``gear`` pair of the file it came from is not kept:
    the Drive holds only ``r = 2 pi gear / lead``); optional keys only where set.
    """
    if not isinstance(drives, Drives):
        raise InputError(f"drives must be a Drives object, got {type(drives).__name__}")
    names = ("slider 1", "slider 2", "slider 3", "rotary input")
    blocks = []
    for i, (d, name) in enumerate(zip(drives.drives, names, strict=True), start=1):
        lines = [f"[drive.{i}]  # {name}"]
        for key in DRIVE_KEYS:
            v = getattr(d, key, None)
            if v is not None:
                unit, meaning = DRIVE_KEYS[key]
                if key == "ratio":
                    unit = "rad/rad" if i == 4 else "rad/m"
                lines.append(f"{key} = {float(v)!r}".ljust(32) + f" # {unit}, {meaning}")
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n"
