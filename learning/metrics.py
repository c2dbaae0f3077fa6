"""Error measures.

* :func:`paper_error`: the paper's E = sqrt(sum_k (f-hat(Z[k]) - (x[k+1] - x[k]))^2 / K) per state
  (Table I), computed on whatever units the arrays are in -- normalised data for Table I.
* :func:`physical_error`: the same in mm / degrees, from normalised increments and the state
  normaliser.
* :func:`rollout_error`: errors of a predicted state sequence against the true one.
"""
from __future__ import annotations

import numpy as np

from .data import wrap_degrees


def _pair(pred, true):
    pred = np.asarray(pred, dtype=float)
    true = np.asarray(true, dtype=float)
    if pred.shape != true.shape:
        raise ValueError(f"prediction shape {pred.shape} differs from truth {true.shape}")
    if pred.size == 0:
        raise ValueError("cannot compute an error over zero samples")
    return pred, true


def paper_error(pred, true) -> np.ndarray:
    """Root-mean-square increment error per output column (paper Table I's E).

    Parameters
    ----------
    pred, true : array-like, shape (K, p) or (K,)

    Returns
    -------
    ndarray, shape (p,) (or a float for 1-D input)
    """
    pred, true = _pair(pred, true)
    e = np.sqrt(np.mean((pred - true) ** 2, axis=0))
    return float(e) if np.ndim(e) == 0 else e


def rmse(pred, true, angle_columns=()) -> np.ndarray:
    """RMSE per column; differences in ``angle_columns`` (degrees) are wrapped to (-180, 180]."""
    pred, true = _pair(pred, true)
    d = pred - true
    if angle_columns:
        d = d.copy()
        for c in angle_columns:
            d[:, c] = wrap_degrees(d[:, c])
    return np.sqrt(np.mean(d ** 2, axis=0))


def physical_error(pred_normalised, true_normalised, state_normalizer) -> np.ndarray:
    """E in physical units (mm, mm, deg) from increments in normalised units."""
    pred, true = _pair(pred_normalised, true_normalised)
    return paper_error(state_normalizer.inverse_transform_increment(pred),
                       state_normalizer.inverse_transform_increment(true))


def rollout_error(pred_states, true_states) -> dict:
    """Errors of a predicted state sequence (K+1, 3) = (y1 mm, y2 mm, theta deg).

    Returns
    -------
    dict
        ``position_rmse_mm`` (RMS Euclidean distance over all steps), ``theta_rmse_deg``,
        ``final_position_error_mm``, ``final_theta_error_deg``, ``per_state_rmse`` (3,).
    """
    pred, true = _pair(pred_states, true_states)
    dpos = np.linalg.norm(pred[:, :2] - true[:, :2], axis=1)
    dth = wrap_degrees(pred[:, 2] - true[:, 2])
    return {"position_rmse_mm": float(np.sqrt(np.mean(dpos ** 2))),
            "theta_rmse_deg": float(np.sqrt(np.mean(dth ** 2))),
            "final_position_error_mm": float(dpos[-1]),
            "final_theta_error_deg": float(abs(dth[-1])),
            "per_state_rmse": rmse(pred, true, angle_columns=(2,))}
