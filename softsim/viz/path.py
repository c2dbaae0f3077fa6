"""The robot's planar path and state time series (headless matplotlib).

States are ``(y1, y2, theta)`` rows: planar centre position in metres and heading in radians, the
robot state of the inchworm gait. The axes show millimetres (or ``units``) and degrees.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..units import length_scale, m_to_mm, rad_to_deg
from .surface import new_figure, save_figure

HEADING_ARROW_FRACTION = 0.08  #: heading arrow length as a fraction of the path's larger extent
LIMIT_MARGIN = 0.08  #: padding around the path (and arrow tips) as a fraction of its larger extent


def checked_states(states, name="states") -> np.ndarray:
    """``states`` as a finite float (K, 3) array of (y1 [m], y2 [m], theta [rad]), K >= 1."""
    s = np.asarray(states, dtype=float)
    if s.ndim != 2 or s.shape[1] != 3 or len(s) == 0:
        raise ValueError(f"{name} must have shape (K, 3) with rows (y1 [m], y2 [m], theta [rad]), got {s.shape}")
    if not np.all(np.isfinite(s)):
        raise ValueError(f"{name} contain {int(np.count_nonzero(~np.isfinite(s)))} non-finite entries")
    return s


def plot_path(states, *, ax=None, path=None, title=None, heading_every=1, units="mm",
              figsize=(6.4, 4.8), dpi=100) -> Figure:
    """Plot the planar path of the robot with heading arrows, start and end markers, equal aspect.

    Parameters
    ----------
    states : (K, 3) array
        Rows ``(y1 [m], y2 [m], theta [rad])``; theta is measured from the +y1 axis towards +y2.
    ax : matplotlib.axes.Axes, optional
        Draw into this (2-D) axes; a new figure otherwise.
    path : str or Path, optional
        Write a PNG of ``figsize * dpi`` pixels.
    heading_every : int
        Draw a heading arrow at every ``heading_every``-th state (and always at the last one).
    units : {"mm", "cm", "m"}
        Length unit of the axes.

    Returns
    -------
    matplotlib.figure.Figure
    """
    s = checked_states(states)
    if int(heading_every) < 1:
        raise ValueError(f"heading_every must be a positive integer, got {heading_every}")
    scale = length_scale(units)
    xy = s[:, :2] / scale
    theta = s[:, 2]

    if ax is None:
        fig = new_figure(figsize, dpi)
        ax = fig.add_subplot()
    else:
        fig = ax.figure

    lo, hi = xy.min(axis=0), xy.max(axis=0)
    extent = float((hi - lo).max())
    if extent == 0.0:  # a robot that never moved: size the arrows as 10 mm
        extent = 10.0 * 1e-3 / scale
    arrow = HEADING_ARROW_FRACTION * extent
    shown = np.unique(np.r_[np.arange(0, len(s), int(heading_every)), len(s) - 1])
    u, v = arrow * np.cos(theta[shown]), arrow * np.sin(theta[shown])

    ax.plot(xy[:, 0], xy[:, 1], "-", color="0.35", lw=1.2, label="path")
    ax.quiver(xy[shown, 0], xy[shown, 1], u, v, angles="xy", scale_units="xy", scale=1.0, color="tab:blue",
              width=0.004, label="heading")
    ax.plot(*xy[0], "o", color="tab:green", ms=8, label="start")
    ax.plot(*xy[-1], "s", color="tab:red", ms=8, label="end")

    tips = xy[shown] + np.column_stack([u, v])
    lo = np.minimum(lo, tips.min(axis=0)) - LIMIT_MARGIN * extent
    hi = np.maximum(hi, tips.max(axis=0)) + LIMIT_MARGIN * extent
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(f"y1 [{units}]")
    ax.set_ylabel(f"y2 [{units}]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    ax.set_title(title or f"path over {len(s)} states")
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_states(states, inputs=None, path=None, *, title=None, unwrap_heading=True,
                figsize=None, dpi=100) -> Figure:
    """Time series of the state per step: y1, y2 [mm], theta [deg] and optionally the inputs.

    Parameters
    ----------
    states : (K, 3) array
        Rows ``(y1 [m], y2 [m], theta [rad])``, one per gait step (read at the start of the step).
    inputs : (K, 2) or (K - 1, 2) array, optional
        Cable shortenings ``(l1, l2)`` in metres applied at each step, drawn as steps in mm.
    path : str or Path, optional
        Write a PNG of ``figsize * dpi`` pixels.
    unwrap_heading : bool
        Plot theta continuously (no jumps at +-180 deg); otherwise wrapped to (-180, 180].

    Returns
    -------
    matplotlib.figure.Figure
    """
    s = checked_states(states)
    k = np.arange(len(s))
    if inputs is not None:
        inputs = np.asarray(inputs, dtype=float)
        if inputs.ndim != 2 or inputs.shape[1] != 2 or len(inputs) not in (len(s), len(s) - 1) or len(inputs) == 0:
            raise ValueError(f"inputs must have shape ({len(s)}, 2) or ({len(s) - 1}, 2) with rows (l1 [m], l2 [m]), "
                             f"got {inputs.shape}")
        if not np.all(np.isfinite(inputs)):
            raise ValueError("inputs contain non-finite entries")
    rows = 3 if inputs is not None else 2
    fig = new_figure(figsize or (7.0, 2.2 * rows), dpi)
    axes = fig.subplots(rows, 1, sharex=True)

    y_mm = m_to_mm(s[:, :2])
    axes[0].plot(k, y_mm[:, 0], ".-", label="y1")
    axes[0].plot(k, y_mm[:, 1], ".-", label="y2")
    axes[0].set_ylabel("position [mm]")
    axes[0].legend(loc="best", fontsize="small")

    theta = np.unwrap(s[:, 2]) if unwrap_heading else s[:, 2]
    axes[1].plot(k, rad_to_deg(theta), ".-", color="tab:purple")
    axes[1].set_ylabel("θ [deg]" + (" (unwrapped)" if unwrap_heading else ""))

    if inputs is not None:
        l_mm = m_to_mm(inputs)
        steps = np.arange(len(l_mm) + 1)  # input k holds from step k to k + 1
        held = np.vstack([l_mm, l_mm[-1:]])
        axes[2].step(steps, held[:, 0], where="post", label="l1")
        axes[2].step(steps, held[:, 1], where="post", label="l2")
        axes[2].set_ylabel("input [mm]")
        axes[2].legend(loc="best", fontsize="small")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("step")
    # K + 1 states for K steps (the start, then one after each); with an input per state, one step per input
    n_steps = len(inputs) if inputs is not None else len(s) - 1
    axes[0].set_title(title or f"state over {n_steps} step{'' if n_steps == 1 else 's'}")
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig
