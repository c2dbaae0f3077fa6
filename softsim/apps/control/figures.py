"""The control run's figure (matplotlib, headless ``Agg``): executed paths against the reference.

Left: the reference path, its waypoints and each planner's executed positions (mm). Middle: a
zoom on the step where the planners' positions differ most (the box on the left), since on the
path's scale millimetre errors put every planner on top of the others. Right: each planner's
distance to its waypoint after every step (mm). The oracle is drawn wide and pale, so a planner
that makes its choices stays visible on top of it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .report import ORACLE


def plot_tracking(reference, runs: dict, path, dpi: int = 110, title: str = "") -> Path:
    """Draw the figure; ``runs`` maps planner name -> executed states (K+1, 3) mm/deg. Returns ``path``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax_zoom, ax_err) = plt.subplots(1, 3, figsize=(16.5, 5.0), gridspec_kw={"width_ratios": [1.25, 0.9, 1]})
    runs = {name: np.asarray(states, dtype=float) for name, states in runs.items()}
    for a in (ax, ax_zoom):
        a.plot(reference.curve[:, 0], reference.curve[:, 1], color="0.6", lw=3, alpha=0.6, label="reference path")
        a.plot(reference.waypoints[:, 0], reference.waypoints[:, 1], "o", color="0.45", ms=2.5 if a is ax else 6,
               label="waypoints")
    for i, (name, states) in enumerate(runs.items()):
        # the oracle wide and pale underneath: a planner that makes the same choices lies on it
        style = {"lw": 3.5, "alpha": 0.45, "ms": 6} if name == ORACLE else {"lw": 1.1, "ms": 4}
        color = f"C{i}"
        ax.plot(states[:, 0], states[:, 1], ".-", color=color, label=name, **style)
        ax_zoom.plot(states[:, 0], states[:, 1], ".-", color=color, label=name,
                     **{**style, "ms": 2.5 * style["ms"]})
        k = np.arange(1, len(states))
        w, _ = reference.target(k)
        ax_err.plot(k, np.linalg.norm(states[1:, :2] - w, axis=1), ".-", color=color, label=name, **style)
    start = reference.start_state
    ax.plot(*start[:2], "k*", ms=11, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("$y_1$ (mm)")
    ax.set_ylabel("$y_2$ (mm)")
    ax.set_title(title or f"closed-loop tracking: {reference.name}")
    ax.legend(fontsize=8, loc="best")
    k_zoom, (lo, hi) = zoom_window(reference, runs)
    ax_zoom.set_xlim(lo[0], hi[0])
    ax_zoom.set_ylim(lo[1], hi[1])
    ax_zoom.set_aspect("equal", adjustable="box")
    ax_zoom.set_xlabel("$y_1$ (mm)")
    ax_zoom.set_title(f"zoom on step {k_zoom}: the planners farthest apart\n(the box on the left, "
                      f"{hi[0] - lo[0]:.3g} mm wide)", fontsize=10)
    ax_zoom.grid(True, alpha=0.3)
    from matplotlib.patches import Rectangle
    ax.add_patch(Rectangle(lo, *(hi - lo), fill=False, edgecolor="k", lw=1.0, zorder=5))
    ax.annotate("zoom", (hi[0], hi[1]), xytext=(3, 3), textcoords="offset points", fontsize=8)
    ax_err.set_xlabel("step k")
    ax_err.set_ylabel("distance to waypoint k (mm)")
    ax_err.set_title("tracking error per step")
    ax_err.grid(True, alpha=0.3)
    ax_err.legend(fontsize=8)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


def zoom_window(reference, runs: dict) -> tuple[int, tuple[np.ndarray, np.ndarray]]:
    """The step k where the planners' positions (``runs``: name -> states (K+1, 3)) are farthest
    apart, and a square window (lower-left, upper-right corner, mm) around its waypoint holding
    every planner's position at k with a margin (at least a tenth of a waypoint spacing wide)."""
    steps = min(len(s) for s in runs.values()) - 1
    if steps < 1:
        k = 0
    else:
        positions = np.stack([s[1:steps + 1, :2] for s in runs.values()])      # (planners, K, 2)
        w, _ = reference.target(np.arange(1, steps + 1))
        spread = np.linalg.norm(positions.max(axis=0) - positions.min(axis=0), axis=1)
        spread = np.maximum(spread, np.linalg.norm(positions - w, axis=2).max(axis=0))
        k = 1 + int(np.argmax(spread))
    centre, _ = reference.target(k)
    points = np.array([s[min(k, len(s) - 1), :2] for s in runs.values()] + [centre])
    spacing = float(np.linalg.norm(np.diff(reference.waypoints, axis=0), axis=1).mean())
    half = max(1.3 * float(np.abs(points - centre).max()), 0.05 * spacing, 1e-3)
    return k, (centre - half, centre + half)
