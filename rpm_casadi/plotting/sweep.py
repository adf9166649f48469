"""Figures of a sweep table: heat maps per pair of varied keys, or parallel coordinates.

- one varied key: each metric column against it (one panel a column);
- two: a heat map of each metric column over the two keys (a full grid; scattered
  designs, from a Latin hypercube, as coloured points);
- more: parallel coordinates over the varied keys and the metric columns, each axis
  scaled to its range, each design a line coloured by the first metric column.

Failed designs (NaN) are left blank (heat maps) or drawn grey (parallel coordinates).
"""

from __future__ import annotations

import math
import os
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from .backend import pyplot, save_figure, write_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_sweep", "render_sweep"]


def _is_grid(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    ux, uy = np.unique(x), np.unique(y)
    if len(ux) * len(uy) != len(x) or len({(a, b) for a, b in zip(x, y, strict=True)}) != len(x):
        return None
    return ux, uy


def _panels(n: int) -> tuple[int, int]:
    cols = min(n, 3)
    return math.ceil(n / cols), cols


def plot_sweep(table: np.ndarray, varied: list[str], columns: list[str]) -> Figure:
    """A matplotlib Figure of the sweep (see the module docstring)."""
    plt = pyplot()
    if not columns:
        columns = []
    if len(varied) >= 3 or not columns:
        return _parallel(plt, table, varied, columns)
    rows, cols = _panels(len(columns))
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.6 * rows), squeeze=False)
    for ax in axes.ravel()[len(columns):]:
        ax.set_visible(False)
    x = np.asarray(table[varied[0]], dtype=float)
    for ax, col in zip(axes.ravel()[:len(columns)], columns, strict=True):
        z = np.asarray(table[col], dtype=float)
        if len(varied) == 1:
            order = np.argsort(x)
            ax.plot(x[order], z[order], "o-")
            ax.set_xlabel(varied[0])
            ax.set_ylabel(col)
        else:
            y = np.asarray(table[varied[1]], dtype=float)
            grid = _is_grid(x, y)
            if grid is not None:
                ux, uy = grid
                Z = np.full((len(uy), len(ux)), np.nan)
                Z[np.searchsorted(uy, y), np.searchsorted(ux, x)] = z
                im = ax.pcolormesh(_edges(ux), _edges(uy), np.ma.masked_invalid(Z), shading="flat")
            else:
                im = ax.scatter(x, y, c=z, s=30)
            fig.colorbar(im, ax=ax)
            ax.set_xlabel(varied[0])
            ax.set_ylabel(varied[1])
        ax.set_title(col, fontsize=10)
    fig.suptitle(f"sweep: {len(table)} designs", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return fig


def _edges(u: np.ndarray) -> np.ndarray:
    if len(u) == 1:
        return np.array([u[0] - 0.5, u[0] + 0.5]) if u[0] == 0 else np.array([u[0] * 0.99, u[0] * 1.01])
    mid = 0.5 * (u[1:] + u[:-1])
    return np.concatenate([[u[0] - (mid[0] - u[0])], mid, [u[-1] + (u[-1] - mid[-1])]])


def _parallel(plt: ModuleType, table: np.ndarray, varied: list[str], columns: list[str]) -> Figure:
    names = list(varied) + list(columns)
    data = np.column_stack([np.asarray(table[n], dtype=float) for n in names])
    lo, hi = np.nanmin(data, axis=0), np.nanmax(data, axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    scaled = (data - lo) / span
    fig, ax = plt.subplots(figsize=(max(6.0, 1.3 * len(names)), 4.8))
    colour = data[:, len(varied)] if columns else data[:, 0]
    finite = np.isfinite(colour)
    cmap = plt.get_cmap("viridis")
    c_lo, c_hi = (np.nanmin(colour), np.nanmax(colour)) if finite.any() else (0.0, 1.0)
    xs = np.arange(len(names))
    for k in range(len(data)):
        ok = np.isfinite(scaled[k])
        if finite[k]:
            c = cmap((colour[k] - c_lo) / (c_hi - c_lo) if c_hi > c_lo else 0.5)
            ax.plot(xs[ok], scaled[k, ok], color=c, alpha=0.7, lw=1.0)
        else:
            ax.plot(xs[ok], scaled[k, ok], color="0.7", alpha=0.7, lw=0.8)
    ax.set_xticks(xs)
    ax.set_xticklabels(names, rotation=30, ha="right", fontsize=8)
    ax.set_yticks([0, 1])
    ax.set_yticklabels(["min", "max"])
    for j in xs:
        ax.axvline(j, color="k", lw=0.5)
        ax.annotate(f"{lo[j]:.3g}", (j, 0), xytext=(2, -10), textcoords="offset points", fontsize=7)
        ax.annotate(f"{hi[j]:.3g}", (j, 1), xytext=(2, 4), textcoords="offset points", fontsize=7)
    if finite.any():
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize

        sm = ScalarMappable(norm=Normalize(c_lo, c_hi if c_hi > c_lo else c_lo + 1), cmap=cmap)
        fig.colorbar(sm, ax=ax, pad=0.01, label=names[len(varied)] if columns else names[0])
    ax.set_title(f"sweep: {len(table)} designs (colour: {names[len(varied)] if columns else names[0]}; "
                 "grey: failed)", fontsize=10)
    fig.tight_layout()
    return fig


def render_sweep(table: np.ndarray, varied: list[str], columns: list[str], path: str | os.PathLike,
                 fmt: str | None = None) -> None:
    """Draw :func:`plot_sweep` into ``path`` (whole; format from the extension unless ``fmt``)."""
    if fmt is None:
        write_figure(lambda tmp, f: save_figure(plot_sweep(table, varied, columns), tmp, f), path)
    else:
        save_figure(plot_sweep(table, varied, columns), os.fspath(path), fmt)
