"""Excitation of the RBF lattice along a trajectory (paper VI-A, Figs 4-5, and k_j^l of eq 11).

The excitation of node j by a trajectory Z[0..K-1] is its maximum activation along it,
``k_j = max_k s_j(Z[k])``. The map coverage is the fraction of nodes with ``k_j >= threshold``.
The default threshold 0.5 counts a node as excited when the trajectory passed within
``eta * sqrt(ln 2)`` (~0.83 lattice spacings) of its centre; the paper does not state its value.
"""
from __future__ import annotations

import numpy as np

from .rbf import RBFLattice

DEFAULT_THRESHOLD = 0.5


def max_activation(lattice: RBFLattice, Z, cutoff: float = 4.0, out=None) -> np.ndarray:
    """Each node's maximum activation along the (normalised) inputs ``Z`` (n, q).

    Parameters
    ----------
    out : ndarray, shape (N,), optional
        Running maximum to update in place (incremental use); returned.

    Returns
    -------
    k : ndarray, shape (N,)
        k_j in [0, 1]; 0 for nodes never within the cutoff.
    """
    k = np.zeros(lattice.n_nodes) if out is None else out
    Z = np.asarray(Z, dtype=float)
    if Z.size == 0:
        return k
    _, idx, val = lattice.sparse_csr(Z, cutoff)
    np.maximum.at(k, idx, val)
    return k


def coverage(k, threshold: float = DEFAULT_THRESHOLD, lattice: RBFLattice | None = None,
             slice_axis: int = 2, slice_value: float = 0.0) -> dict:
    """Fraction of the lattice excited above ``threshold``.

    Parameters
    ----------
    k : array-like, shape (N,)
        Node excitations (:func:`max_activation`).
    threshold : float
        A node counts as excited when ``k_j >= threshold``.
    lattice : RBFLattice, optional
        Needed for the slice figure (default: the paper's lattice).
    slice_axis, slice_value : int, float
        The slice reported besides the whole lattice: by default theta = 0 (axis 2), as in the
        paper's Figs 4-5.

    Returns
    -------
    dict
        ``{"whole": fraction of all nodes, "slice": fraction of the slice's nodes, "threshold": t}``.
    """
    k = np.asarray(k, dtype=float)
    lattice = lattice or RBFLattice()
    if k.shape != (lattice.n_nodes,):
        raise ValueError(f"excitation has shape {k.shape}, lattice has {lattice.n_nodes} nodes")
    sl = lattice.slice_nodes(slice_axis, slice_value)
    return {"whole": float(np.mean(k >= threshold)), "slice": float(np.mean(k[sl] >= threshold)),
            "threshold": float(threshold)}


def excitation_slice(k, lattice: RBFLattice | None = None, slice_axis: int = 2,
                     slice_value: float = 0.0) -> np.ndarray:
    """The excitation on one lattice plane as a 2-D array (remaining axes in order)."""
    lattice = lattice or RBFLattice()
    k = np.asarray(k, dtype=float).reshape(lattice.shape)
    i = int(np.argmin(np.abs(lattice.axis_values(slice_axis) - slice_value)))
    return np.take(k, i, axis=slice_axis)


def plot_excitation_slice(k, lattice: RBFLattice | None = None, slice_axis: int = 2,
                          slice_value: float = 0.0, threshold: float = DEFAULT_THRESHOLD,
                          ax=None, title: str | None = None, path=None):
    """Heat map of the excitation on the theta = 0 plane (paper Figs 4-5).

    Parameters
    ----------
    path : path-like, optional
        Save the figure there (PNG/PDF by suffix).

    Returns
    -------
    matplotlib.axes.Axes
    """
    import matplotlib
    if ax is None and path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    lattice = lattice or RBFLattice()
    img = excitation_slice(k, lattice, slice_axis, slice_value)
    axes = [d for d in range(lattice.dim) if d != slice_axis]
    if ax is None:
        fig, ax = plt.subplots(figsize=(5, 4.2))
    xs, ys = lattice.axis_values(axes[0]), lattice.axis_values(axes[1])
    mesh = ax.pcolormesh(xs, ys, img.T, shading="nearest", vmin=0.0, vmax=1.0, cmap="viridis")
    ax.figure.colorbar(mesh, ax=ax, label="max activation $k_j$")
    cov = float(np.mean(img >= threshold))
    ax.set_xlabel(f"Z{axes[0] + 1} (normalised)")
    ax.set_ylabel(f"Z{axes[1] + 1} (normalised)")
    ax.set_title(title or f"excitation at slice value {slice_value:g}: {100 * cov:.0f}% >= {threshold:g}")
    ax.set_aspect("equal")
    if path is not None:
        ax.figure.savefig(path, dpi=120, bbox_inches="tight")
    return ax
