"""The control run's figure (matplotlib, headless ``Agg``): executed paths against the reference.

Left: the reference path, its waypoints and each planner's executed positions (mm). Right: each
planner's distance to its waypoint after every step (mm). The oracle is drawn wide and pale, so a
planner that makes its choices stays visible on top of it.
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

    fig, (ax, ax_err) = plt.subplots(1, 2, figsize=(11.5, 5.0), gridspec_kw={"width_ratios": [1.25, 1]})
    ax.plot(reference.curve[:, 0], reference.curve[:, 1], color="0.6", lw=3, alpha=0.6, label="reference path")
    ax.plot(reference.waypoints[:, 0], reference.waypoints[:, 1], "o", color="0.45", ms=2.5, label="waypoints")
    for i, (name, states) in enumerate(runs.items()):
        states = np.asarray(states, dtype=float)
        # the oracle wide and pale underneath: a planner that makes the same choices lies on it
        style = {"lw": 3.5, "alpha": 0.45, "ms": 6} if name == ORACLE else {"lw": 1.1, "ms": 4}
        color = f"C{i}"
        ax.plot(states[:, 0], states[:, 1], ".-", color=color, label=name, **style)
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
