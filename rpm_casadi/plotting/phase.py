"""The phase plane of a time-optimal motion: sdot against s, with the limit curves (the classic TOPP picture)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..topp import TimeOptimalMotion

import os

import numpy as np

from .backend import pyplot, save_figure, write_figure

__all__ = ["phase_plot_path", "plot_phase", "render_phase"]


def phase_plot_path(path: str | os.PathLike) -> str:
    """The phase-plane figure's file next to the force figure: ``forces.png`` -> ``forces-phase.png``."""
    root, ext = os.path.splitext(os.fspath(path))
    return f"{root}-phase{ext}"


def _finite(v: ArrayLike) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return np.where(np.isfinite(v), v, np.nan)


def _figure(motions: Sequence[TimeOptimalMotion], title: str | None) -> Figure:
    plt = pyplot()
    n = len(motions)
    fig, axes = plt.subplots(1, n, figsize=(6.0 * n, 4.6), constrained_layout=True, squeeze=False)
    for ax, m in zip(axes[0], motions, strict=True):
        s = m.gridpoints
        mvc = _finite(m.sdot_mvc)
        ctrl = np.sqrt(np.maximum(_finite(m.controllable), 0.0))
        ax.fill_between(s, 0, np.where(np.isfinite(ctrl), ctrl, 0), color="tab:green", alpha=0.10, lw=0,
                        label="controllable set (end reachable at rest)")
        ax.plot(s, ctrl, color="tab:green", lw=1.2, label="controllable-set boundary")
        ax.plot(s, m.sdot_grid, color="k", lw=2.2, label="time-optimal $\\dot s(s)$")
        ax.plot(s, mvc, color="tab:red", lw=1.4, ls=(0, (4, 2)), label="maximum-velocity curve")
        top = np.nanmax(np.concatenate([m.sdot_grid, ctrl[np.isfinite(ctrl)], [0.0]]))
        lim = 1.25 * top if top > 0 else 1.0
        low_mvc = np.nanmin(mvc) if np.isfinite(mvc).any() else np.nan
        if np.isfinite(low_mvc) and lim < low_mvc <= 3 * top:  # show where the speed limit curve runs
            lim = 1.15 * low_mvc
        elif np.isfinite(low_mvc) and low_mvc > lim:
            ax.text(0.98, 0.97, f"maximum-velocity curve above the plot\n($\\dot s \\geq$ {low_mvc:.3g} 1/s)",
                    transform=ax.transAxes, ha="right", va="top", fontsize=8, color="tab:red")
        ax.set_ylim(0, lim)
        ax.set_xlim(0, 1)
        ax.set_xlabel("path position s [-]")
        ax.set_ylabel("path speed $\\dot s$ [1/s]")
        ax.set_title(f"{m.mechanism.mode.name}: T = {m.duration:.4g} s, {len(s)} gridpoints", fontsize=10)
        ax.grid(True, alpha=0.3)
    handles: dict = {}
    for ax in axes[0]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
    # One panel (6 in wide) holds two legend entries a row, more panels all of them in one row.
    ncol = 2 if n == 1 else min(len(handles), 5)
    rows = -(-len(handles) // ncol)
    fig.legend(list(handles.values()), list(handles.keys()), loc="lower center", ncol=ncol,
               fontsize=8, frameon=False, bbox_to_anchor=(0.5, 0.0))
    bottom = 0.025 + 0.045 * rows  # figure fraction under the panels for the legend
    fig.get_layout_engine().set(rect=(0, bottom, 1, 1 - bottom))
    fig.suptitle(title or "Time-optimal motion in the phase plane (s, $\\dot s$)")
    return fig


def render_phase(motions: Sequence[TimeOptimalMotion], path: str, *, fmt: str = "png",
                 title: str | None = None) -> None:
    """Draw the phase plane of each :class:`~rpm_casadi.topp.TimeOptimalMotion` (one panel each) into ``path``.

    Not atomic; see :func:`plot_phase`. The maximum-velocity curve is drawn where it is
    finite (where no bound limits the speed it is absent).
    """
    save_figure(_figure(list(motions), title), path, fmt)


def plot_phase(motions: Sequence[TimeOptimalMotion], path: str | os.PathLike, *, title: str | None = None) -> None:
    """:func:`render_phase` written whole (format from the extension)."""
    write_figure(lambda tmp, fmt: render_phase(motions, tmp, fmt=fmt, title=title), path)
