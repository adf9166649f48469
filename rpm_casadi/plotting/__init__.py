"""Figures (matplotlib, Agg backend)."""

from .forces import figure_format, plot_forces, render_forces
from .verify import render_verification

__all__ = ["figure_format", "plot_forces", "render_forces", "render_verification"]
