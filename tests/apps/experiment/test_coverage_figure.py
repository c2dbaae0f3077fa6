"""The experiment's figures: every line of a figure can be told apart (issue 30: in
``coverage_curves.png`` four lines shared two colours)."""
import numpy as np
import pytest
from matplotlib.colors import to_rgba

from softsim.apps.experiment import figures


@pytest.fixture
def drawn(monkeypatch):
    """The figures the plot functions save, kept open for inspection (the PNG is written too)."""
    kept = []
    save = figures._save

    def keep(fig, path, dpi):
        kept.append([(line.get_label(), to_rgba(line.get_color()), line.get_linestyle()) for ax in fig.axes
                     for line in ax.get_lines()])
        return save(fig, path, dpi)

    monkeypatch.setattr(figures, "_save", keep)
    return kept


def test_every_coverage_curve_has_its_own_colour_and_style_a_policy_keeps_its_hue(drawn, tmp_path):
    steps = np.arange(0, 201, 20)
    curves = {f"train_{policy}_{k:02d}": {"policy": policy, "steps": steps, "slice": 1 - np.exp(-steps / (50 + k))}
              for policy in ("random", "map-tracking") for k in range(2)}
    curves["other"] = {"policy": None, "steps": steps, "slice": steps / 200}
    assert figures.plot_coverage_curves(curves, 0.1, tmp_path / "c.png").is_file()
    (lines,) = drawn
    assert [label for label, _, _ in lines] == list(curves)
    assert len({(tuple(np.round(color, 6)), style) for _, color, style in lines}) == len(lines)
    assert len({tuple(np.round(color, 6)) for _, color, _ in lines}) == len(lines), "two lines share a colour"
    red_minus_green = {label: color[0] - color[1] for label, color, _ in lines}
    assert all(red_minus_green[f"train_random_{k:02d}"] > 0.2 for k in range(2))        # oranges
    assert all(red_minus_green[f"train_map-tracking_{k:02d}"] < -0.1 for k in range(2))  # greens
