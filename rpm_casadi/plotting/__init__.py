"""Figures (matplotlib, Agg backend)."""

from .backend import figure_format
from .dme import plot_dme, render_dme
from .forces import plot_forces, render_forces

__all__ = ["figure_format", "plot_dme", "plot_forces", "render_dme", "render_forces"]
