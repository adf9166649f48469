"""The bang-bang and the smooth time-optimal law side by side: the forces of each, one row per actuator."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .backend import pyplot, save_figure, write_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..topp import SmoothTimeOptimalMotion, TimeOptimalMotion

__all__ = ["plot_smooth", "render_smooth"]

#: Samples per second drawn.
PLOT_RATE = 4000.0
_UNITS = ("N", "N", "N", "N m")


def _bang_bang_forces(m: TimeOptimalMotion, t0: float) -> tuple[np.ndarray, np.ndarray]:
    """Times from ``t0`` and the forces of the bang-bang law split by its own split."""
    t = m.t0 + np.linspace(0.0, m.duration, max(int(m.duration * PLOT_RATE), 50) + 1)
    q, qd, qdd = m.evaluate(t)
    F = m.mechanism.distribute(q, qd, qdd, split=m.split).F
    return t - m.t0 + t0, F


def _smooth_forces(m: SmoothTimeOptimalMotion) -> tuple[np.ndarray, np.ndarray]:
    t = m.t0 + np.linspace(0.0, m.duration, max(int(m.duration * PLOT_RATE), 50) + 1)
    return t, m.forces(t)


def _bound_text(m: SmoothTimeOptimalMotion) -> str:
    parts = []
    if m.bounds.force_rate is not None:
        parts.append("|dF/dt| <= " + ", ".join(f"{v:g}" for v in m.bounds.force_rate) + " N/s")
    if m.bounds.jerk is not None:
        parts.append("|d'''| <= " + ", ".join(f"{v:g}" for v in m.bounds.jerk))
    return "; ".join(parts) or "zero acceleration at the ends"


def _figure(motions: Sequence[SmoothTimeOptimalMotion], title: str | None) -> Figure:
    plt = pyplot()
    fig, axes = plt.subplots(4, 2, figsize=(11.0, 8.0), sharex="col", sharey="row")
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.07, top=0.91, wspace=0.06, hspace=0.12)  # fixed: fast
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    t_bb = motions[0].bang_bang.t0
    for m in motions:
        tb, Fb = _bang_bang_forces(m.bang_bang, t_bb)
        ts, Fs = _smooth_forces(m)
        for i in range(4):
            for ax, t, F in ((axes[i, 0], tb, Fb), (axes[i, 1], ts, Fs)):
                ax.plot(t, F[:, i], color=colours[i], lw=1.3)
                for b in (m.fmin[i], m.fmax[i]):
                    ax.axhline(b, color="0.4", lw=0.8, ls=(0, (4, 2)))
        for ax, t in ((axes[0, 0], tb), (axes[0, 1], ts)):
            ax.axvline(t[-1], color="0.7", lw=0.6)
        t_bb = tb[-1]
    total_bb = sum(m.bang_bang.duration for m in motions)
    total = sum(m.duration for m in motions)
    axes[0, 0].set_title(f"bang-bang (TOPP-RA): T = {total_bb:.4g} s", fontsize=10)
    axes[0, 1].set_title(f"smooth ({_bound_text(motions[0])}): T = {total:.4g} s", fontsize=10)
    for i in range(4):
        axes[i, 0].set_ylabel(f"f{i + 1} [{_UNITS[i]}]")
        for ax in axes[i]:
            ax.grid(True, alpha=0.3)
    for ax in axes[3]:
        ax.set_xlabel("t [s]")
    modes = " then ".join(m.mechanism.mode.name for m in motions)
    fig.suptitle(title or f"Time-optimal forces, {modes}: bang-bang and with bounded force rate / jerk")
    return fig


def render_smooth(motions: Sequence[SmoothTimeOptimalMotion], path: str, *, fmt: str = "png",
                  title: str | None = None) -> None:
    """Draw the forces of each motion's bang-bang law (left) and of the smooth law (right) into ``path``.

    ``motions``: the phases, in order (each a :class:`~rpm_casadi.topp.SmoothTimeOptimalMotion`);
    the bang-bang phases follow each other on their own time axis. Not atomic (see :func:`plot_smooth`).
    """
    save_figure(_figure(list(motions), title), path, fmt)


def plot_smooth(motions: Sequence[SmoothTimeOptimalMotion], path: str | os.PathLike, *,
                title: str | None = None) -> None:
    """:func:`render_smooth` written whole (format from the extension)."""
    write_figure(lambda tmp, fmt: render_smooth(motions, tmp, fmt=fmt, title=title), path)
