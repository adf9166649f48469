"""Figure layout: legends inside the figure, clear of the data."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from rpm_casadi import ForceSplit, Mechanism  # noqa: E402
from rpm_casadi.plotting.phase import _figure as phase_figure  # noqa: E402
from rpm_casadi.topp import time_optimal  # noqa: E402
from rpm_casadi.trajectories import PAPER_POSES, SegmentPath  # noqa: E402


def legend_inside(fig):
    fig.canvas.draw()
    box, r = fig.bbox, fig.canvas.get_renderer()
    for leg in fig.legends:
        e = leg.get_window_extent(r)
        assert box.x0 <= e.x0 and e.x1 <= box.x1 and box.y0 <= e.y0 and e.y1 <= box.y1, (e, box)
        # and clear of every panel
        for ax in fig.axes:
            assert not e.overlaps(ax.get_window_extent(r)), (e, ax.get_window_extent(r))


@pytest.mark.parametrize("modes", [["1R2T"], ["1R2T", "2R1T"]])
def test_phase_legend_inside(modes):
    motions = []
    for name in modes:
        start, end = PAPER_POSES[name]
        motions.append(time_optimal(SegmentPath(start, end, mode=name), Mechanism(name),
                                    split=ForceSplit("exact", fmin=-3.0, fmax=3.0), grid=60))
    legend_inside(phase_figure(motions, None))


@pytest.mark.parametrize("modes", [["1R2T"], ["1R2T", "2R1T"]])
def test_capability_one_legend_under_the_panels(modes):
    from rpm_casadi import ForceSplit
    from rpm_casadi.force_capability import capability_map
    from rpm_casadi.plotting.capability import _figure as capability_figure

    fig = capability_figure([capability_map(m, split=ForceSplit(fmin=-2.6, fmax=2.6), grid=21) for m in modes], None)
    assert all(ax.get_legend() is None for ax in fig.axes)  # none over the data
    assert len(fig.legends) == 1
    legend_inside(fig)


def test_forces_outside_the_bounds_shaded_only_for_the_violating_actuator():
    from rpm_casadi import ForceSplit, solve_trajectory
    from rpm_casadi.plotting.forces import _figure as forces_figure
    from rpm_casadi.trajectories import paper_motion

    lo, hi = [-2.5, -2.5, -10.0, -10.0], [2.5, 2.5, 10.0, 10.0]
    sol = solve_trajectory("2R1T", paper_motion("2R1T", 0.5).sample(200), split=ForceSplit("exact", fmin=lo, fmax=hi))
    F = sol.F
    out = (F < np.array(lo) - 1e-6) | (F > np.array(hi) + 1e-6)
    assert out[:, 0].any() and not out[:, 2:].any()  # f1 (and f2) break their bounds, f3 and f4 not
    fig = forces_figure([sol], None)
    panels = [ax for ax in fig.axes if ax.get_ylabel()]
    shaded = [sum(p.get_facecolor()[:3] == matplotlib.colors.to_rgb("tab:red") for p in ax.patches) for ax in panels]
    assert shaded[0] > 0 and shaded[2] == 0 and shaded[3] == 0, shaded
    assert (shaded[1] > 0) == bool(out[:, 1].any())


def test_forces_figure_motor_torque_panels():
    """With drives on the split: a second column, per drive tm_i(t), the limit +-envelope(w_i(t)) (by hand: the
    peak torque up to the corner speed, falling linearly to 0 at the maximum speed) and +-the rated torque."""
    import dataclasses

    from rpm_casadi import solve_trajectory
    from rpm_casadi.drives import Drives, example_drives
    from rpm_casadi.plotting.forces import _figure as forces_figure
    from rpm_casadi.trajectories import paper_motion

    drives = Drives([dataclasses.replace(d, corner_speed=2.0, max_speed=120.0) for d in example_drives().drives])
    sol = solve_trajectory("1R2T", paper_motion("1R2T", 0.5).sample(100), split=ForceSplit("pinv", drives=drives),
                           compiled=False)
    fig = forces_figure([sol], None)
    motor = [ax for ax in fig.axes if ax.get_ylabel().startswith("$\\tau_{m")]
    assert len(fig.axes) == 8 and len(motor) == 4
    for i, ax in enumerate(motor):
        peak, wc, wmax, rated = 1.91, 2.0, 120.0, 0.64
        aw = np.abs(sol.w[:, i])
        env = np.where(aw <= wc, peak, peak * (wmax - aw) / (wmax - wc))
        ys = [np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()]
        same = [y for y in ys if y.shape == env.shape]
        assert any(np.allclose(y, sol.tm[:, i], rtol=0, atol=1e-15) for y in same)
        if i < 3:  # the sliders' speeds pass the corner: the limit moves
            assert env.min() < 0.9 * peak
        assert any(np.allclose(y, env, rtol=1e-12) for y in same)
        assert any(np.allclose(y, -env, rtol=1e-12) for y in same)
        flat = {round(float(y[0]), 12) for y in ys if y.shape == (2,) and y[0] == y[1]}
        assert {rated, -rated} <= flat, flat
