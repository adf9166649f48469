"""The paper's Fig. 3: actuator forces against time, mode switch marked.

With bounds, the spans where an actuator's force is outside them are shaded in that
actuator's panel only. For a time-optimal motion the spans where an actuator is at a force bound are shaded
in that actuator's panel (``saturated``). When the solutions carry motor torques (their split has drives,
:attr:`ForceDistribution.tm <rpm_casadi.ForceDistribution>`), a second column shows each drive's motor
torque with its speed-dependent limit ``+-envelope(w_i(t))`` and its rated torque.

The figure is drawn from a :class:`ForcesFigure` (:func:`forces_figure` makes it from the solutions):
plain arrays and numbers, which pickle small and unpickle with numpy alone, so that the figure helper
(:mod:`.helper`) draws it without importing the model.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .backend import figure_bytes, figure_format, new_figure, save_figure, write_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["ForcesFigure", "ForcesPhase", "figure_format", "forces_figure", "plot_forces", "render_forces",
           "render_forces_bytes", "render_forces_figure"]

#: Per solution, the (actuator 0..3, t_start, t_end) [s] spans where that actuator is at a force bound.
Saturated = Sequence[Sequence[tuple[int, float, float]]]

#: Plain text with Unicode subscripts: mathtext (``$f_1$``) would cost its parser's set-up, a tenth of a
#: second, in every process that draws the figure.
_LABELS = ("f₁ [N]", "f₂ [N]", "f₃ [N]", "f₄ [N m]")
_MOTOR_LABELS = tuple(f"$\\tau_{{m{i}}}$ [N m]" for i in range(1, 5))


_SATURATED = "tab:purple"


@dataclasses.dataclass(frozen=True)
class ForcesPhase:
    """One solution's part of the figure.

    mode : str                              its mode's name
    t : array, shape (N,) [s]
    F : array, shape (N, 4) [N, N, N, N m]
    outside : per actuator, the (t_start, t_end) [s] spans where its force is outside the bounds
    tm, envelope : array, shape (N, 4) [N m], or None   the motor torques and their limit E(w(t))
    """

    mode: str
    t: np.ndarray
    F: np.ndarray
    outside: tuple[tuple[tuple[float, float], ...], ...]
    tm: np.ndarray | None = None
    envelope: np.ndarray | None = None


@dataclasses.dataclass(frozen=True)
class ForcesFigure:
    """What the figure shows: the phases in order, the split's method and bounds (4,) [N, N, N, N m],
    the drives' rated torques (4,) [N m] (None: no motor column), the title and the saturated spans."""

    phases: tuple[ForcesPhase, ...]
    method: str
    fmin: tuple[float, ...]
    fmax: tuple[float, ...]
    rated: tuple[float, ...] | None = None
    title: str | None = None
    saturated: tuple[tuple[tuple[int, float, float], ...], ...] = ()


def _has_torques(solutions: Sequence[Any]) -> bool:
    """Every solution carries motor torques and speeds of one set of drives."""
    return bool(solutions) and all(getattr(s, "tm", None) is not None and getattr(s, "w", None) is not None
                                   and s.split.drives is not None for s in solutions)


def _outside(sol: Any, i: int) -> tuple[tuple[float, float], ...]:
    """Time spans [s] where actuator i's force is outside its bounds (the tolerance of the feasibility check)."""
    from ..distribution.split import FEAS_TOL
    from ..mechanism.solution import infeasible_spans

    f = sol.F[:, i]
    tol = FEAS_TOL * (1 + np.abs(f))
    return tuple(infeasible_spans(sol.t, (f >= sol.fmin[i] - tol) & (f <= sol.fmax[i] + tol)))


def forces_figure(solutions: Sequence[Any], *, title: str | None = None,
                  saturated: Saturated | None = None) -> ForcesFigure:
    """The :class:`ForcesFigure` of ``solutions`` (:class:`~rpm_casadi.ForceSolution`, in time order)."""
    motor = _has_torques(solutions)
    drives = solutions[0].split.drives if motor else None
    phases = tuple(ForcesPhase(
        mode=s.mode.name, t=np.asarray(s.t, dtype=float), F=np.asarray(s.F, dtype=float),
        outside=tuple(_outside(s, i) for i in range(4)),
        tm=np.asarray(s.tm, dtype=float) if motor else None,
        envelope=np.asarray(drives.envelope(s.w), dtype=float) if drives is not None else None)
        for s in solutions)
    first = solutions[0]
    return ForcesFigure(phases, str(first.method), tuple(float(v) for v in first.fmin),
                        tuple(float(v) for v in first.fmax),
                        rated=None if drives is None else tuple(float(v) for v in drives.rated), title=title,
                        saturated=tuple(tuple((int(i), float(a), float(b)) for i, a, b in spans)
                                        for spans in (saturated or ())))


def _shade_saturated(axes: Sequence[Axes], saturated: Saturated) -> None:
    """Shade each actuator's spans at a force bound in its panel (a line where a span is one instant)."""
    labelled = False
    for spans in saturated:
        for i, a, b in spans:
            _span(axes[i], a, b, _SATURATED, 0.15)
            if not labelled:
                axes[0].fill_between([], [], color=_SATURATED, alpha=0.15, lw=0, label="actuator at a force bound")
                labelled = True


def _span(ax: Axes, a: float, b: float, colour: str, alpha: float) -> None:
    """Shade [a, b] [s] (a line where the span is one sample)."""
    if b <= a:
        ax.axvline(a, color=colour, alpha=0.35, lw=1.0)
    else:
        ax.axvspan(a, b, color=colour, alpha=alpha, lw=0)


def _mark_switches(axes: Sequence[Axes], phases: Sequence[ForcesPhase]) -> None:
    """A dashed line at every mode switch (the boundary between consecutive phases), labelled in panel 1."""
    for a, b in zip(phases[:-1], phases[1:], strict=True):
        ts = b.t[0]
        for ax in axes:
            ax.axvline(ts, color="k", ls="--", lw=0.8)
        axes[0].annotate(f"switch {a.mode} → {b.mode}", (ts, 1.0), xycoords=("data", "axes fraction"),
                         xytext=(4, -12), textcoords="offset points", fontsize=8)


def _mark_bounds(axes: Sequence[Axes], data: ForcesFigure) -> None:
    """Force bounds (dotted) and, per actuator, the spans where its force is outside them (shaded)."""
    shaded = False
    for i, ax in enumerate(axes):
        for b in (data.fmin[i], data.fmax[i]):
            if abs(b) < float("inf"):
                first = i == 0 and b == data.fmin[0]
                ax.axhline(b, color="tab:red", ls=":", lw=1.0, label="bound" if first else None)
        for phase in data.phases:
            for a, b in phase.outside[i]:
                _span(ax, a, b, "tab:red", 0.12)
                if not shaded:
                    axes[0].fill_between([], [], color="tab:red", alpha=0.12, lw=0, label="outside the bounds")
                    shaded = True


_COLOURS = {"1R2T": "tab:blue", "2R1T": "tab:orange"}


def _motor_panels(axes: Sequence[Axes], data: ForcesFigure) -> None:
    """Per drive: tm_i(t), the limit +-envelope_i(|w_i(t)|) (red, dotted) and +-the rated torque (grey, dashed)."""
    assert data.rated is not None
    for i, ax in enumerate(axes):
        for k, phase in enumerate(data.phases):
            assert phase.tm is not None and phase.envelope is not None
            env = phase.envelope[:, i]
            first = i == 0 and k == 0
            ax.plot(phase.t, phase.tm[:, i], color=_COLOURS.get(phase.mode, "tab:green"))
            ax.plot(phase.t, env, color="tab:red", ls=":", lw=1.0, label="limit $\\pm E(w(t))$" if first else None)
            ax.plot(phase.t, -env, color="tab:red", ls=":", lw=1.0)
        for sign in (1.0, -1.0):
            ax.axhline(sign * data.rated[i], color="0.4", ls="--", lw=0.8,
                       label="rated" if i == 0 and sign > 0 else None)
        ax.set_ylabel(_MOTOR_LABELS[i])
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time t [s]")
    axes[0].set_title("motor torques", fontsize=10)
    axes[0].legend(loc="best", fontsize=8)


def _draw(data: ForcesFigure) -> Figure:
    maxes: Sequence[Axes] = ()
    if data.rated is not None:
        fig = new_figure(figsize=(13, 9))
        grid = fig.subplots(4, 2, sharex=True)
        # Fixed margins: the constrained layout measured every text and took half the drawing time.
        fig.subplots_adjust(left=0.07, right=0.985, bottom=0.06, top=0.93, wspace=0.2, hspace=0.12)
        axes, maxes = grid[:, 0], grid[:, 1]
        _motor_panels(maxes, data)
    else:
        fig = new_figure(figsize=(8, 9))
        axes = fig.subplots(4, 1, sharex=True)
        fig.subplots_adjust(left=0.11, right=0.975, bottom=0.06, top=0.93, hspace=0.12)
    seen = set()
    for phase in data.phases:
        for i, ax in enumerate(axes):
            ax.plot(phase.t, phase.F[:, i], color=_COLOURS.get(phase.mode, "tab:green"),
                    label=phase.mode if (i == 0 and phase.mode not in seen) else None)
        seen.add(phase.mode)
    _mark_switches([*axes, *maxes], data.phases)
    _mark_bounds(axes, data)
    _shade_saturated(axes, data.saturated)
    for ax, lab in zip(axes, _LABELS, strict=True):
        ax.set_ylabel(lab)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time t [s]")
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(data.title or f"Actuator forces along the motion (distribution: {data.method})")
    return fig


def _figure(solutions: Sequence[Any], title: str | None, saturated: Saturated | None = None) -> Figure:
    return _draw(forces_figure(solutions, title=title, saturated=saturated))


def render_forces_figure(data: ForcesFigure, path: str, *, fmt: str = "png") -> None:
    """Draw ``data`` straight into ``path`` in format ``fmt`` (not atomic)."""
    save_figure(_draw(data), path, fmt)


def render_forces_bytes(data: ForcesFigure, *, fmt: str = "png") -> bytes:
    """The figure of ``data`` as the bytes of a file of format ``fmt``."""
    return figure_bytes(_draw(data), fmt)


def render_forces(solutions: Sequence[Any], path: str, *, fmt: str = "png", title: str | None = None,
                  saturated: Saturated | None = None) -> None:
    """Draw the figure straight into ``path`` in format ``fmt`` (not atomic; see :func:`plot_forces`).

    ``saturated``: per solution, a list of (actuator 0..3, t_start, t_end) [s] spans where
    that actuator is at a force bound (:meth:`TimeOptimalMotion.saturated_spans`), shaded.
    """
    render_forces_figure(forces_figure(solutions, title=title, saturated=saturated), path, fmt=fmt)


def plot_forces(solutions: Sequence[Any], path: str | os.PathLike, *, title: str | None = None,
                saturated: Saturated | None = None) -> None:
    """Draw f1-f3 [N] and f4 [N m] against time, one panel per actuator, to ``path``.

    The file format follows the extension (png, pdf, svg); it is written whole.
    """
    write_figure(lambda tmp, fmt: render_forces(solutions, tmp, fmt=fmt, title=title, saturated=saturated), path)
