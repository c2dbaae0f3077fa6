"""The experiment's figures (matplotlib, headless ``Agg`` backend), drawn from plain arrays.

* :func:`plot_excitation_maps` -- paper Figs 4-5: node excitation on the theta = 0 plane for a
  random-input and a map-tracking-input trajectory of equal length, coverage in the titles;
* :func:`plot_increments` -- paper Fig 6: actual vs predicted one-step increments;
* :func:`plot_rollout` -- open-loop rollout of the learned model vs the simulator;
* :func:`plot_paths` -- the robot's paths in the plane;
* :func:`plot_convergence` -- E vs passes and vs trajectory length, DL against its LS limit;
* :func:`plot_coverage_curves` -- coverage of the theta = 0 plane vs steps, per policy.

Every function takes physical units (mm, degrees), writes one PNG and returns its path.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

STATE_LABELS = (("theta", r"$\Delta\theta$ (deg)"), ("y1", r"$\Delta y_1$ (mm)"), ("y2", r"$\Delta y_2$ (mm)"))
STATE_COLUMNS = {"y1": 0, "y2": 1, "theta": 2}  # columns of a (y1, y2, theta) array


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path, dpi):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    _pyplot().close(fig)
    return path


def plot_excitation_maps(maps, lattice, threshold, path, dpi=120):
    """Excitation at theta = 0 side by side (paper Figs 4-5).

    Parameters
    ----------
    maps : sequence of (label, k, coverage)
        ``k`` the node excitations (N,), ``coverage`` the dict of
        :func:`learning.excitation.coverage` (``"slice"`` is shown in the title).
    lattice : learning.rbf.RBFLattice
    threshold : float
        Activation above which a node counts as excited.
    """
    from learning.excitation import plot_excitation_slice

    plt = _pyplot()
    fig, axes = plt.subplots(1, len(maps), figsize=(6.0 * len(maps), 4.8), squeeze=False, layout="constrained")
    for ax, (label, k, cov) in zip(axes[0], maps):
        plot_excitation_slice(k, lattice, threshold=threshold, ax=ax,
                              title=f"{label}\n{100 * cov['slice']:.0f}% of the θ = 0 map excited\n"
                                    f"({100 * cov['whole']:.0f}% of the whole lattice, k ≥ {threshold:g})")
        ax.set_xlabel("l1 (normalised)")
        ax.set_ylabel("l2 (normalised)")
    return _save(fig, path, dpi)


def plot_increments(actual, predicted, title, path, dpi=120):
    """Actual (dots) vs predicted (line) one-step increments per state (paper Fig 6).

    Parameters
    ----------
    actual, predicted : ndarray, shape (K, 3)
        Increments (dy1 mm, dy2 mm, dtheta deg) per step.
    """
    actual, predicted = np.asarray(actual, float), np.asarray(predicted, float)
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.0), sharex=True)
    steps = np.arange(actual.shape[0])
    for ax, (state, label) in zip(axes, STATE_LABELS):
        c = STATE_COLUMNS[state]
        ax.plot(steps, actual[:, c], "o", color="tab:blue", ms=3.5, label="simulator")
        ax.plot(steps, predicted[:, c], "-", color="tab:red", lw=1.3, label="DL model")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(title)
    axes[-1].set_xlabel("step k")
    return _save(fig, path, dpi)


def plot_rollout(simulated, rolled_out, title, path, dpi=120):
    """Open-loop rollout (inputs only) vs the simulated states.

    Parameters
    ----------
    simulated, rolled_out : ndarray, shape (K+1, 3)
        States (y1 mm, y2 mm, theta deg).
    """
    sim, roll = np.asarray(simulated, float), np.asarray(rolled_out, float)
    plt = _pyplot()
    fig, (ax_path, ax_theta) = plt.subplots(1, 2, figsize=(11, 4.4))
    ax_path.plot(sim[:, 0], sim[:, 1], "-", color="tab:blue", label="simulator")
    ax_path.plot(roll[:, 0], roll[:, 1], "--", color="tab:red", label="DL open-loop rollout")
    ax_path.plot(sim[0, 0], sim[0, 1], "ko", ms=4, label="start")
    ax_path.set_xlabel("y1 (mm)")
    ax_path.set_ylabel("y2 (mm)")
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.legend(fontsize=8)
    ax_path.grid(alpha=0.3)
    steps = np.arange(sim.shape[0])
    ax_theta.plot(steps, np.unwrap(sim[:, 2], period=360), "-", color="tab:blue", label="simulator")
    ax_theta.plot(steps, np.unwrap(roll[:, 2], period=360), "--", color="tab:red", label="rollout")
    ax_theta.set_xlabel("step k")
    ax_theta.set_ylabel("θ (deg, unwrapped)")
    ax_theta.grid(alpha=0.3)
    fig.suptitle(title)
    return _save(fig, path, dpi)


def plot_paths(paths, path, dpi=120):
    """The robot's centre in the plane for each trajectory.

    Parameters
    ----------
    paths : sequence of (label, states)
        ``states`` (K+1, 3) in mm, mm, deg; labels starting with ``train-map`` are drawn in one
        colour family, ``train-random`` in another, ``test`` in a third.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 6.0))
    families = {"train-map": plt.cm.Greens, "train-random": plt.cm.Oranges, "test": plt.cm.Blues}
    counts = {key: sum(label.startswith(key) for label, _ in paths) for key in families}
    seen = dict.fromkeys(families, 0)
    for label, states in paths:
        states = np.asarray(states, float)
        family = next((key for key in families if label.startswith(key)), None)
        if family is None:
            color = "0.4"
        else:
            seen[family] += 1
            color = families[family](0.45 + 0.5 * seen[family] / max(counts[family], 1))
        ax.plot(states[:, 0], states[:, 1], "-", lw=0.9, color=color, label=f"{label} ({len(states) - 1} steps)")
        ax.plot(states[0, 0], states[0, 1], "k.", ms=4)
    ax.set_xlabel("y1 (mm)")
    ax.set_ylabel("y2 (mm)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title("robot paths (centre of the body)")
    return _save(fig, path, dpi)


MODEL_STYLES = {"rls_same_lattice": ("RLS, DL's lattice (1 pass)", "tab:green", "--"),
                "ridge_rbf": ("ridge on RBF (DL's lattice)", "tab:gray", ":"),
                "DL_rls": ("improved DL (RLS, validated η and ridge)", "tab:purple", "-.")}


def plot_convergence(study, path, title="", dpi=120):
    """Two panels: E vs passes (faithful DL, with the one-pass limits as lines) and E vs steps.

    Parameters
    ----------
    study : dict
        :func:`softsim.apps.experiment.convergence.convergence_study`.
    """
    plt = _pyplot()
    fig, (ax_p, ax_n) = plt.subplots(1, 2, figsize=(12, 4.6), layout="constrained")
    passes = study["passes"]
    ax_p.plot(passes["passes"], [e["mean"] for e in passes["dl"]], "o-", color="tab:red",
              label="faithful DL (eqs 3/4/9/11)")
    for name, lim in study["limits"].items():
        label, color, style = MODEL_STYLES.get(name, (name, "k", "--"))
        ax_p.axhline(lim["E"]["mean"], color=color, ls=style, label=f"{label}: {lim['wall_s']:.2g} s")
    ax_p.set_xscale("log")
    ax_p.set_yscale("log")
    ax_p.set_xlabel("passes over each training trajectory")
    ax_p.set_ylabel("E on the test pairs (normalised, mean of 3 states)")
    ax_p.set_title(f"E vs passes (DL: {passes['dl_wall_s'][-1]:.2g} s for {passes['passes'][-1]})")
    ax_p.grid(alpha=0.3, which="both")
    ax_p.legend(fontsize=7)
    length = study["length"]
    for name in ["DL", *study["limits"]]:
        if name not in length:
            continue
        label, color, style = MODEL_STYLES.get(name, ("faithful DL", "tab:red", "-"))
        ax_n.plot(length["steps"], [e["mean"] for e in length[name]], marker="o", color=color, ls=style, label=label)
    ax_n.set_xscale("log")
    ax_n.set_yscale("log")
    ax_n.set_xlabel("steps per training trajectory")
    ax_n.set_title("E vs trajectory length")
    ax_n.grid(alpha=0.3, which="both")
    ax_n.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return _save(fig, path, dpi)


def plot_coverage_curves(curves, threshold, path, title="", dpi=120):
    """Coverage of the theta = 0 plane vs steps; one line per trajectory, each its own colour and
    line style (a policy's trajectories in shades of its colour, see :func:`coverage_line_styles`).

    Parameters
    ----------
    curves : dict label -> {"policy", "steps", "slice"} or {"steps", "slice_mean", "slice_min", "slice_max"}
        One trajectory's curve, or a multi-seed band (:func:`softsim.apps.experiment.coverage.coverage_study`).
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.6), layout="constrained")
    styles = coverage_line_styles(curves)
    for label, c in curves.items():
        color, linestyle = styles[label]
        if "slice_mean" in c:
            ax.plot(c["steps"], 100 * np.asarray(c["slice_mean"]), linestyle=linestyle, color=color,
                    label=f"{label} (mean of {len(c['slice'])} seeds)" if len(c["slice"]) > 1 else f"{label} (1 seed)")
            ax.fill_between(c["steps"], 100 * np.asarray(c["slice_min"]), 100 * np.asarray(c["slice_max"]),
                            color=color, alpha=0.2)
        else:
            ax.plot(c["steps"], 100 * np.asarray(c["slice"]), linestyle=linestyle, color=color, label=label)
    ax.set_xlabel("steps")
    ax.set_ylabel(f"θ = 0 plane excited (%), k ≥ {threshold:g}")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(title or "coverage of the θ = 0 plane vs steps")
    return _save(fig, path, dpi)


def coverage_line_styles(curves) -> dict:
    """label -> (RGBA colour, line style) of each coverage curve, all distinct: a policy's curves
    in shades of its colour map (random: oranges, map-tracking: greens), dark to light, with
    their own line style; curves of no known policy take the tab10 colours."""
    plt = _pyplot()
    from .policies import POLICIES

    maps = dict(zip(POLICIES, ("Oranges", "Greens")))
    linestyles = ("-", "--", "-.", ":")
    by_policy: dict = {}
    for label, c in curves.items():
        by_policy.setdefault(c.get("policy") if c.get("policy") in maps else None, []).append(label)
    styles = {}
    for policy, labels in by_policy.items():
        for j, label in enumerate(labels):
            if policy is None:
                color = plt.cm.tab10(list(curves).index(label) % 10)
            else:
                shade = 0.85 - 0.45 * j / max(1, len(labels) - 1)  # darkest first
                color = plt.get_cmap(maps[policy])(shade)
            styles[label] = (tuple(float(v) for v in color), linestyles[j % len(linestyles)])
    return styles


def make_figures(model, train_trajectories: dict, test_trajectories: dict, config, out_dir,
                 predictions: dict | None = None) -> dict:
    """All figures of the experiment into ``out_dir``.

    Returns
    -------
    dict
        key -> ``{"path", "title"}`` for ``excitation`` (a random and a map-tracking training
        trajectory: the first of each), ``increments`` (shortest test trajectory), ``rollout``
        (shortest test trajectory with at least 20 steps, else the shortest) and ``paths``.
    """
    from .plan import coverage_lattice
    from .train import coverage_of, excitation_of

    out, dpi = Path(out_dir), config.figures.dpi
    threshold = config.learning.coverage_threshold
    lattice = coverage_lattice(config)
    figures = {}
    by_policy = {}
    for name, traj in train_trajectories.items():
        by_policy.setdefault(traj.metadata.get("policy"), (name, traj))
    if "random" in by_policy and "map-tracking" in by_policy:
        maps = []
        for policy, label in (("random", "random input"), ("map-tracking", "map-tracking input")):
            name, traj = by_policy[policy]
            maps.append((f"{label}: {name}, {traj.n_steps} steps", excitation_of(model, traj, lattice),
                         coverage_of(model, traj, threshold, lattice)))
        figures["excitation"] = {"path": plot_excitation_maps(maps, lattice, threshold,
                                                              out / "excitation_theta0.png", dpi),
                                 "title": "Excitation of the RBF nodes at θ = 0 (paper Figs 4-5)"}
    if test_trajectories:
        shortest = min(test_trajectories, key=lambda n: test_trajectories[n].n_steps)
        traj = test_trajectories[shortest]
        Z, dX = traj.pairs()
        predicted = (predictions or {}).get(shortest)
        predicted = model.predict_increment(Z) if predicted is None else predicted
        figures["increments"] = {
            "path": plot_increments(dX, predicted, f"{shortest} ({traj.n_steps} steps): actual vs DL increments",
                                    out / "increments_shortest_test.png", dpi),
            "title": f"Actual vs predicted increments on the shortest test trajectory, {shortest} (paper Fig 6)"}
        long_enough = [n for n, t in test_trajectories.items() if t.n_steps >= 20]
        chosen = min(long_enough, key=lambda n: test_trajectories[n].n_steps) if long_enough else shortest
        traj = test_trajectories[chosen]
        rolled = model.rollout(traj.states[0], traj.inputs)
        figures["rollout"] = {
            "path": plot_rollout(traj.states, rolled, f"{chosen}: open-loop rollout of the DL model vs the simulator",
                                 out / "rollout.png", dpi),
            "title": f"Open-loop rollout of the learned model vs the simulator ({chosen}, {traj.n_steps} steps)"}
    paths = [(n, t.states) for n, t in {**train_trajectories, **test_trajectories}.items()]
    figures["paths"] = {"path": plot_paths(paths, out / "paths.png", dpi), "title": "The robot's paths"}
    return figures
