"""The mechanism drawn on a matplotlib 3-D axes: artists made once, then moved pose by pose.

:class:`MechanismDrawing` draws the base plate, the three slider rails, the sliders, the
links, the rotary input of limb 3, the platform (a disc of radius ``a``, the body the
inertia assumes), the base and platform frames and, when given, the actuator forces as
arrows (f1-f3 along the slider axes, f4 as a turning arrow about the rotary input's axis
y). Every element is a polyline or a polygon whose vertices :meth:`MechanismDrawing.update`
replaces, so an animation re-uses one figure.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.ticker import FuncFormatter
from mpl_toolkits.mplot3d import Axes3D
from mpl_toolkits.mplot3d.art3d import Line3D, Poly3DCollection
from numpy.typing import NDArray

from ..description.parameters import Parameters
from ..errors import InputError
from .points import fixed_points

__all__ = ["LIMB_COLOURS", "VIEWS", "ForceScale", "MechanismDrawing", "set_view", "view_names"]

Vec = NDArray[np.float64]

#: Limbs 1-3.
LIMB_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c")
_AXIS_COLOURS = ("#c0392b", "#27ae60", "#2e4bc6")  # x/u red, y/v green, z/w blue
_PLATFORM = "#7f8c8d"
_RAIL = "#555555"
_FORCE = "#c0392b"

#: View name -> (elevation, azimuth) [deg], a description and the axis along the line of sight (hidden).
VIEWS: dict[str, tuple[float, float, str, str]] = {
    "iso": (24.0, -58.0, "isometric", ""),
    "front": (0.0, -90.0, "front (x-z)", "y"),
    "side": (0.0, 0.0, "side (y-z)", "x"),
    "top": (90.0, -90.0, "top (x-y)", "z"),
}


def view_names(views: int | str | Sequence[str]) -> tuple[str, ...]:
    """``views`` as view names: 1, 2 or 4 (iso; iso and front; all four), one name or a sequence of them."""
    if isinstance(views, bool):
        raise InputError(f"views must be 1, 2, 4 or view names ({', '.join(VIEWS)}), got {views!r}")
    if isinstance(views, int):
        table = {1: ("iso",), 2: ("iso", "front"), 4: ("iso", "front", "side", "top")}
        if views not in table:
            raise InputError(f"views must be 1, 2 or 4 (or view names {', '.join(VIEWS)}), got {views}")
        return table[views]
    names = (views,) if isinstance(views, str) else tuple(views)
    out = tuple(str(v).strip().lower() for v in names)
    bad = [v for v in out if v not in VIEWS]
    if bad or not out:
        raise InputError(f"unknown view {', '.join(map(repr, bad)) or '(none given)'}; use {', '.join(VIEWS)}")
    return out


def set_view(ax: Axes3D, name: str) -> None:
    """Orient ``ax`` for the view ``name`` (orthographic projection) and title it."""
    elev, azim, label, depth = VIEWS[name]
    ax.view_init(elev=elev, azim=azim)
    ax.set_proj_type("ortho")
    ax.set_title(label, fontsize=9, pad=0)
    if depth:
        axis = {"x": ax.xaxis, "y": ax.yaxis, "z": ax.zaxis}[depth]
        axis.set_ticks([])
        axis.set_label_text("")
        axis.line.set_visible(False)
    ax.set_box_aspect(ax.get_box_aspect(), zoom=1.05 if not depth else 1.3)


@dataclass(frozen=True)
class ForceScale:
    """How long the force arrows are: ``length = |f_i| / per_newton`` for f1-f3 [m per N], f4 by ``f4_max``.

    Fixed for a whole animation so that arrow lengths compare across frames.
    """

    per_newton: float
    f4_max: float

    @classmethod
    def of(cls, forces: NDArray[np.float64], params: Parameters) -> ForceScale:
        """The scale that draws the largest |f1..f3| of ``forces`` (4,) or (N, 4) as 0.45 L."""
        F = np.atleast_2d(np.asarray(forces, dtype=float))
        big = float(np.nanmax(np.abs(F[:, :3]))) if F.size else 0.0
        f4 = float(np.nanmax(np.abs(F[:, 3]))) if F.size else 0.0
        return cls(per_newton=(big if big > 0 else 1.0) / (0.45 * params.L), f4_max=f4 if f4 > 0 else 1.0)


def _arrow(start: Vec, vec: Vec, head: float) -> Vec:
    """A polyline (K, 3) of an arrow from ``start`` along ``vec``, with a four-barbed head (seen from any side)."""
    n = float(np.linalg.norm(vec))
    if n < 1e-12:
        return np.array([start, start])
    e = vec / n
    helper = np.array([0.0, 0.0, 1.0]) if abs(e[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    p1 = np.cross(e, helper)
    p1 /= np.linalg.norm(p1)
    p2 = np.cross(e, p1)
    tip = start + vec
    h = min(head, 0.5 * n)
    pts = [start, tip]
    for p in (p1, -p1, p2, -p2):
        pts += [tip - h * e + 0.5 * h * p, tip]
    return np.array(pts)


def _turn_arrow(centre: Vec, radius: float, start: float, sweep: float) -> Vec:
    """A polyline (K, 3) of a circular arrow about +y at ``centre``: angles measured from +z towards +x [rad]."""
    k = max(8, int(abs(sweep) / (2 * math.pi) * 48))
    ang = start + np.linspace(0.0, sweep, k)
    arc = centre + radius * np.column_stack([np.sin(ang), np.zeros(k), np.cos(ang)])
    if abs(sweep) < 1e-9:
        return arc
    tangent = np.sign(sweep) * np.array([np.cos(ang[-1]), 0.0, -np.sin(ang[-1])])
    radial = np.array([np.sin(ang[-1]), 0.0, np.cos(ang[-1])])
    h = 0.35 * radius
    tip = arc[-1]
    head = [tip - h * tangent + 0.5 * h * radial, tip, tip - h * tangent - 0.5 * h * radial]
    return np.vstack([arc, head])


def _disc(centre: Vec, e1: Vec, e2: Vec, radius: float, k: int = 48) -> Vec:
    ang = np.linspace(0.0, 2 * math.pi, k, endpoint=False)
    return centre + radius * (np.outer(np.cos(ang), e1) + np.outer(np.sin(ang), e2))


def _mm(value: float, _pos: Any = None) -> str:
    return f"{value * 1e3:.0f}"


class MechanismDrawing:
    """The artists of one drawing of the mechanism on a 3-D axes.

    Parameters
    ----------
    ax : Axes3D
        The axes drawn on (its limits are set to ``bounds`` with an equal scale).
    params : Parameters
        The geometry (for the rails, the platform's radius and the frames).
    bounds : array, shape (2, 3) [m]
        Lowest and highest corner the drawing must hold (every pose of an animation).
    forces : bool
        Whether force arrows are drawn (their values come with :meth:`update`).
    labels : bool
        Whether the limbs are numbered, the frames' axes named and the forces labelled.
    """

    def __init__(self, ax: Axes3D, params: Parameters, bounds: Vec, *, forces: bool = False,
                 labels: bool = True) -> None:
        self.ax, self.params, self.labels = ax, params, labels
        self._frame_len = 1.4 * params.a
        fixed = fixed_points(params)
        base = np.array([fixed[f"base{k}"] for k in range(1, 5)])
        ax.add_collection3d(Poly3DCollection([base], facecolor="#d5d8dc", edgecolor="#95a5a6", alpha=0.35, lw=0.8))
        for i in range(3):
            a, b = fixed[f"rail{i + 1}_start"], fixed[f"rail{i + 1}_end"]
            ax.plot(*np.array([a, b]).T, color=_RAIL, lw=4.0, alpha=0.55, solid_capstyle="butt")
            ax.plot(*np.array([a, b]).T, ls="none", marker="|", ms=9, color=_RAIL)
        # The base frame at o.
        for k, (c, name) in enumerate(zip(_AXIS_COLOURS, "xyz", strict=True)):
            ax.plot(*_arrow(np.zeros(3), self._frame_len * np.eye(3)[k], 0.25 * params.a).T, color=c, lw=1.2)
            if labels:
                ax.text(*(1.12 * self._frame_len * np.eye(3)[k]), name, color=c, fontsize=8, ha="center")
        self._platform = Poly3DCollection([np.zeros((3, 3))], facecolor=_PLATFORM, edgecolor="#2c3e50",
                                          alpha=0.45, lw=1.0)
        ax.add_collection3d(self._platform)
        self._links = [self._line(c, lw=3.2, solid_capstyle="round") for c in LIMB_COLOURS]
        self._sliders = [self._line(c, marker="s", ms=9, mec="k", mew=0.8, ls="none") for c in LIMB_COLOURS]
        self._upper = [self._line("white", marker="o", ms=5.5, mec=c, mew=1.5, ls="none") for c in LIMB_COLOURS]
        self._rotor = self._line(LIMB_COLOURS[2], lw=1.6)
        self._rotor_tick = self._line(LIMB_COLOURS[2], lw=1.6)
        self._frame = [self._line(c, lw=1.2) for c in _AXIS_COLOURS]
        self._names = [ax.text(0, 0, 0, str(i + 1), color=c, fontsize=11, fontweight="bold", ha="center",
                               va="center") for i, c in enumerate(LIMB_COLOURS)] if labels else []
        self._frame_names = [ax.text(0, 0, 0, n, color=c, fontsize=8, ha="center")
                             for n, c in zip("uvw", _AXIS_COLOURS, strict=True)] if labels else []
        self._force_lines = [self._line(_FORCE, lw=2.0) for _ in range(4)] if forces else []
        self._force_text = [ax.text(0, 0, 0, "", color=_FORCE, fontsize=8, ha="center")
                            for _ in range(4)] if forces and labels else []
        self._set_limits(np.asarray(bounds, dtype=float))

    @property
    def moving(self) -> list[Any]:
        """The artists :meth:`update` moves, in drawing order (the platform first)."""
        return [self._platform, *self._links, self._rotor, self._rotor_tick, *self._frame, *self._sliders,
                *self._upper, *self._names, *self._frame_names, *self._force_lines, *self._force_text]

    def draw_moving(self) -> None:
        """Draw only the moving artists over a restored background (blitting; the view is fixed)."""
        self._platform.do_3d_projection()
        for artist in self.moving:
            self.ax.draw_artist(artist)

    def _line(self, colour: str, **kw: Any) -> Line3D:
        (line,) = self.ax.plot([0.0], [0.0], [0.0], color=colour, **kw)
        return line

    def _set_limits(self, bounds: Vec) -> None:
        lo, hi = bounds
        pad = 0.06 * float(np.max(hi - lo))
        lo, hi = lo - pad, hi + pad
        self.ax.set_xlim(lo[0], hi[0])
        self.ax.set_ylim(lo[1], hi[1])
        self.ax.set_zlim(lo[2], hi[2])
        self.ax.set_box_aspect(tuple(hi - lo))
        for axis, name in ((self.ax.xaxis, "x"), (self.ax.yaxis, "y"), (self.ax.zaxis, "z")):
            axis.set_major_formatter(FuncFormatter(_mm))
            axis.set_label_text(f"{name} [mm]", fontsize=8)
            axis.set_tick_params(labelsize=7)

    def update(self, points: Mapping[str, Vec], forces: Vec | None = None,
               scale: ForceScale | None = None) -> None:
        """Move every artist to the pose whose points are ``points`` (names of :data:`MOVING_POINTS`).

        ``forces``: (4,) [N, N, N, N m], drawn when the drawing was made with ``forces=True``,
        scaled by ``scale`` (default: this pose's own :meth:`ForceScale.of`).
        """
        o = points["o'"]
        e = [(points[k] - o) / self.params.a for k in "uvw"]
        self._platform.set_verts([_disc(o, e[0], e[1], self.params.a)])
        for i in range(3):
            P, B, C = points[f"P{i + 1}"], points[f"B{i + 1}"], points[f"C{i + 1}"]
            self._links[i].set_data_3d(*np.array([P, B]).T)
            self._sliders[i].set_data_3d([P[0]], [P[1]], [P[2]])
            self._upper[i].set_data_3d([B[0]], [B[1]], [B[2]])
            if self._names:
                side = np.array([0.0, -1.0, 0.0]) if i < 2 else np.array([1.0, 0.0, 0.0])
                self._names[i].set_position_3d(tuple(C + 0.35 * self.params.a * side))
        # Rotary input of limb 3 at P3: a ring about y, its tick along the link's x-z projection (angle d4).
        P3, B3 = points["P3"], points["B3"]
        r = 0.35 * self.params.a
        ring = _disc(P3, np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), r, 32)
        self._rotor.set_data_3d(*np.vstack([ring, ring[:1]]).T)
        d4 = math.atan2(B3[0] - P3[0], B3[2] - P3[2])
        self._rotor_tick.set_data_3d(*np.array([P3, P3 + r * np.array([math.sin(d4), 0.0, math.cos(d4)])]).T)
        for k, line in enumerate(self._frame):
            line.set_data_3d(*_arrow(o, self._frame_len * e[k], 0.25 * self.params.a).T)
            if self._frame_names:
                self._frame_names[k].set_position_3d(tuple(o + 1.12 * self._frame_len * e[k]))
        if self._force_lines and forces is not None:
            self._update_forces(points, np.asarray(forces, dtype=float), scale or ForceScale.of(forces, self.params))

    def _update_forces(self, points: Mapping[str, Vec], F: Vec, scale: ForceScale) -> None:
        axes = (np.array([-1.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
        head = 0.3 * self.params.a
        lift = np.array([0.0, 0.0, 0.45 * self.params.a])   # drawn just above the slider, clear of the rail
        for i in range(3):
            start = points[f"P{i + 1}"] + lift
            vec = axes[i] * F[i] / scale.per_newton
            self._force_lines[i].set_data_3d(*_arrow(start, vec, head).T)
            if self._force_text:
                self._force_text[i].set_position_3d(tuple(start + vec + 0.6 * lift))
                self._force_text[i].set_text(f"f{i + 1} = {F[i]:.3g} N")
        P3 = points["P3"]
        sweep = 1.6 * math.pi * float(np.clip(F[3] / scale.f4_max, -1.0, 1.0))
        radius = 0.7 * self.params.a
        self._force_lines[3].set_data_3d(*_turn_arrow(P3, radius, -0.5 * sweep, sweep).T)
        if self._force_text:
            self._force_text[3].set_position_3d(tuple(P3 + np.array([0.0, 0.0, -1.5 * radius])))
            self._force_text[3].set_text(f"f4 = {F[3]:.3g} N m")


def drawing_bounds(params: Parameters, moving: NDArray[np.float64]) -> Vec:
    """Lowest and highest corner (2, 3) [m] of the base and of the moving points ``moving`` (..., 3)."""
    fixed = np.array(list(fixed_points(params).values()))
    pts = np.vstack([fixed, np.asarray(moving, dtype=float).reshape(-1, 3)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    lo[2] = min(lo[2], -0.6 * params.a)   # room for the f4 arrow and the rotary input below the base
    return np.array([lo, hi + np.array([0.0, 0.0, 0.4 * params.a])])
