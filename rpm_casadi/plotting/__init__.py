"""Figures (matplotlib, Agg backend)."""

from .forces import figure_format, plot_forces, render_forces

__all__ = ["figure_format", "plot_forces", "render_forces"]
