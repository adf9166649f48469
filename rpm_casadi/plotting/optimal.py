"""The path of an optimal motion: its base coordinates against time, start, end and switch marked."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .backend import pyplot, save_figure, write_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..mechanism.solution import ForceSolution
    from ..optimal.result import OptimalMotion

__all__ = ["path_figure_name", "plot_optimal_path", "render_optimal_path"]

_LABELS = (r"$\theta$ [deg]", r"$\phi$ [deg]", "$x$ [mm]", "$z$ [mm]")
_SCALE = (180 / math.pi, 180 / math.pi, 1e3, 1e3)


def path_figure_name(plot: str) -> str:
    """The path figure's file next to the force figure ``plot``: ``forces.png`` -> ``forces-path.png``."""
    root, ext = os.path.splitext(plot)
    return f"{root}-path{ext or '.png'}"


def _figure(solutions: Sequence[ForceSolution], motion: OptimalMotion, title: str | None) -> Figure:
    plt = pyplot()
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9), constrained_layout=True)
    colours = {"1R2T": "tab:blue", "2R1T": "tab:orange"}
    for sol in solutions:
        for i, ax in enumerate(axes):
            ax.plot(sol.t, sol.q4[:, i] * _SCALE[i], color=colours.get(sol.mode.name, "tab:green"),
                    label=sol.mode.name if i == 0 else None)
    first, last = solutions[0], solutions[-1]
    for i, ax in enumerate(axes):
        ax.plot(first.t[0], first.q4[0, i] * _SCALE[i], "o", color="k", ms=5, label="start" if i == 0 else None)
        ax.plot(last.t[-1], last.q4[-1, i] * _SCALE[i], "s", color="k", ms=5, label="end" if i == 0 else None)
    for a, b in zip(solutions[:-1], solutions[1:], strict=False):
        ts = b.t[0]
        for i, ax in enumerate(axes):
            ax.axvline(ts, color="k", ls="--", lw=0.8)
            ax.plot(ts, b.q4[0, i] * _SCALE[i], "D", color="tab:red", ms=5, label="switch" if i == 0 else None)
        pose = b.q4[0]
        axes[0].annotate(f"switch {a.mode.name} → {b.mode.name}: θ = {math.degrees(pose[0]):.2f}°, "
                         f"x = {pose[2] * 1e3:.1f} mm, z = {pose[3] * 1e3:.1f} mm", (ts, 1.0),
                         xycoords=("data", "axes fraction"), xytext=(4, -12), textcoords="offset points", fontsize=8)
    for ax, lab in zip(axes, _LABELS, strict=True):
        ax.set_ylabel(lab)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time t [s]")
    axes[0].legend(loc="best", fontsize=8)
    duration = float(np.sum([s.t[-1] - s.t[0] for s in solutions]))
    fig.suptitle(title or f"Optimal motion ({motion.objective}), {duration:.4g} s, in the base coordinates")
    return fig


def render_optimal_path(solutions: Sequence[ForceSolution], motion: OptimalMotion, path: str, *, fmt: str = "png",
                        title: str | None = None) -> None:
    """Draw theta, phi [deg], x, z [mm] against time [s] straight into ``path`` (not atomic)."""
    save_figure(_figure(solutions, motion, title), path, fmt)


def plot_optimal_path(solutions: Sequence[ForceSolution], motion: OptimalMotion, path: str | os.PathLike, *,
                      title: str | None = None) -> None:
    """:func:`render_optimal_path` to ``path``, written whole (the format follows the extension)."""
    write_figure(lambda tmp, fmt: render_optimal_path(solutions, motion, tmp, fmt=fmt, title=title), path)
