"""Scoring the DL model and the baselines on test trajectories: Table I.

All models see the same data: inputs Z = (l1, l2, theta) normalised with the DL model's input
normaliser, targets the one-step increments normalised with its state normaliser. The baselines
(:func:`learning.baselines.make_baselines`) are fitted on all training pairs stacked; the
``ridge_rbf`` baseline gets the DL lattice. For every test trajectory and state the paper's error

    E = sqrt( sum_k (f_hat(Z[k]) - (x[k+1] - x[k]))^2 / K )

is computed in normalised units (``table1``) and in mm / degrees (``table1_physical``); the DL
model is also rolled out open-loop from the first state with the inputs only.
"""
from __future__ import annotations

import time
import warnings

import numpy as np
from sklearn.exceptions import ConvergenceWarning

from .table import STATE_ORDER, write_table

STATE_COLUMN = {"y1": 0, "y2": 1, "theta": 2}


def fit_baselines(model, train_trajectories, names, state_normalizer=None,
                  random_state: int = 0, gpr_max_samples: int = 2000) -> tuple[dict, dict]:
    """Fit the named baselines on the stacked training pairs; returns (estimators, wall_s).

    Inputs are normalised with the model's input normaliser, targets with ``state_normalizer``
    (default: the model's, else one fitted on the training trajectories).
    """
    from learning.baselines import make_baselines

    state_normalizer = state_normalizer or _state_normalizer(model, train_trajectories)
    all_baselines = make_baselines(random_state=random_state)
    X, Y = _stacked(model, train_trajectories.values(), state_normalizer)
    fitted, wall = {}, {}
    for name in names:
        est = all_baselines[name]
        if name == "gpr":
            est.set_params(estimator__max_samples=int(gpr_max_samples))
        if name == "ridge_rbf":
            lat = model.lattice
            est.set_params(normalize=False, lattice_low=float(lat.low[0]), lattice_high=float(lat.high[0]),
                           lattice_spacing=float(lat.spacing[0]), width=lat.width, cutoff=model.cutoff)
        t0 = time.perf_counter()
        with warnings.catch_warnings():  # sklearn's optimiser notes (GPR bounds, SVR iterations)
            warnings.simplefilter("ignore", ConvergenceWarning)
            fitted[name] = est.fit(X, Y)
        wall[name] = time.perf_counter() - t0
    return fitted, wall


def evaluate(model, train_trajectories: dict, test_trajectories: dict, baselines,
             gpr_max_samples: int = 2000, extra_models: dict | None = None) -> dict:
    """Table I for ``model`` and the named baselines.

    Parameters
    ----------
    model : learning.model.DynamicsModel
        The combined DL model (its normalisers define the normalised units).
    train_trajectories, test_trajectories : dict name -> learning.data.Trajectory
    baselines : sequence of str
        Names from :data:`learning.baselines.BASELINE_NAMES`.
    gpr_max_samples : int
        Training pairs the Gaussian process is fitted on at most (seeded subset).
    extra_models : dict name -> DynamicsModel, optional
        Further trained models scored beside DL (e.g. ``"DL_rls"``, the improved DL); each
        predicts physical increments and is scored in the same normalised units.

    Returns
    -------
    dict
        ``table1`` and ``table1_physical`` (rows, see :mod:`softsim.apps.experiment.table`),
        ``rollout`` (per test trajectory), ``wall_s`` (fit time per baseline),
        ``predictions`` (name -> (K, 3) physical DL increments, for the figures).
    """
    state_norm = _state_normalizer(model, train_trajectories)
    fitted, wall = fit_baselines(model, train_trajectories, list(baselines), state_norm,
                                 gpr_max_samples=gpr_max_samples)
    table, physical, rollouts, predictions = [], [], [], {}
    for name, traj in test_trajectories.items():
        Z, dX = traj.pairs()
        Zn = model.normalise_inputs(Z)
        truth_n = state_norm.transform_increment(dX)
        dl_physical = model.predict_increment(Z)
        predictions[name] = dl_physical
        preds_n = {"DL": state_norm.transform_increment(dl_physical)}
        for extra, m in (extra_models or {}).items():
            preds_n[extra] = state_norm.transform_increment(m.predict_increment(Z))
        for b, est in fitted.items():
            preds_n[b] = np.asarray(est.predict(Zn), dtype=float).reshape(-1, 3)
        errors_n = {m: _paper_error(p, truth_n) for m, p in preds_n.items()}
        errors_phys = {m: _paper_error(state_norm.inverse_transform_increment(p), dX) for m, p in preds_n.items()}
        for state in STATE_ORDER:
            c = STATE_COLUMN[state]
            base = {"trajectory": name, "steps": traj.n_steps, "state": state}
            table.append({**base, **{m: float(e[c]) for m, e in errors_n.items()}})
            physical.append({**base, **{m: float(e[c]) for m, e in errors_phys.items()}})
        rollouts.append(_rollout_summary(model, name, traj))
    return {"table1": table, "table1_physical": physical, "rollout": rollouts, "wall_s": wall,
            "predictions": predictions}


def write_tables(evaluation: dict, out_dir, suffix: str = "", regime: str = "") -> dict:
    """``table1{suffix}.csv``/``.md`` (normalised) and ``table1{suffix}_physical.csv``/``.md`` (mm, deg)."""
    what = f" ({regime} data)" if regime else ""
    paths = write_table(evaluation["table1"], out_dir, f"table1{suffix}",
                        f"Table I{what}: error E of the one-step increment per test trajectory and state "
                        "(normalised units; lowest per row in bold)")
    phys = write_table(evaluation["table1_physical"], out_dir, f"table1{suffix}_physical",
                       f"Table I{what} in physical units: E in mm (y1, y2) and degrees (θ)")
    return {"table1": paths, "table1_physical": phys}


def _rollout_summary(model, name, traj) -> dict:
    from learning.metrics import rollout_error

    rolled = model.rollout(traj.states[0], traj.inputs)
    err = rollout_error(rolled, traj.states)
    return {"trajectory": name, "steps": traj.n_steps, "final_position_error_mm": err["final_position_error_mm"],
            "final_theta_error_deg": err["final_theta_error_deg"], "rms_position_error_mm": err["position_rmse_mm"],
            "rms_theta_error_deg": err["theta_rmse_deg"]}


def _state_normalizer(model, train_trajectories):
    if model.state_normalizer is not None:
        return model.state_normalizer
    from learning.normalization import fit_state_normalizer

    return fit_state_normalizer(list(train_trajectories.values()))


def _stacked(model, trajectories, state_normalizer):
    Xs, Ys = [], []
    for traj in trajectories:
        Z, dX = traj.pairs()
        Xs.append(model.normalise_inputs(Z))
        Ys.append(state_normalizer.transform_increment(dX))
    return np.concatenate(Xs), np.concatenate(Ys)


def _paper_error(pred, truth):
    from learning.metrics import paper_error

    return np.atleast_1d(paper_error(pred, truth))
