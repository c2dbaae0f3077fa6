"""Gaussian RBF lattice: the paper's 17^3 default, and sparse evaluation equal to dense."""
import numpy as np
import pytest

from learning.rbf import RBFLattice


def dense_from_sparse(lattice, idx, val):
    S = np.zeros((idx.shape[0], lattice.n_nodes))
    rows = np.repeat(np.arange(idx.shape[0]), idx.shape[1])
    keep = idx.ravel() >= 0
    S[rows[keep], idx.ravel()[keep]] = val.ravel()[keep]
    return S


def test_default_is_the_papers_lattice():
    lat = RBFLattice()
    assert lat.n_nodes == 4913 and lat.shape == (17, 17, 17) and lat.width == 0.15
    assert np.allclose(lat.axis_values(0), np.arange(-1.2, 1.2 + 1e-9, 0.15))
    c = lat.centres
    assert np.allclose(c[lat.node_index([3, 5, 7])], [-1.2 + 0.45, -1.2 + 0.75, -1.2 + 1.05])


def test_gaussian_activation_formula():
    lat = RBFLattice(-1.0, 1.0, 0.5, width=0.7, dim=2)
    z = np.array([[0.1, -0.3]])
    expect = np.exp(-np.sum((z - lat.centres) ** 2, axis=1) / 0.7 ** 2)
    assert np.allclose(lat.activations(z)[0], expect)


@pytest.mark.parametrize("lattice", [
    RBFLattice(),
    RBFLattice(-1.2, 1.2, 0.3, width=0.2),
    RBFLattice([-1, -2], [1, 2], [0.25, 0.5], width=0.3),       # 2-D, anisotropic spacing
    RBFLattice(-1.0, 1.0, 0.1, dim=1),
    RBFLattice(-1.0, 1.0, 0.5, width=0.4, dim=4),
])
def test_sparse_equals_dense_to_1e_6(lattice):
    rng = np.random.default_rng(1)
    Z = rng.uniform(lattice.low - 0.5, lattice.high + 0.5, (300, lattice.dim))   # also outside
    idx, val = lattice.sparse_activations(Z)
    assert np.abs(dense_from_sparse(lattice, idx, val) - lattice.activations(Z)).max() < 1e-6
    W = rng.normal(size=(lattice.n_nodes, 2))
    assert np.allclose(lattice.evaluate(W, Z), lattice.activations(Z) @ W, atol=1e-5)


def test_sparse_keeps_exactly_the_units_within_the_cutoff():
    lat = RBFLattice()
    Z = np.random.default_rng(2).uniform(-1.2, 1.2, (50, 3))
    cutoff = 2.5
    idx, val = lat.sparse_activations(Z, cutoff=cutoff)
    S = dense_from_sparse(lat, idx, val)
    dist = np.sqrt(((Z[:, None, :] - lat.centres[None]) ** 2).sum(-1))
    assert np.array_equal(S > 0, dist <= cutoff * lat.width)
    assert np.all(val[idx < 0] == 0)
    indptr, ind, v = lat.sparse_csr(Z, cutoff)
    assert indptr[-1] == ind.size == np.count_nonzero(idx >= 0)


def test_far_away_inputs_have_no_active_units():
    lat = RBFLattice()
    idx, val = lat.sparse_activations([[1e30, 0.0, 0.0], [0.0, -1e300, 5.0], [0.0, 0.0, 0.0]])
    assert np.all(idx[:2] == -1) and np.all(val[:2] == 0)
    assert val[2].max() == 1.0


def test_slice_nodes_and_dict_round_trip():
    lat = RBFLattice()
    sl = lat.slice_nodes(axis=2, value=0.0)
    assert sl.size == 289 and np.allclose(lat.centres[sl, 2], 0.0)
    assert RBFLattice.from_dict(lat.to_dict()) == lat


def test_invalid_lattices_and_inputs_are_rejected():
    with pytest.raises(ValueError, match="whole numbers"):
        RBFLattice(-1, 1, 0.3)
    with pytest.raises(ValueError, match="positive"):
        RBFLattice(spacing=0)
    with pytest.raises(ValueError, match="shape"):
        RBFLattice().activations(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="non-finite"):
        RBFLattice().sparse_activations([[0, 0, np.nan]])


def test_a_lattice_over_too_many_inputs_is_refused_before_allocating():
    """17 points over 9 inputs is 1.2e11 nodes (880 GiB per weight column): a clear error."""
    from learning.errors import LatticeSizeError
    with pytest.raises(LatticeSizeError) as err:
        RBFLattice(dim=9)
    msg = str(err.value)
    assert "118,587,876,497 nodes over 9 inputs" in msg
    assert "883.5 GiB per float64 weight column" in msg
    assert "limit of 4,000,000 nodes" in msg and "max_nodes=N" in msg and "learning.rbf.MAX_NODES" in msg
    assert isinstance(err.value, ValueError)


def test_the_node_limit_is_a_setting():
    from learning import rbf
    from learning.errors import LatticeSizeError
    assert RBFLattice().n_nodes == 4913 <= rbf.MAX_NODES
    with pytest.raises(LatticeSizeError, match="4,913 nodes over 3 inputs exceeds the limit of 4,000 nodes"):
        RBFLattice(max_nodes=4000)
    assert RBFLattice(dim=5, max_nodes=17 ** 5).n_nodes == 17 ** 5


def test_a_sparse_evaluation_whose_neighbourhood_cannot_fit_is_refused_and_others_are_chunked(monkeypatch):
    """The neighbourhood scan is at most the node count per row, so it only outgrows its memory
    limit on a lattice whose node limit was raised: 9^8 = 43M nodes over 8 inputs."""
    from learning import rbf
    from learning.errors import LatticeSizeError
    big = RBFLattice(-1.2, 1.2, 0.3, dim=8, max_nodes=10 ** 8)
    with pytest.raises(LatticeSizeError, match=r"9 x 9 x 9 x 9 x 9 x 9 x 9 x 9 = 43,046,721 candidate nodes "
                                               r"per input row.*1.4 GiB per row, above the limit of 256.0 MiB"):
        big.sparse_csr(np.zeros((1, 8)))
    # a tight memory limit only shrinks the chunks: same result
    Z = np.random.default_rng(0).uniform(-1.3, 1.3, (300, 3))
    full = RBFLattice().sparse_csr(Z)
    monkeypatch.setattr(rbf, "MAX_STENCIL_BYTES", 729 * 34 * 7)   # 7 rows per chunk
    assert RBFLattice()._chunk_rows(np.array([4, 4, 4]), 4.0) == 7
    for a, b in zip(full, RBFLattice().sparse_csr(Z)):
        assert np.array_equal(a, b)


def test_a_coarse_axis_is_scanned_only_over_its_own_points():
    """2 points per axis over 10 inputs: 2^10 candidates per row, not (2 reach + 1)^10."""
    lattice = RBFLattice(-1.2, 1.2, 2.4, width=1.2, dim=10)
    reach = np.floor(2.0 * 1.2 / lattice.spacing + 0.5 + 1e-9).astype(int)
    assert lattice._window(reach) == (2,) * 10
    Z = np.random.default_rng(3).uniform(-1.5, 1.5, (50, 10))
    idx, val = lattice.sparse_activations(Z, cutoff=2.0)
    S = lattice.activations(Z)
    S[S < np.exp(-4.0)] = 0.0                                     # outside 2 widths
    assert np.allclose(dense_from_sparse(lattice, idx, val), S, rtol=0, atol=1e-15)
