"""Step models for the planner: the learned DL model and the baselines, in mm and degrees.

A trained DL model (``softsim train``, :class:`learning.model.DynamicsModel`) predicts the
physical increment ``dx = f(l1, l2, theta)`` directly (its input normaliser maps Z to the lattice
box, its state normaliser scales the normalised increments back to mm and deg). A baseline of
Table I is fitted exactly as ``softsim evaluate`` fits it
(:func:`softsim.apps.experiment.evaluate.fit_baselines`, passed in by the caller): on the training pairs, inputs
normalised with the DL model's input normaliser, targets the increments normalised with its state
normaliser -- so its predictions are scaled back with that same normaliser here.
"""
from __future__ import annotations

import numpy as np


def dl_step_model(model):
    """Step model (:mod:`learning.planning`) of a :class:`learning.model.DynamicsModel`, evaluated
    with the separable lattice contraction (:func:`learning.planning.lattice_increment_model`)."""
    from learning.planning import increment_step_model, lattice_increment_model

    return increment_step_model(lattice_increment_model(model))


def baseline_step_models(model, train_trajectories: dict, names, fit_baselines, gpr_max_samples: int = 2000,
                         random_state: int = 0) -> tuple[dict, dict]:
    """Fit the named baselines on ``train_trajectories`` and wrap each as a step model.

    Parameters
    ----------
    fit_baselines : callable
        How the evaluation fits them: :func:`softsim.apps.experiment.evaluate.fit_baselines`
        (passed in, so that this package never imports the experiment, which runs it as a stage).

    Returns
    -------
    step_models : dict name -> step model
    fit_wall_s : dict name -> seconds
    """
    from learning.normalization import fit_state_normalizer
    from learning.planning import increment_step_model

    state_normalizer = model.state_normalizer or fit_state_normalizer(list(train_trajectories.values()))
    fitted, wall = fit_baselines(model, train_trajectories, list(names), state_normalizer,
                                 random_state=random_state, gpr_max_samples=gpr_max_samples)

    def wrap(estimator):
        def predict_increment(Z):
            dn = np.asarray(estimator.predict(model.normalise_inputs(Z)), dtype=float).reshape(-1, 3)
            return state_normalizer.inverse_transform_increment(dn)
        return increment_step_model(predict_increment)

    return {name: wrap(est) for name, est in fitted.items()}, wall
