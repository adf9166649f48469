"""The identification figure: measured and predicted forces per actuator, and their difference."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..identification import Measurement
from .backend import pyplot, save_figure

__all__ = ["render_fit"]

_LABELS = ("$f_1$ [N]", "$f_2$ [N]", "$f_3$ [N]", "$f_4$ [N m]")


def render_fit(predictions: Sequence[tuple[Measurement, NDArray[np.float64]]], path: str, *,
               fmt: str = "png", title: str | None = None) -> None:
    """Per actuator, the measured force (dots) and the prediction (line) against time [s], the
    residual below; the files one after another in time, each named in the legend."""
    plt = pyplot()
    fig, axes = plt.subplots(4, 2, figsize=(12, 9), sharex=True, squeeze=False,
                             gridspec_kw={"width_ratios": (3, 2)})
    offset = 0.0
    for d, pred in predictions:
        t = d.t - d.t[0] + offset
        for i in range(4):
            axes[i, 0].plot(t, d.F[:, i], ".", ms=1.5, alpha=0.4, label=f"measured ({d.source})" if i == 0 else None)
            axes[i, 0].plot(t, pred[:, i], lw=1.2, label="fitted model" if i == 0 else None)
            axes[i, 1].plot(t, d.F[:, i] - pred[:, i], ".", ms=1.5, alpha=0.4)
        offset = float(t[-1])
    for i in range(4):
        axes[i, 0].set_ylabel(_LABELS[i])
        axes[i, 1].set_ylabel("measured - fitted")
        for ax in axes[i]:
            ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.suptitle(title or "identification: measured and fitted forces")
    fig.tight_layout()
    save_figure(fig, path, fmt)
