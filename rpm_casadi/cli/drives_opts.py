"""``--drives FILE`` for ``rpm-casadi solve``: the motor side of the solved motion.

With a drives file (see ``rpm-casadi params --drives`` and docs/drives.md) ``solve`` appends the
motor speeds ``w1..w4`` [rad/s] and torques ``tm1..tm4`` [N m] to the CSV (and the currents
``i1..i4`` [A] and the total electrical power ``pe`` [W] when every drive has ``torque_constant``
and ``resistance``), prints the sizing table per mode, and accepts ``--weights drives``;
``--time-optimal`` then bounds the motion by the drives (``--fmin/--fmax`` optional).
"""

from __future__ import annotations

import argparse
import csv
import io
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..description import Parameters
from ..drives import DriveOutputs, Drives, drive_outputs, drive_weights, load_drives, sizing
from ..mechanism import Mechanism
from ..mechanism.drive_bounds import actuator_rates
from .units import parse_weights

__all__ = ["drive_csv_text", "drive_outputs_of", "drive_sizing_text", "load_drive_option",
           "weights_option"]


def load_drive_option(args: argparse.Namespace) -> Drives | None:
    """The drives of ``--drives FILE``, or None without it."""
    path = getattr(args, "drives", None)
    return None if path is None else load_drives(path)


def weights_option(args: argparse.Namespace, drives: Drives | None) -> list[float] | None:
    """``--weights``: four numbers, or ``drives`` (W from ``1 / (r eta tm_rated)^2``, needs --drives)."""
    if not args.weights:
        return None
    if args.weights.strip().lower() == "drives":
        if drives is None:
            from ..errors import InputError

            raise InputError("--weights drives needs --drives FILE (the weights derive from the drives)")
        return [float(v) for v in drive_weights(drives)]
    return list(parse_weights(args.weights))


def drive_outputs_of(solutions: Sequence[Any], drives: Drives, params: Parameters | None) -> list[DriveOutputs]:
    """The drive outputs of each solution (one evaluation of the actuator rates per solution)."""
    out = []
    mechs: dict[str, Mechanism] = {}
    for sol in solutions:
        tr = sol.trajectory
        mech = mechs.setdefault(sol.mode.name, Mechanism(sol.mode.name, params, compiled=False))
        J = mech.state(tr.q, tr.qd, tr.qdd, base=False).J
        v, acc = actuator_rates(mech, J, q=tr.q, qd=tr.qd, qdd=tr.qdd)
        out.append(drive_outputs(drives, v, acc, F=sol.F))
    return out


def drive_csv_text(text: str, outs: Sequence[DriveOutputs]) -> str:
    """The force CSV ``text`` with the drive columns of ``outs`` (:func:`drive_outputs_of` of its solutions)
    appended (one row a sample, in order)."""
    cols = ["w1", "w2", "w3", "w4", "tm1", "tm2", "tm3", "tm4"]
    full = all(o.i is not None and o.pe is not None for o in outs)
    if full:
        cols += ["i1", "i2", "i3", "i4", "pe"]
    blocks = []
    for o in outs:
        parts = [o.w, o.tm]
        if full:
            assert o.i is not None and o.pe is not None
            parts += [o.i, o.pe[:, None]]
        blocks.append(np.hstack(parts))
    extra = np.vstack(blocks)
    rows = list(csv.reader(io.StringIO(text)))
    if len(rows) != len(extra) + 1:
        raise AssertionError("the force CSV and the drive outputs disagree in length")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(rows[0] + cols)
    for row, ex in zip(rows[1:], extra, strict=True):
        w.writerow(row + [repr(float(v)) for v in ex])
    return buf.getvalue()


def drive_sizing_text(solutions: Sequence[Any], drives: Drives, outs: Sequence[DriveOutputs]) -> str:
    """The sizing table of each mode's motion (``outs``: :func:`drive_outputs_of` of ``solutions``)."""
    parts = []
    for sol, o in zip(solutions, outs, strict=True):
        parts.append(f"{sol.mode.name}: {sizing(drives, sol.t, o)}")
    return "\n".join(parts)
