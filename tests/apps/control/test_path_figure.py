"""The control figure (``path.png``): a planner whose path differs from another's by a millimetre
on a 100 mm path can be told apart (issue 30: on the path's scale all planners lay on top of each
other), in a zoom panel on the step where they are farthest apart."""
import matplotlib.pyplot as plt
import numpy as np
from learning.planning import circle_path

from softsim.apps.control.figures import plot_tracking, zoom_window


def runs_off_the_waypoints(reference, offsets_mm, worst_step=7):
    """Each planner on the waypoints, off by ``offset`` mm sideways, by 5 x that at ``worst_step``."""
    runs = {}
    for name, offset in offsets_mm.items():
        states = np.column_stack([reference.waypoints, reference.headings_deg])
        states[1:, 1] += offset
        states[worst_step, 1] += 4 * offset
        runs[name] = states
    return runs


def test_the_zoom_window_is_the_step_where_the_planners_are_farthest_apart_and_holds_them_all():
    reference = circle_path(50.0, spacing_mm=15.0)
    runs = runs_off_the_waypoints(reference, {"oracle": 0.0, "DL": 0.3, "GPR": -0.5})
    k, (lo, hi) = zoom_window(reference, runs)
    assert k == 7
    points = np.array([s[k, :2] for s in runs.values()])
    assert np.all(points >= lo) and np.all(points <= hi)
    assert hi[0] - lo[0] == hi[1] - lo[1] < 10.0  # square, and a zoom: the circle is 100 mm across


def test_path_png_has_the_zoom_panel_with_every_planner_and_the_box_on_the_path(tmp_path, monkeypatch):
    reference = circle_path(50.0, spacing_mm=15.0)
    runs = runs_off_the_waypoints(reference, {"oracle": 0.0, "DL": 0.3, "GPR": -0.5})
    figures = []
    monkeypatch.setattr(plt, "close", figures.append)  # keep the figure to look at it
    assert plot_tracking(reference, runs, tmp_path / "path.png").is_file()
    (fig,) = figures
    path_ax, zoom_ax, error_ax = fig.axes
    assert "zoom on step 7" in zoom_ax.get_title()
    assert {"oracle", "DL", "GPR"} <= {line.get_label() for line in zoom_ax.get_lines()}
    width = np.diff(zoom_ax.get_xlim())[0]
    assert width < 0.1 * np.ptp(reference.curve[:, 0])
    (box,) = path_ax.patches
    assert np.allclose(box.get_width(), width)
    assert error_ax.get_ylabel() == "distance to waypoint k (mm)"
    plt.close(fig)
