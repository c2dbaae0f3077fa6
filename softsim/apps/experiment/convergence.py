"""Convergence of the DL models against their least-squares limit: E vs passes and vs data.

On an experiment's training and test trajectories (one regime), in Table I's normalised units
(E = RMS one-step increment error, averaged over the three states, on all test pairs):

* **E vs passes**: the faithful DL (NLMS law of eq 4, eq 9 average, eq 11 combination) after
  1, 2, 5, ... passes, run as one continued recursion (P passes, then Q more from the final
  weights: exactly the weights of P + Q passes); beside it the RLS identifier on the same
  lattice (one pass: its least-squares limit with the information-weighted combination), ridge
  on the same RBF features (the baseline, all trajectories stacked), and the improved DL
  (``DL_rls``: the paper's lattice, eta and ridge chosen on held-out steps).
* **E vs trajectory length**: the same models trained on the first n steps of every training
  trajectory (the faithful DL with the configured passes; the improved DL with the width and
  ridge chosen on all the data).

Each fit's wall time is recorded (the cost side of the comparison).
"""
from __future__ import annotations

import time

import numpy as np

#: Pass counts of the E-vs-passes curve (those up to ``[learning] passes`` are used).
PASS_GRID = (1, 2, 5, 10, 20, 50, 100, 200, 300, 500, 1000)
#: Fractions of every training trajectory of the E-vs-length curve.
LENGTH_FRACTIONS = (0.125, 0.25, 0.5, 1.0)


def _error(predict, Z_test, dX_test) -> dict:
    e = np.sqrt(np.mean((predict(Z_test) - dX_test) ** 2, axis=0))
    return {"mean": float(np.mean(e)), "y1": float(e[0]), "y2": float(e[1]), "theta": float(e[2])}


def convergence_study(train: dict, test: dict, config, state_normalizer, improved=None,
                      pass_grid=PASS_GRID, fractions=LENGTH_FRACTIONS) -> dict:
    """E vs passes and vs trajectory length (see the module docstring).

    Parameters
    ----------
    train, test : dict name -> learning.data.Trajectory
    config : ExperimentConfig
    state_normalizer : Normalizer
        Of the increments (the faithful DL model's), defining the normalised units.
    improved : dict, optional
        ``{"eta": width, "ridge": ridge}`` chosen for the improved DL (its training info); without
        it the improved DL is left out.

    Returns
    -------
    dict
        ``passes`` {"passes", "dl", "dl_wall_s"}, ``limits`` {model: {"E", "wall_s"}},
        ``length`` {"steps", model: [E...], "wall_s": {model: [...]}}.
    """
    from learning.baselines import RBFRidgeRegressor
    from learning.combination import combine_weights
    from learning.deterministic import DLSettings, train_trajectories
    from learning.recursive import RLSDeterministicRegressor

    from .train import make_dl_estimator, training_pairs

    le = config.learning
    pairs = training_pairs(train.values(), state_normalizer)
    Zt, dXt = zip(*(t.pairs() for t in test.values()))
    Z_test, dX_test = np.concatenate(Zt), state_normalizer.transform_increment(np.concatenate(dXt))

    dl = make_dl_estimator(config).set_params(passes=1)
    dl.fit_trajectories(pairs)                       # lattice, input normaliser, excitations
    lattice, norm, cutoff, ts = dl.lattice_, dl.normalizer_, dl.cutoff, dl.ts
    normed = [(norm.transform(Z), dX) for Z, dX in pairs]
    Zn_test = norm.transform(Z_test)

    def dl_error(W):
        return _error(lambda Zn: ts * lattice.evaluate(W, Zn, cutoff), Zn_test, dX_test)

    grid = [p for p in pass_grid if p <= le.passes] or [le.passes]
    if grid[-1] != le.passes:
        grid.append(le.passes)
    curve, walls, done, finals = [], [], 0, None
    t_total = 0.0
    base = dl._settings()
    for target in grid:
        t0 = time.perf_counter()
        settings = DLSettings(base.a, base.alpha, base.p, base.ts, target - done, None, base.cutoff)
        wbars, finals = train_trajectories(normed, lattice, settings, W0=finals, return_final=True)
        W = wbars[0] if len(wbars) == 1 else combine_weights(wbars, dl.excitations_list_, dl.combine)
        t_total += time.perf_counter() - t0
        done = target
        curve.append(dl_error(W))
        walls.append(t_total)

    lattice_kw = dict(lattice_low=le.lattice_low, lattice_high=le.lattice_high,
                      lattice_spacing=le.lattice_spacing, width=lattice.width, cutoff=cutoff)
    inputs = dict(input_low=list(norm.low), input_high=list(norm.high))

    def fit_limits(trajectory_pairs):
        out = {}
        t0 = time.perf_counter()
        rls = RLSDeterministicRegressor(ridge=1e-3, ts=ts, **lattice_kw, **inputs).fit_trajectories(trajectory_pairs)
        out["rls_same_lattice"] = (rls, time.perf_counter() - t0)
        t0 = time.perf_counter()
        X = norm.transform(np.concatenate([Z for Z, _ in trajectory_pairs]))
        ridge = RBFRidgeRegressor(normalize=False, **lattice_kw).fit(X, np.concatenate([d for _, d in trajectory_pairs]))
        out["ridge_rbf"] = (_Normalised(ridge, norm), time.perf_counter() - t0)
        if improved:
            t0 = time.perf_counter()
            imp = RLSDeterministicRegressor(ridge=improved["ridge"], ts=ts, cutoff=le.improved_cutoff,
                                            lattice_low=le.lattice_low, lattice_high=le.lattice_high,
                                            lattice_spacing=le.improved_lattice_spacing, width=improved["eta"],
                                            **inputs).fit_trajectories(trajectory_pairs)
            out["DL_rls"] = (imp, time.perf_counter() - t0)
        return out

    limits = {name: {"E": _error(est.predict, Z_test, dX_test), "wall_s": wall}
              for name, (est, wall) in fit_limits(pairs).items()}

    steps = sorted({max(2, int(round(f * min(Z.shape[0] for Z, _ in pairs)))) for f in fractions})
    length = {"steps": steps, "DL": [], "wall_s": {"DL": []}}
    for n in steps:
        head = [(Z[:n], dX[:n]) for Z, dX in pairs]
        t0 = time.perf_counter()
        est = make_dl_estimator(config).fit_trajectories(head)
        length["wall_s"]["DL"].append(time.perf_counter() - t0)
        length["DL"].append(_error(est.predict, Z_test, dX_test))
        for name, (model, wall) in fit_limits(head).items():
            length.setdefault(name, []).append(_error(model.predict, Z_test, dX_test))
            length["wall_s"].setdefault(name, []).append(wall)
    return {"passes": {"passes": grid, "dl": curve, "dl_wall_s": walls}, "limits": limits, "length": length,
            "nodes": {"DL": lattice.n_nodes, "DL_rls": int(round((le.lattice_high - le.lattice_low)
                                                                  / le.improved_lattice_spacing + 1)) ** 3}}


class _Normalised:
    """A fitted estimator on normalised inputs, called with physical ones."""

    def __init__(self, estimator, normalizer):
        self.estimator, self.normalizer = estimator, normalizer

    def predict(self, Z):
        return self.estimator.predict(self.normalizer.transform(Z))
