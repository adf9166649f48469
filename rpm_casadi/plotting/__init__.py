"""Figures (matplotlib, Agg backend)."""

from .backend import figure_format
from .capability import plot_capability, render_capability
from .dme import plot_dme, render_dme
from .forces import plot_forces, render_forces
from .optimal import path_figure_name, plot_optimal_path, render_optimal_path
from .phase import phase_plot_path, plot_phase, render_phase
from .smooth import plot_smooth, render_smooth
from .verify import render_verification

__all__ = [
    "figure_format", "path_figure_name", "phase_plot_path", "plot_capability", "plot_dme", "plot_forces",
    "plot_optimal_path", "plot_phase", "plot_smooth", "render_capability", "render_dme", "render_forces",
    "render_optimal_path", "render_phase", "render_smooth", "render_verification",
]
