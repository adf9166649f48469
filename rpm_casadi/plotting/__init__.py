"""Figures (matplotlib, Agg canvas).

The names load on first use (PEP 562), so that importing one module of the package, such as
:mod:`.helper` or :mod:`.backend`, imports neither the others nor numpy nor matplotlib.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Each public name -> the module of this package that defines it.
_LAZY = {
    "figure_format": "backend", "plot_capability": "capability", "render_capability": "capability",
    "plot_dme": "dme", "render_dme": "dme", "plot_forces": "forces", "render_forces": "forces",
    "path_figure_name": "optimal", "plot_optimal_path": "optimal", "render_optimal_path": "optimal",
    "phase_plot_path": "phase", "plot_phase": "phase", "render_phase": "phase", "plot_smooth": "smooth",
    "render_smooth": "smooth", "render_verification": "verify",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "figure_format", "path_figure_name", "phase_plot_path", "plot_capability", "plot_dme", "plot_forces",
    "plot_optimal_path", "plot_phase", "plot_smooth", "render_capability", "render_dme", "render_forces",
    "render_optimal_path", "render_phase", "render_smooth", "render_verification",
]
