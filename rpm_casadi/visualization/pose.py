"""``plot_pose``: a 3-D drawing of the mechanism at one pose, in one to four views, forces optional."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.modes import Mode
from ..description.parameters import Parameters
from ..errors import InputError
from ..mechanism.mechanism import Mechanism
from ..mechanism.resolve import MechanismLike, as_mechanism
from ..model.batch import as_batch
from ..plotting.backend import pyplot, write_figure
from .drawing import MechanismDrawing, drawing_bounds, set_view, view_names
from .points import MOVING_POINTS, pose_points

if TYPE_CHECKING:
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d import Axes3D

__all__ = ["plot_pose", "write_pose", "pose_title", "ForcesLike"]

#: ``forces=``: None (no arrows), True (the forces at rest, or with ``qd``/``qdd``), or F (4,) [N, N, N, N m].
ForcesLike = bool | ArrayLike | None


def pose_title(mode: Mode, q: NDArray[np.float64]) -> str:
    """``1R2T: θ = 10°, x = -30 mm, z = 250 mm``: the mode and the pose, angles in degrees, lengths in mm."""
    parts = []
    for name, value in zip(mode.coordinates, q, strict=True):
        if name in ("theta", "phi"):
            parts.append(f"{'θ' if name == 'theta' else 'φ'} = {math.degrees(value):.4g}°")
        else:
            parts.append(f"{name} = {value * 1e3:.4g} mm")
    return f"{mode.name}: " + ", ".join(parts)


def _forces(mech: Mechanism, forces: ForcesLike, q: NDArray[np.float64], qd: ArrayLike | None,
            qdd: ArrayLike | None, n: int) -> tuple[NDArray[np.float64] | None, str]:
    """The forces to draw (4,) or None, and what they are (for the title)."""
    if forces is None or forces is False:
        if qd is not None or qdd is not None:
            raise InputError("qd and qdd go with forces=True (the forces of that motion)")
        return None, ""
    if forces is True:
        vel = np.zeros(n) if qd is None else as_batch(qd, n, "qd")[0][0]
        acc = np.zeros(n) if qdd is None else as_batch(qdd, n, "qdd")[0][0]
        F = np.asarray(mech.forces(q, vel, acc), dtype=np.float64)
        moving = qd is not None and bool(np.any(vel)) or qdd is not None and bool(np.any(acc))
        return F, "forces of the given qd, qdd" if moving else "forces at rest"
    if qd is not None or qdd is not None:
        raise InputError("qd and qdd go with forces=True; given forces are drawn as they are")
    F = np.asarray(forces, dtype=np.float64)
    if F.shape != (4,) or not np.all(np.isfinite(F)):
        raise InputError(f"forces must be True or 4 finite numbers (f1-f3 [N], f4 [N m]), got {forces!r}")
    return F, "given forces"


def plot_pose(mech: MechanismLike, q: ArrayLike, *, forces: ForcesLike = None, qd: ArrayLike | None = None,
              qdd: ArrayLike | None = None, views: int | str | Sequence[str] = 4,
              params: Parameters | None = None, fig: Figure | None = None, ax: Axes3D | None = None,
              title: str | None = None) -> Figure:
    """Draw the mechanism at pose ``q`` in 3-D: base and rails, sliders, links, rotary input, platform, frames.

    Parameters
    ----------
    mech : Mechanism or mode name
        The mechanism (a mode name builds one with ``params``).
    q : array, shape (n,)
        The pose in the mode's coordinates [rad, m] (1R2T: theta, x, z; 2R1T: theta, phi, z).
    forces : None, True or array, shape (4,)
        Actuator forces drawn as arrows (f1-f3 [N] along the slider axes, positive along increasing
        d_i; f4 [N m] as a turning arrow about y) and labelled: True computes them with the
        mechanism's default split at rest, or for the velocity ``qd`` [rad/s, m/s] and
        acceleration ``qdd`` [rad/s^2, m/s^2] when given; an array is drawn as it is.
    views : 1, 2, 4, a view name or a sequence of them
        ``"iso"``, ``"front"`` (x-z), ``"side"`` (y-z), ``"top"`` (x-y); 2 is iso and front, 4 all.
    fig : Figure, optional
        Draw into this figure (its contents are kept; the views are added as subplots).
    ax : Axes3D, optional
        Draw one view into this 3-D axes (``views`` then names at most one view).
    title : str, optional
        Figure title; default the mode and the pose (and what the forces are).

    Returns
    -------
    Figure
        The matplotlib figure (not shown, not saved: see :func:`write_pose`).

    Raises :class:`~rpm_casadi.errors.WorkspaceError` naming the limb (or limit) for a pose out of reach.
    """
    m = as_mechanism(mech, params=params)
    names = view_names(views)
    arr, single = as_batch(q, m.dof, "q")
    if not single:
        raise InputError(f"q must be one pose, shape ({m.dof},), got shape {np.shape(q)}")
    pts = pose_points(m, arr[0])
    F, what = _forces(m, forces, arr[0], qd, qdd, m.dof)
    moving = np.array([pts[k] for k in MOVING_POINTS])
    bounds = drawing_bounds(m.params, moving)
    axes = _axes(names, fig, ax)
    for name, a in zip(names, axes, strict=True):
        drawing = MechanismDrawing(a, m.params, bounds, forces=F is not None)
        drawing.update(pts, F)
        set_view(a, name)
    figure = axes[0].get_figure()
    assert figure is not None
    if ax is None:
        text = title if title is not None else pose_title(m.mode, arr[0]) + (f" ({what})" if what else "")
        figure.suptitle(text, fontsize=11)
    elif title is not None:
        ax.set_title(title, fontsize=9)
    return figure


def _axes(names: tuple[str, ...], fig: Figure | None, ax: Axes3D | None) -> list[Axes3D]:
    if ax is not None:
        if fig is not None:
            raise InputError("give fig= or ax=, not both")
        if len(names) != 1:
            raise InputError(f"ax= draws one view; views names {len(names)} ({', '.join(names)})")
        if getattr(ax, "name", "") != "3d":
            raise InputError("ax= must be a 3-D axes (projection='3d')")
        return [ax]
    if fig is None:
        plt = pyplot()
        size = {1: (6.5, 6.0), 2: (12.0, 6.0), 3: (16.0, 6.0)}.get(len(names), (12.0, 10.5))
        fig = plt.figure(figsize=size, layout="constrained")
    rows, cols = (1, len(names)) if len(names) <= 3 else (math.ceil(len(names) / 2), 2)
    return [fig.add_subplot(rows, cols, k + 1, projection="3d") for k in range(len(names))]


def write_pose(mech: MechanismLike, q: ArrayLike, path: str | os.PathLike, *, forces: ForcesLike = None,
               qd: ArrayLike | None = None, qdd: ArrayLike | None = None, views: int | str | Sequence[str] = 4,
               params: Parameters | None = None, dpi: int = 120) -> None:
    """:func:`plot_pose` written whole to ``path`` (format from the extension: png, pdf, svg, ...)."""
    plt = pyplot()
    fig = plot_pose(mech, q, forces=forces, qd=qd, qdd=qdd, views=views, params=params)

    def render(tmp: str, fmt: str) -> None:
        fig.savefig(tmp, format=fmt, dpi=dpi)

    try:
        write_figure(render, path)
    finally:
        plt.close(fig)
