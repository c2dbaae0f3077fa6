"""Training the deterministic-learning (DL) model on trajectories: the glue to :mod:`learning`.

Normalisation (paper VI-B: all data to [-1.2, 1.2]):

* inputs Z = (l1, l2, theta) with fixed physical bounds: l1, l2 in ``[input_low_mm,
  input_high_mm]`` of the configuration's ``[collection]`` table (the cable range, default
  0-30 mm), theta in [-180, 180] deg;
* states x = (y1, y2, theta): y1, y2 with the training data's min/max, theta in [-180, 180] deg
  (:func:`learning.normalization.fit_state_normalizer`); the increments dx are learned in these
  normalised units, which is where the paper's error E (Table I) is measured.

Each training trajectory is learned by its own network (eqs 3, 4 and the weight average of eq 9)
and the weights are combined with eq 11 (:class:`learning.deterministic.DeterministicLearningRegressor`).
"""
from __future__ import annotations

import time

import numpy as np


def training_pairs(trajectories, state_normalizer):
    """Per trajectory: physical inputs Z (K, 3) and normalised increments dx (K, 3)."""
    pairs = []
    for traj in trajectories:
        Z, dX = traj.pairs()
        pairs.append((Z, state_normalizer.transform_increment(dX)))
    return pairs


def make_dl_estimator(config):
    """The DL estimator of an experiment configuration: the one place it is built.

    The pipeline (``softsim experiment``), ``softsim train`` and ``softsim evaluate`` all train
    this estimator, so the same configuration gives the same model on every path.

    Parameters
    ----------
    config : ExperimentConfig
        ``[learning]`` gives the constants of eqs 3-4, the lattice and the combination of eq 11;
        ``[collection] input_low_mm, input_high_mm`` give the fixed bounds (mm) that normalise
        the cable pulls l1, l2 (theta: [-180, 180] deg).

    Returns
    -------
    learning.deterministic.DeterministicLearningRegressor
        Unfitted.
    """
    from learning.deterministic import DeterministicLearningRegressor

    if not (hasattr(config, "learning") and hasattr(config, "collection")):
        raise TypeError("the DL estimator is built from the whole ExperimentConfig (its [learning] and "
                        f"[collection] tables), got {type(config).__name__}")
    le, c = config.learning, config.collection
    return DeterministicLearningRegressor(
        a=le.a, alpha=le.alpha, p=le.p, ts=le.ts, passes=le.passes,
        lattice_low=le.lattice_low, lattice_high=le.lattice_high,
        lattice_spacing=le.lattice_spacing, width=le.eta if le.eta > 0 else None,
        input_low=[c.input_low_mm, c.input_low_mm, -180.0], input_high=[c.input_high_mm, c.input_high_mm, 180.0],
        combine=le.combination)


def train_dl(trajectories, config):
    """Train the combined DL model of ``config`` (:func:`make_dl_estimator`).

    Parameters
    ----------
    trajectories : dict name -> learning.data.Trajectory, or a sequence of them
    config : ExperimentConfig
        Its ``[learning]`` table and ``[collection]`` input bounds (see :func:`make_dl_estimator`).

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
    regressor = make_dl_estimator(config)
    regressor.fit_trajectories(training_pairs(named.values(), state_normalizer))
    model = regressor.to_model(state_normalizer)
    _record_data(model, named)
    info = {"wall_s": time.perf_counter() - t0, "pairs": {n: t.n_steps for n, t in named.items()},
            "nodes": model.lattice.n_nodes, "settings": {k: _plain(v) for k, v in regressor.get_params().items()}}
    return model, info


def make_dl_improved_estimator(config):
    """The improved DL estimator of a configuration (``DL_rls`` in the tables).

    :class:`learning.recursive.RLSDeterministicRegressorCV`: the RLS identifier on the lattice
    ``[learning] lattice_low:improved_lattice_spacing:lattice_high`` (the paper's 17^3 by
    default), the information-weighted combination of the trajectories, the width eta (from
    ``improved_eta_factors`` x the spacing) and the ridge (``improved_ridges``) chosen on held-out
    blocks of steps (``validation_fraction``, ``validation_block``). The inputs are normalised
    with the same fixed bounds as the faithful DL's (:func:`make_dl_estimator`).
    """
    from learning.recursive import RLSDeterministicRegressorCV

    le, c = config.learning, config.collection
    return RLSDeterministicRegressorCV(
        eta_factors=tuple(le.improved_eta_factors), ridges=tuple(le.improved_ridges),
        validation_fraction=le.validation_fraction, validation_block=le.validation_block, ts=le.ts,
        cutoff=le.improved_cutoff, lattice_low=le.lattice_low, lattice_high=le.lattice_high,
        lattice_spacing=le.improved_lattice_spacing,
        input_low=[c.input_low_mm, c.input_low_mm, -180.0], input_high=[c.input_high_mm, c.input_high_mm, 180.0])


def train_dl_improved(trajectories, config, state_normalizer=None):
    """Train the improved DL model of ``config`` (:func:`make_dl_improved_estimator`).

    Parameters
    ----------
    trajectories : dict name -> learning.data.Trajectory, or a sequence of them
    config : ExperimentConfig
    state_normalizer : Normalizer, optional
        The normaliser of the increments (default: fitted on the trajectories, as for the
        faithful DL, so both models are scored in the same units).

    Returns
    -------
    model : learning.model.DynamicsModel
    info : dict
        ``wall_s``, ``eta`` (chosen width, normalised units), ``ridge``, ``validation`` (every
        candidate's held-out score), ``nodes``.
    """
    from learning.normalization import fit_state_normalizer

    named = _named(trajectories)
    t0 = time.perf_counter()
    state_normalizer = state_normalizer or fit_state_normalizer(list(named.values()))
    regressor = make_dl_improved_estimator(config)
    regressor.fit_trajectories(training_pairs(named.values(), state_normalizer))
    model = regressor.to_model(state_normalizer)
    _record_data(model, named)
    info = {"wall_s": time.perf_counter() - t0, "eta": regressor.width_, "ridge": regressor.ridge_,
            "validation": regressor.validation_errors_, "nodes": model.lattice.n_nodes}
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


def trained_view(model) -> str | None:
    """The view (``"measured"`` or ``"truth"``, :data:`learning.data.VIEWS`) of the files ``model``
    was trained on, as :func:`train_dl` recorded it; None when not recorded (files without
    ground-truth columns, which are their own truth, or a model written before it was recorded)."""
    from learning.data import VIEWS

    view = (model.settings or {}).get("view")
    return view if view in VIEWS else None


def _record_data(model, named: dict) -> None:
    """Keep in the model's settings what it was trained on: the trajectories' names and, when the
    files had ground-truth columns, the view read of them (``softsim control`` reads ``--train``
    in the same view)."""
    model.settings["trajectories"] = list(named)
    views = {t.metadata.get("view") for t in named.values()} - {None}
    if len(views) == 1:
        model.settings["view"] = views.pop()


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
