"""The paper's Figs. 4 and 5: rotational and translational index maps, side by side.

One row of two panels per mode (rotation left, translation right): colour map with a
colour bar and contour lines, theta [deg] across, x [mm] or phi [deg] up, unreachable
and near-singular cells shaded, the mechanism's symmetry drawn (2R1T: the line
theta = 0; 1R2T: the centre of the point symmetry (theta, x) -> (-theta, -x)). Where a
part has rank 1 everywhere (1R2T rotation) the panel says that omega = 1 by definition.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

from ..analysis.maps import DmeMap
from ..analysis.summary import MAP_FIELDS, mirror_symmetric, symmetry_text
from .backend import pyplot, save_figure, write_figure

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["plot_dme", "render_dme"]

_SYMBOL = {"omega_R": r"$\omega_R$", "omega_T": r"$\omega_T$"}
_PART = {"omega_R": "rotational", "omega_T": "translational"}


def _axes_values(m: DmeMap) -> tuple[np.ndarray, np.ndarray, str]:
    theta = np.degrees(m.theta)
    if m.second_name == "x":
        return theta, m.second * 1e3, "x [mm]"
    return theta, np.degrees(m.second), r"$\varphi$ [deg]"


def _panel(fig: Figure, ax: Axes, m: DmeMap, field: str, rank_field: str, letter: str) -> None:
    from matplotlib import patheffects
    from matplotlib.patches import Patch

    X, Y, ylabel = _axes_values(m)
    Z = m.field(field).T  # rows follow the second coordinate, columns theta
    valid = np.isfinite(Z)
    ranks = sorted(set(m.field(rank_field).T[valid].astype(int).tolist()))
    ax.set_facecolor("white")
    lo, hi = float(np.nanmin(Z)), float(np.nanmax(Z))
    constant = hi - lo <= 1e-9 * max(abs(hi), 1.0)
    vmin, vmax = (lo - 0.5, hi + 0.5) if constant else (lo, hi)
    mesh = ax.pcolormesh(X, Y, np.ma.masked_invalid(Z), shading="nearest", cmap="viridis", vmin=vmin, vmax=vmax)
    fig.colorbar(mesh, ax=ax, label=f"{_SYMBOL[field]} (1 = isotropic)")
    if not constant and valid.sum() >= 4 and len(X) > 1 and len(Y) > 1:
        cs = ax.contour(X, Y, np.ma.masked_invalid(Z), levels=8, colors="k", linewidths=0.6)
        ax.clabel(cs, fmt="%.2f", fontsize=7)
    handles: list[Artist] = []
    for mask, colour, hatch, label in ((m.field("reachable").T, "0.7", "//", "unreachable (Eq. 6)"),
                                      (~m.field("near_singular").T, "0.45", "xx", "near-singular")):
        if (~mask).any():
            ax.contourf(X, Y, (~mask).astype(float), levels=[0.5, 1.5], colors=[colour], hatches=[hatch])
            handles.append(Patch(facecolor=colour, hatch=hatch, label=label))
    if mirror_symmetric(m.params):
        outline = [patheffects.withStroke(linewidth=3, foreground="k")]
        if m.mode.name == "2R1T":
            handles.append(ax.axvline(0.0, color="w", ls="--", lw=1.4, path_effects=outline,
                                      label=r"symmetry line $\theta = 0$"))
        else:
            handles.append(ax.plot(0.0, 0.0, marker="o", ms=8, mfc="none", mec="w", mew=1.6, ls="none",
                                   path_effects=outline, label=r"symmetry centre: $(\theta, x) \to (-\theta, -x)$")[0])
    if ranks == [1]:
        name = field.replace("omega_", "")
        ax.text(0.5, 0.75, f"{_SYMBOL[field]} = 1 by definition:\nrank$_{name}$ = 1 everywhere\n"
                "(rotation about y only)", transform=ax.transAxes, ha="center", va="center", fontsize=10,
                bbox=dict(boxstyle="round", facecolor="white", alpha=0.85))
    rank_txt = ", ".join(str(r) for r in ranks)
    ax.set_title(f"({letter}) {m.mode.name} {_PART[field]} {_SYMBOL[field]} (rank {rank_txt})", fontsize=10)
    ax.set_xlabel(r"$\theta$ [deg]")
    ax.set_ylabel(ylabel)
    if handles:
        ax.legend(handles=handles, loc="lower left", fontsize=7, framealpha=0.8)


def _figure(maps: list[DmeMap], title: str | None) -> Figure:
    plt = pyplot()
    fig, axes = plt.subplots(len(maps), 2, figsize=(12, 4.8 * len(maps)), constrained_layout=True, squeeze=False)
    letters = iter("abcdefghijklmnop")
    for row, m in zip(axes, maps, strict=True):
        for ax, (field, rank_field, _) in zip(row, MAP_FIELDS, strict=True):
            _panel(fig, ax, m, field, rank_field, next(letters))
    zs = sorted({m.z for m in maps})
    notes = "; ".join(f"{m.mode.name}: {symmetry_text(m.mode.name)}" for m in maps if mirror_symmetric(m.params))
    fig.suptitle((title or "Dynamic manipulability (Eqs. 42, 43): " + ", ".join(f"z = {z * 1e3:g} mm" for z in zs))
                 + (f"\n{notes}" if notes else ""), fontsize=11)
    return fig


def render_dme(maps: list[DmeMap], path: str, *, fmt: str = "png", title: str | None = None) -> None:
    """Draw the maps straight into ``path`` in format ``fmt`` (not atomic; see :func:`plot_dme`)."""
    save_figure(_figure(list(maps), title), path, fmt)


def plot_dme(maps: list[DmeMap], path: str | os.PathLike, *, title: str | None = None) -> None:
    """Draw one row of two panels (rotation, translation) per map to ``path``, written whole.

    The file format follows the extension (png, pdf, svg).
    """
    write_figure(lambda tmp, fmt: render_dme(maps, tmp, fmt=fmt, title=title), path)
