"""Excitation (k_j = max activation along a trajectory) and map coverage."""
import numpy as np
import pytest

from learning.excitation import coverage, excitation_slice, max_activation, plot_excitation_slice
from learning.rbf import RBFLattice


def test_max_activation_is_the_dense_maximum_and_incremental():
    lat = RBFLattice(-1.2, 1.2, 0.3)
    Z = np.random.default_rng(0).uniform(-1.2, 1.2, (80, 3))
    k = max_activation(lat, Z)
    assert np.allclose(k, lat.activations(Z).max(axis=0), atol=1e-6)
    running = np.zeros(lat.n_nodes)
    max_activation(lat, Z[:30], out=running)
    max_activation(lat, Z[30:], out=running)
    assert np.array_equal(running, k)


def test_coverage_counts_whole_lattice_and_theta_zero_slice():
    lat = RBFLattice()
    k = np.zeros(lat.n_nodes)
    sl = lat.slice_nodes(2, 0.0)
    k[sl[:100]] = 0.9                        # 100 of the 289 slice nodes
    k[lat.slice_nodes(2, 1.2)[:50]] = 0.6    # 50 nodes elsewhere
    k[lat.slice_nodes(2, -1.2)[:30]] = 0.2   # below threshold
    cov = coverage(k, threshold=0.5, lattice=lat)
    assert cov["slice"] == pytest.approx(100 / 289)
    assert cov["whole"] == pytest.approx(150 / 4913)
    assert coverage(k, threshold=0.1, lattice=lat)["whole"] == pytest.approx(180 / 4913)


def test_single_point_on_a_node_excites_it_fully():
    lat = RBFLattice()
    k = max_activation(lat, lat.centres[[lat.node_index([8, 8, 8])]])
    img = excitation_slice(k, lat)
    assert img.shape == (17, 17) and img[8, 8] == pytest.approx(1.0) and img[0, 0] < 1e-6


def test_plot_writes_a_heat_map(tmp_path):
    lat = RBFLattice()
    k = max_activation(lat, np.random.default_rng(0).uniform(-1.2, 1.2, (300, 3)))
    ax = plot_excitation_slice(k, lat, path=tmp_path / "fig.png")
    assert (tmp_path / "fig.png").stat().st_size > 1000
    assert "%" in ax.get_title()
    import matplotlib.pyplot as plt
    plt.close(ax.figure)
