"""The paper's Fig. 3: actuator forces against time, mode switch marked."""

from __future__ import annotations

import os

import numpy as np

from ..io.atomic import atomic_path

__all__ = ["figure_format", "plot_forces", "render_forces"]

_LABELS = ("$f_1$ [N]", "$f_2$ [N]", "$f_3$ [N]", "$f_4$ [N m]")


def _figure(solutions, title: str | None):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9), constrained_layout=True)
    colours = {"1R2T": "tab:blue", "2R1T": "tab:orange"}
    seen = set()
    for sol in solutions:
        name = sol.mode.name
        for i, ax in enumerate(axes):
            ax.plot(sol.t, sol.F[:, i], color=colours.get(name, "tab:green"),
                    label=name if (i == 0 and name not in seen) else None)
        seen.add(name)
    # Mark every mode switch (the boundary between consecutive solutions).
    for a, b in zip(solutions[:-1], solutions[1:]):
        ts = b.t[0]
        for ax in axes:
            ax.axvline(ts, color="k", ls="--", lw=0.8)
        axes[0].annotate(f"switch {a.mode.name} → {b.mode.name}", (ts, 1.0), xycoords=("data", "axes fraction"),
                         xytext=(4, -12), textcoords="offset points", fontsize=8)
    for ax, lab in zip(axes, _LABELS):
        ax.set_ylabel(lab)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time t [s]")
    axes[0].legend(loc="best", fontsize=8)
    method = solutions[0].method
    fig.suptitle(title or f"Actuator forces along the motion (distribution: {method})")
    return fig


def render_forces(solutions, path: str, *, fmt: str = "png", title: str | None = None) -> None:
    """Draw the figure straight into ``path`` in format ``fmt`` (not atomic; see :func:`plot_forces`)."""
    import matplotlib.pyplot as plt

    fig = _figure(solutions, title)
    try:
        fig.savefig(path, format=fmt, dpi=120)
    finally:
        plt.close(fig)


def figure_format(path: str | os.PathLike) -> str:
    """The matplotlib format named by a file's extension (default png)."""
    return os.path.splitext(os.fspath(path))[1].lstrip(".").lower() or "png"


def plot_forces(solutions, path: str | os.PathLike, *, title: str | None = None) -> None:
    """Draw f1-f3 [N] and f4 [N m] against time, one panel per actuator, to ``path``.

    The file format follows the extension (png, pdf, svg); it is written whole.
    """
    with atomic_path(path) as tmp:
        render_forces(solutions, tmp, fmt=figure_format(path), title=title)
