"""The force CSV: one row a sample, SI units.

Header: ``t,mode,theta,phi,x,z,d1,d2,d3,d4,tau1,tau2,tau3,f1,f2,f3,f4,feasible,s,reaction,``
``dtheta,dphi,dx,dz,ddtheta,ddphi,ddx,ddz``.
``tau`` is in the mode's own coordinates ((theta, x, z) or (theta, phi, z)).
``feasible`` is 1 or 0 (the forces are within the bounds), ``s`` the null-space
parameter (F = F0 + s n), ``reaction`` the load on the reconfigurable joint [N m]
(``inf`` at the switch configuration unless zero). The last eight columns are the
velocities [rad/s, rad/s, m/s, m/s] and accelerations [rad/s^2, ..., m/s^2] of the base
coordinates (theta, phi, x, z), so that the file is a complete feed-forward trajectory.
For a scenario, t runs on across the switch and the switch instant appears once
per mode.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from typing import Any

import numpy as np

from .atomic import atomic_write_text
from .table import read_table

__all__ = ["FORCES_HEADER", "forces_csv_text", "write_forces_csv", "read_forces_csv"]

FORCES_HEADER = ("t", "mode", "theta", "phi", "x", "z", "d1", "d2", "d3", "d4",
                 "tau1", "tau2", "tau3", "f1", "f2", "f3", "f4", "feasible", "s", "reaction",
                 "dtheta", "dphi", "dx", "dz", "ddtheta", "ddphi", "ddx", "ddz")


def forces_csv_text(solutions: Iterable[Any]) -> str:
    """The CSV text for a list of :class:`~rpm_casadi.mechanism.ForceSolution` (each with ``qd4``, ``qdd4``).

    Every number is written as ``repr`` of the float (the shortest text that reads back to the
    same value); no field needs quoting, so a row is its fields joined by commas.
    """
    lines = [",".join(FORCES_HEADER)]
    for sol in solutions:
        n = len(sol.t)
        head = np.column_stack([sol.t, sol.q4, sol.d, sol.tau, sol.F]).tolist()
        reaction = sol.reaction if sol.reaction is not None else np.full(n, np.nan)
        tail = np.column_stack([sol.s, reaction, sol.qd4, sol.qdd4]).tolist()
        name = sol.mode.name
        flags = np.where(np.asarray(sol.feasible, dtype=bool), "1", "0").tolist()
        # repr of a list of floats is the repr of each, joined by ", ": one C call a row
        lines += [f"{h[0]!r},{name},{repr(h[1:])[1:-1]},{ok},{repr(t)[1:-1]}".replace(", ", ",")
                  for h, ok, t in zip(head, flags, tail, strict=True)]
    return "\n".join(lines) + "\n"


def write_forces_csv(path: str | os.PathLike, solutions: Iterable[Any]) -> None:
    """Write the CSV whole (temporary file, then rename)."""
    atomic_write_text(path, forces_csv_text(solutions))


def read_forces_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a force CSV back: a dict of columns (``mode`` as strings, others as floats)."""
    return read_table(path, text_columns=("mode",))
