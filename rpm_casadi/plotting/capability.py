"""Force-capability maps: the static capacity margin and the isotropic acceleration, side by side.

One row of two panels per mode: the margin (diverging colours, 0 = the boundary of
the wrench-feasible region drawn as a black line) and ``accel_iso`` (where the static
load is held). theta [deg] across, x [mm] or phi [deg] up; the infeasible region
hatched, unreachable cells shaded, the switch configuration (theta = 0 and x or phi = 0)
marked, colour bars with units, and a box with the feasible share and the extremes.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np

from ..force_capability.maps import CapabilityMap
from ..force_capability.summary import extreme
from .backend import pyplot, save_figure, write_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["plot_capability", "render_capability"]


def _axes_values(m: CapabilityMap) -> tuple[np.ndarray, np.ndarray, str]:
    theta = np.degrees(m.theta)
    if m.second_name == "x":
        return theta, m.second * 1e3, "x [mm]"
    return theta, np.degrees(m.second), r"$\varphi$ [deg]"


def _units(m: CapabilityMap) -> tuple[str, str]:
    """Colour-bar units of margin and accel_iso for the norm of the map."""
    L = m.capability.length
    if L == 1.0:
        return ("N and N m in one norm", "m/s² and rad/s² in one norm")
    return (f"N (moments / {L:g} m)", f"m/s² (angular x {L:g} m)")


def _pose(m: CapabilityMap, e: Any) -> str:
    if m.second_name == "x":
        return rf"$\theta$ = {np.degrees(e.theta):.1f}°, x = {e.second * 1e3:.1f} mm"
    return rf"$\theta$ = {np.degrees(e.theta):.1f}°, $\varphi$ = {np.degrees(e.second):.1f}°"


def _colours(fig: Figure, ax: Axes, m: CapabilityMap, field: str, X: np.ndarray, Y: np.ndarray) -> None:
    """The colour map of one field, its colour bar and (accel_iso) contour lines."""
    from matplotlib import colors

    Z = m.field(field).T  # rows follow the second coordinate, columns theta
    if not np.isfinite(Z).any():
        return
    margin_units, accel_units = _units(m)
    lo, hi = float(np.nanmin(Z)), float(np.nanmax(Z))
    if field == "margin":
        span = max(abs(lo), abs(hi), 1e-12)
        norm = colors.TwoSlopeNorm(vcenter=0.0, vmin=min(lo, -1e-3 * span), vmax=max(hi, 1e-3 * span))
        mesh = ax.pcolormesh(X, Y, np.ma.masked_invalid(Z), shading="nearest", cmap="RdBu", norm=norm)
        fig.colorbar(mesh, ax=ax, label=f"margin [{margin_units}]\n(< 0: static load not held)")
        return
    mesh = ax.pcolormesh(X, Y, np.ma.masked_invalid(Z), shading="nearest", cmap="viridis", vmin=0.0,
                         vmax=hi if hi > 0 else 1.0)
    fig.colorbar(mesh, ax=ax, label=f"accel_iso [{accel_units}]")
    if np.isfinite(Z).sum() >= 4 and len(X) > 1 and len(Y) > 1 and hi > 0:
        cs = ax.contour(X, Y, np.ma.masked_invalid(Z), levels=6, colors="k", linewidths=0.5, alpha=0.7)
        ax.clabel(cs, fmt="%.2g", fontsize=7)


def _regions(ax: Axes, m: CapabilityMap, X: np.ndarray, Y: np.ndarray) -> list[Any]:
    """Hatch the infeasible region, draw its boundary, shade unreachable cells; the legend handles."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    reach = m.field("reachable").T
    infeasible = reach & ~(m.field("feasible").T > 0.5)
    handles: list = []
    if infeasible.any():
        ax.contourf(X, Y, infeasible.astype(float), levels=[0.5, 1.5], colors="none", hatches=["///"])
        handles.append(Patch(facecolor="white", edgecolor="k", hatch="///", label="static load not held"))
        if (~infeasible & reach).any() and len(X) > 1 and len(Y) > 1:
            ax.contour(X, Y, np.ma.masked_invalid(m.field("margin").T), levels=[0.0], colors="k", linewidths=1.6)
            handles.append(Line2D([], [], color="k", lw=1.6, label="boundary of the wrench-feasible region"))
    if (~reach).any():
        ax.contourf(X, Y, (~reach).astype(float), levels=[0.5, 1.5], colors=["0.7"], hatches=["xx"])
        handles.append(Patch(facecolor="0.7", hatch="xx", label="unreachable (Eq. 6)"))
    return handles


def _info(ax: Axes, m: CapabilityMap, field: str) -> None:
    """The box with the feasible share and the extremes of the field."""
    c = m.counts()
    lines = [f"feasible: {100 * c['feasible'] / max(c['reachable'], 1):.1f} % of reachable cells"]
    for word, largest in (("max", True), ("min", False)):
        e = extreme(m, field, largest=largest)
        if e is not None:
            lines.append(f"{word} {e.value:.3g} at {_pose(m, e)}")
    ax.text(0.98, 0.98, "\n".join(lines), transform=ax.transAxes, ha="right", va="top", fontsize=7,
            bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.85})


def _panel(fig: Figure, ax: Axes, m: CapabilityMap, field: str, letter: str) -> list[Any]:
    """Draw one map's field into ``ax``; the legend handles (one legend for the figure, under the panels)."""
    from matplotlib import patheffects

    X, Y, ylabel = _axes_values(m)
    ax.set_facecolor("white")
    _colours(fig, ax, m, field, X, Y)
    handles = _regions(ax, m, X, Y)
    outline = [patheffects.withStroke(linewidth=3, foreground="k")]
    if X[0] <= 0 <= X[-1] and Y[0] <= 0 <= Y[-1]:
        handles.append(ax.plot(0.0, 0.0, marker="*", ms=13, mfc="gold", mec="k", mew=1.0, ls="none",
                               path_effects=outline, label="switch configuration")[0])
    e = extreme(m, field)
    if e is not None:
        y0 = e.second * 1e3 if m.second_name == "x" else np.degrees(e.second)
        handles.append(ax.plot(np.degrees(e.theta), y0, marker="^", ms=9, mfc="w", mec="k", ls="none",
                               label=f"largest {field}")[0])
    name = {"margin": "static capacity margin", "accel_iso": "acceleration available in every direction"}[field]
    ax.set_title(f"({letter}) {m.mode.name}: {name}", fontsize=10)
    ax.set_xlabel(r"$\theta$ [deg]")
    ax.set_ylabel(ylabel)
    _info(ax, m, field)
    return handles


def _figure(maps: list[CapabilityMap], title: str | None) -> Figure:
    plt = pyplot()
    fig, axes = plt.subplots(len(maps), 2, figsize=(12.5, 5.0 * len(maps)), constrained_layout=True, squeeze=False)
    letters = iter("abcdefghijklmnop")
    handles: dict[str, Any] = {}
    for row, m in zip(axes, maps, strict=True):
        for ax, field in zip(row, ("margin", "accel_iso"), strict=True):
            for h in _panel(fig, ax, m, field, next(letters)):
                handles.setdefault(h.get_label(), h)
    # One legend for all panels, under them (in a panel it would cover the data).
    ncol = min(len(handles), 3) or 1
    rows = -(-len(handles) // ncol)
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=ncol, fontsize=8,
               frameon=False, bbox_to_anchor=(0.5, 0.0))
    bottom = (0.02 + 0.035 * rows) / len(maps)  # figure fraction for the legend rows
    fig.get_layout_engine().set(rect=(0, bottom, 1, 1 - bottom))
    cap = maps[0].capability
    bounds = ", ".join(f"[{a:g}, {b:g}]" for a, b in zip(cap.fmin, cap.fmax, strict=True))
    zs = ", ".join(sorted({f"z = {m.z * 1e3:g} mm" for m in maps}))
    fig.suptitle(title or (f"Force capability at rest: {zs}; bounds f1-f3 [N], f4 [N m]: {bounds}; "
                           f"payload {cap.payload:g} kg"), fontsize=11)
    return fig


def render_capability(maps: list[CapabilityMap], path: str, *, fmt: str = "png", title: str | None = None) -> None:
    """Draw the maps straight into ``path`` in format ``fmt`` (not atomic; see :func:`plot_capability`)."""
    save_figure(_figure(list(maps), title), path, fmt)


def plot_capability(maps: list[CapabilityMap], path: str | os.PathLike, *, title: str | None = None) -> None:
    """Draw one row of two panels (margin, accel_iso) per map to ``path``, written whole.

    The file format follows the extension (png, pdf, svg).
    """
    write_figure(lambda tmp, fmt: render_capability(maps, tmp, fmt=fmt, title=title), path)
