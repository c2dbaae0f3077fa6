"""Combining the weights learned on several trajectories (paper eq 11, from Chen, Wang & Hill 2013).

For node j and trajectories l = 1..L with averaged weights W-bar_j^l and excitations k_j^l::

    W_j = sum_l (k_j^l / k_j) W-bar_j^l   with k_j = sum_l k_j^l,   and W_j = 0 where k_j = 0.

With ``mode="max"`` k_j^l is the node's maximum activation along trajectory l (the paper's
choice); with ``mode="sum"`` it is the node's summed activation, which also counts how *often*
the trajectory visited the node.
"""
from __future__ import annotations

import numpy as np

from .rbf import RBFLattice

MODES = ("max", "sum")


def trajectory_excitation(lattice: RBFLattice, Z, cutoff: float = 4.0) -> dict:
    """Both excitation statistics of one trajectory's normalised inputs Z.

    Returns
    -------
    dict
        ``{"max": (N,) maximum activation, "sum": (N,) summed activation}``.
    """
    _, idx, val = lattice.sparse_csr(Z, cutoff)
    k_max = np.zeros(lattice.n_nodes)
    np.maximum.at(k_max, idx, val)
    k_sum = np.bincount(idx, weights=val, minlength=lattice.n_nodes)
    return {"max": k_max, "sum": k_sum}


def _pick(excitation, mode):
    if isinstance(excitation, dict):
        try:
            return np.asarray(excitation[mode], dtype=float)
        except KeyError:
            raise ValueError(f"excitation dict lacks the {mode!r} statistic") from None
    return np.asarray(excitation, dtype=float)


def combine_weights(weights_list, excitations_list, mode: str = "max") -> np.ndarray:
    """Excitation-weighted combination of per-trajectory weights (eq 11).

    Parameters
    ----------
    weights_list : sequence of ndarray, each (N,) or (N, p)
        Averaged weights W-bar^l.
    excitations_list : sequence of ndarray (N,) or dict
        k^l per trajectory: an array (used as given) or a :func:`trajectory_excitation` dict, of
        which the ``mode`` statistic is used.
    mode : {"max", "sum"}

    Returns
    -------
    ndarray, shape like one W-bar^l
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if len(weights_list) != len(excitations_list) or not weights_list:
        raise ValueError(f"need one excitation per weight set, got {len(weights_list)} weight sets "
                         f"and {len(excitations_list)} excitations")
    Ws = [np.asarray(W, dtype=float) for W in weights_list]
    ks = [_pick(k, mode) for k in excitations_list]
    shape = Ws[0].shape
    for W, k in zip(Ws, ks):
        if W.shape != shape:
            raise ValueError(f"weight sets differ in shape: {W.shape} vs {shape}")
        if k.shape != (shape[0],):
            raise ValueError(f"excitation has shape {k.shape}, expected ({shape[0]},)")
        if np.any(k < 0) or not np.all(np.isfinite(k)):
            raise ValueError("excitations must be finite and non-negative")
    k_tot = np.sum(ks, axis=0)
    num = np.zeros(shape)
    for W, k in zip(Ws, ks):
        num += (k.reshape((-1,) + (1,) * (W.ndim - 1))) * W
    denom = k_tot.reshape((-1,) + (1,) * (len(shape) - 1))
    return np.divide(num, denom, out=np.zeros(shape), where=denom > 0)
