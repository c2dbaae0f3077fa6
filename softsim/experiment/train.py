"""Training the deterministic-learning (DL) model on trajectories: the glue to :mod:`learning`.

Normalisation (paper VI-B: all data to [-1.2, 1.2]):

* inputs Z = (l1, l2, theta) with fixed physical bounds: l1, l2 in ``[input_low_mm,
  input_high_mm]`` (the cable range, default 0-30 mm), theta in [-180, 180] deg;
* states x = (y1, y2, theta): y1, y2 with the training data's min/max, theta in [-180, 180] deg
  (:func:`learning.normalization.fit_state_normalizer`); the increments dx are learned in these
  normalised units, which is where the paper's error E (Table I) is measured.

Each training trajectory is learned by its own network (eqs 3, 4 and the weight average of eq 9)
and the weights are combined with eq 11 (:class:`learning.deterministic.DeterministicLearningRegressor`).
"""
from __future__ import annotations

import time

import numpy as np

from .config import LearningSection


def training_pairs(trajectories, state_normalizer):
    """Per trajectory: physical inputs Z (K, 3) and normalised increments dx (K, 3)."""
    pairs = []
    for traj in trajectories:
        Z, dX = traj.pairs()
        pairs.append((Z, state_normalizer.transform_increment(dX)))
    return pairs


def make_regressor(settings: LearningSection, input_low_mm: float = 0.0, input_high_mm: float = 30.0):
    """The DL estimator with the ``[learning]`` settings and the fixed input bounds."""
    from learning.deterministic import DeterministicLearningRegressor

    return DeterministicLearningRegressor(
        a=settings.a, alpha=settings.alpha, p=settings.p, ts=settings.ts, passes=settings.passes,
        lattice_low=settings.lattice_low, lattice_high=settings.lattice_high,
        lattice_spacing=settings.lattice_spacing, width=settings.eta if settings.eta > 0 else None,
        input_low=[input_low_mm, input_low_mm, -180.0], input_high=[input_high_mm, input_high_mm, 180.0],
        combine=settings.combination)


def train_dl(trajectories, settings: LearningSection, input_low_mm: float = 0.0,
             input_high_mm: float = 30.0):
    """Train the combined DL model.

    Parameters
    ----------
    trajectories : dict name -> learning.data.Trajectory, or a sequence of them
    settings : LearningSection
        ``[learning]`` of the experiment configuration.
    input_low_mm, input_high_mm : float
        Bounds of the cable pulls used to normalise l1, l2.

    Returns
    -------
    model : learning.model.DynamicsModel
        Predicts physical increments (mm, mm, deg); its ``state_normalizer`` is the one of E.
    info : dict
        ``wall_s``, ``pairs`` per trajectory, ``nodes`` and ``settings``.
    """
    from learning.normalization import fit_state_normalizer

    named = _named(trajectories)
    t0 = time.perf_counter()
    state_normalizer = fit_state_normalizer(list(named.values()))
    regressor = make_regressor(settings, input_low_mm, input_high_mm)
    regressor.fit_trajectories(training_pairs(named.values(), state_normalizer))
    model = regressor.to_model(state_normalizer)
    model.settings["trajectories"] = list(named)
    info = {"wall_s": time.perf_counter() - t0, "pairs": {n: t.n_steps for n, t in named.items()},
            "nodes": model.lattice.n_nodes, "settings": {k: _plain(v) for k, v in regressor.get_params().items()}}
    return model, info


def save_model(model, path):
    """Write the model (``.npz``: lattice, normalisers, weights, settings)."""
    from learning.model import save_model as _save

    return _save(model, path)


def load_model(path):
    """Read a model written by :func:`save_model`."""
    from learning.model import load_model as _load

    return _load(path)


def excitation_of(model, trajectory, lattice=None) -> np.ndarray:
    """Each node's maximum activation along ``trajectory`` (k_j of eq 11), shape (N,).

    ``lattice`` (default the model's) must span the same normalised box as the model's, whose
    input normaliser maps the trajectory's Z into it.
    """
    from learning.excitation import max_activation

    Z, _ = trajectory.pairs()
    return max_activation(lattice or model.lattice, model.normalise_inputs(Z), model.cutoff)


def coverage_of(model, trajectory, threshold: float, lattice=None) -> dict:
    """Coverage of the lattice (``whole``) and of its theta = 0 plane (``slice``) by ``trajectory``."""
    from learning.excitation import coverage

    lattice = lattice or model.lattice
    return coverage(excitation_of(model, trajectory, lattice), threshold, lattice, slice_axis=2, slice_value=0.0)


def _named(trajectories) -> dict:
    if isinstance(trajectories, dict):
        return dict(trajectories)
    named = {}
    for i, traj in enumerate(trajectories):
        name = str(traj.metadata.get("name") or f"trajectory-{i + 1}")
        named[name if name not in named else f"{name}-{i + 1}"] = traj
    return named


def _plain(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value
