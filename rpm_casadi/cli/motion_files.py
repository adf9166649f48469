"""``--path FILE`` and ``--trajectory FILE``: motions a user gives as CSV (see :mod:`rpm_casadi.io.motion_csv`)."""

from __future__ import annotations

import numpy as np

from ..description.modes import OPERATION_MODES, get_mode
from ..description.parameters import Parameters
from ..errors import InputError, WorkspaceError
from ..io.motion_csv import MotionTable, read_motion_csv, warn_inconsistent_rates
from ..mechanism import Mechanism
from ..trajectories import SplinePath, Trajectory, sampled_trajectory

__all__ = ["load_path", "load_trajectory"]


def _modes() -> dict[str, tuple[str, ...]]:
    return {m: get_mode(m).coordinates for m in OPERATION_MODES}


def _check_reach(table: MotionTable, file: str, option: str, params: Parameters) -> None:
    """Each pose of the file within reach (exit 1 as for any unreachable pose), naming the file's line."""
    mech = Mechanism(table.mode, params, compiled=False)
    zero = np.zeros_like(table.q)
    try:
        mech.state(table.q, zero, zero, base=False)
    except WorkspaceError as exc:
        if exc.index is None:
            raise
        k = exc.index
        text = str(exc).replace(f" at sample {k} ", " ", 1)  # the file line replaces the 0-based index
        raise WorkspaceError(f"{option} {file} line {table.lines[k]}: {text}", limb=exc.limb,
                             shortfall=exc.shortfall, index=k, limit=exc.limit, value=exc.value,
                             bound=exc.bound) from None


def load_path(file: str, mode: str | None, params: Parameters) -> SplinePath:
    """The spline path through the waypoints of ``file`` (mode from ``mode`` or from the header).

    Raises InputError for a bad file (exit 2), WorkspaceError for a waypoint out of
    reach (exit 1), each naming the file and the line.
    """
    table = read_motion_csv(file, _modes(), mode=mode, option="--path")
    same = np.flatnonzero(np.all(table.q[1:] == table.q[:-1], axis=1))
    if same.size:
        k = int(same[0])
        raise InputError(f"--path {file} lines {table.lines[k]} and {table.lines[k + 1]} are the same pose "
                         f"{table.q[k].tolist()}; remove repeated consecutive waypoints")
    _check_reach(table, file, "--path", params)
    try:
        return SplinePath(table.q, mode=table.mode)
    except InputError as exc:
        raise InputError(f"--path {file}: {exc}") from None


def load_trajectory(file: str, mode: str | None, params: Parameters) -> tuple[Trajectory, str]:
    """The trajectory of ``file`` at its own sample times, and where its rates came from (for the summary)."""
    table = read_motion_csv(file, _modes(), mode=mode, timed=True, option="--trajectory")
    _check_reach(table, file, "--trajectory", params)
    assert table.t is not None
    warn_inconsistent_rates(table, file)
    try:
        tr = sampled_trajectory(table.mode, table.t, table.q, qd=table.qd, qdd=table.qdd)
    except InputError as exc:
        raise InputError(f"--trajectory {file}: {exc}") from None
    spline = "a quintic spline through the samples (scipy make_interp_spline, k=5)"
    if table.qd is None:
        return tr, f"rates from {spline}"
    if table.qdd is None:
        return tr, f"velocities from the file, accelerations from {spline}"
    return tr, "rates from the file"
