"""plot_path and plot_states: the planar path with headings and the state time series, in mm / deg."""
import numpy as np
import pytest
from matplotlib.quiver import Quiver

from softsim.viz import plot_path, plot_states

# a curving walk: 12 steps of 4 mm with the heading turning 8 degrees per step
_theta = np.deg2rad(8.0) * np.arange(12)
WALK = np.column_stack([np.r_[0.0, np.cumsum(0.004 * np.cos(_theta[:-1]))],
                        np.r_[0.0, np.cumsum(0.004 * np.sin(_theta[:-1]))], _theta])


def quiver_of(ax):
    (q,) = [c for c in ax.collections if isinstance(c, Quiver)]
    return q


def test_path_png_of_the_figure_size(tmp_path, read_frames, assert_not_blank):
    out = tmp_path / "path.png"
    plot_path(WALK, path=out, figsize=(5.0, 5.0), dpi=50)
    (image,) = read_frames(out)
    assert image.shape == (250, 250, 3)
    assert_not_blank(image)


@pytest.mark.parametrize("units, scale", [("mm", 1e3), ("m", 1.0)])
def test_axis_limits_contain_every_point(units, scale):
    fig = plot_path(WALK, units=units)
    fig.canvas.draw()
    ax = fig.axes[0]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    xy = WALK[:, :2] * scale
    assert x0 < xy[:, 0].min() and xy[:, 0].max() < x1
    assert y0 < xy[:, 1].min() and xy[:, 1].max() < y1
    assert ax.get_xlabel() == f"y1 [{units}]"


def test_path_is_drawn_in_mm_with_equal_aspect():
    ax = plot_path(WALK).axes[0]
    line = ax.lines[0]
    np.testing.assert_allclose(line.get_xdata(), WALK[:, 0] * 1e3)
    np.testing.assert_allclose(line.get_ydata(), WALK[:, 1] * 1e3)
    assert ax.get_aspect() == 1.0


def test_heading_arrows_point_along_theta():
    ax = plot_path(WALK, heading_every=1).axes[0]
    q = quiver_of(ax)
    np.testing.assert_allclose(np.arctan2(q.V, q.U), WALK[:, 2], atol=1e-12)
    np.testing.assert_allclose(q.get_offsets(), WALK[:, :2] * 1e3)


def test_heading_every_thins_the_arrows_but_keeps_the_last():
    q = quiver_of(plot_path(WALK, heading_every=5).axes[0])
    np.testing.assert_allclose(q.get_offsets(), WALK[[0, 5, 10, 11], :2] * 1e3)


def test_start_and_end_markers():
    ax = plot_path(WALK).axes[0]
    markers = {line.get_label(): (line.get_xdata()[0], line.get_ydata()[0]) for line in ax.lines[1:]}
    np.testing.assert_allclose(markers["start"], WALK[0, :2] * 1e3)
    np.testing.assert_allclose(markers["end"], WALK[-1, :2] * 1e3)


def test_a_single_state_still_plots():
    fig = plot_path(WALK[:1])
    fig.canvas.draw()
    x0, x1 = fig.axes[0].get_xlim()
    assert x0 < 0.0 < x1


@pytest.mark.parametrize("states, match", [(np.zeros((4, 2)), r"\(K, 3\)"), (np.zeros((0, 3)), r"\(K, 3\)")])
def test_path_rejects_bad_states(states, match):
    with pytest.raises(ValueError, match=match):
        plot_path(states)


def test_path_rejects_non_finite_states():
    states = WALK.copy()
    states[2, 2] = np.inf
    with pytest.raises(ValueError, match="non-finite"):
        plot_path(states)


def test_states_plot_in_mm_and_degrees(tmp_path, read_frames):
    inputs = np.column_stack([np.linspace(0.0, 0.03, 11), np.full(11, 0.01)])
    out = tmp_path / "states.png"
    fig = plot_states(WALK, inputs, path=out)
    positions, heading, actuation = fig.axes
    np.testing.assert_allclose(positions.lines[0].get_ydata(), WALK[:, 0] * 1e3)
    np.testing.assert_allclose(positions.lines[1].get_ydata(), WALK[:, 1] * 1e3)
    np.testing.assert_allclose(heading.lines[0].get_ydata(), np.rad2deg(WALK[:, 2]))
    assert np.max(actuation.lines[0].get_ydata()) == pytest.approx(30.0)
    (image,) = read_frames(out)
    assert image.shape[:2] == (int(round(fig.get_figheight() * fig.dpi)), int(round(fig.get_figwidth() * fig.dpi)))


def test_states_without_inputs_have_two_panels():
    assert len(plot_states(WALK).axes) == 2


def test_states_unwrap_the_heading_across_180_degrees():
    states = np.zeros((3, 3))
    states[:, 2] = np.deg2rad([170.0, -170.0, -150.0])  # turning left through 180
    np.testing.assert_allclose(plot_states(states).axes[1].lines[0].get_ydata(), [170.0, 190.0, 210.0])
    np.testing.assert_allclose(plot_states(states, unwrap_heading=False).axes[1].lines[0].get_ydata(),
                               [170.0, -170.0, -150.0])


def test_states_reject_inputs_of_the_wrong_length():
    with pytest.raises(ValueError, match="inputs must have shape"):
        plot_states(WALK, np.zeros((3, 2)))


def test_states_title_counts_steps_not_states():
    """Issue 30: ``--steps 4`` (5 states: the start and one after each step) said "state over 5 steps"."""
    states = WALK[:5]
    assert plot_states(states).axes[0].get_title() == "state over 4 steps"
    assert plot_states(states, np.full((4, 2), 0.01)).axes[0].get_title() == "state over 4 steps"
    assert plot_states(states, np.full((5, 2), 0.01)).axes[0].get_title() == "state over 5 steps"  # an input per state
    assert plot_states(WALK[:2]).axes[0].get_title() == "state over 1 step"
