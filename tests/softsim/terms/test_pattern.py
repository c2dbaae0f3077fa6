"""The stiffness pattern of the element blocks: built without sorting every element entry, it is
exactly the pattern the sorting construction gave (same entries, same order, same summation
order of the element blocks: results stay bit-identical), for linear and quadratic tets, any
vertex numbering, with the components' blocks added."""
import numpy as np
import pytest

import softsim
from softsim.mesh import TetMesh
from softsim.mesh.quadratic import to_quadratic
from softsim.terms.pattern import BlockPattern, DiagonalPattern, ElementPattern, element_entries, merge_entries


def sorting_reference(tets, n_dofs, extra_keys=()):
    """The construction of ``StiffnessAssembler`` before issue 30 (``np.unique`` of every
    element entry): ascending keys, element block entries (e k² + p k + q) per key in ascending
    order, their counts."""
    m, k = len(tets), 3 * tets.shape[1]
    ldof = (3 * tets[:, :, None] + np.arange(3)).reshape(m, k)
    R = np.repeat(ldof, k, axis=1)
    C = np.tile(ldof, (1, k))
    contrib = np.flatnonzero((R <= C).ravel())
    keys = R.ravel()[contrib] * n_dofs + C.ravel()[contrib]
    all_keys = np.unique(np.concatenate([keys, np.asarray(extra_keys, np.int64)]))
    slot = np.searchsorted(all_keys, keys)
    order = np.argsort(slot, kind="stable")
    return all_keys, contrib[order], np.bincount(slot, minlength=len(all_keys))


def host(array):
    """A NumPy copy of a Taichi ndarray (GPU) or the NumPy array itself (CPU)."""
    return array.to_numpy() if hasattr(array, "to_numpy") else np.asarray(array)


def renumbered(mesh, seed):
    """The same mesh with its vertices and elements in a random order (and each element's nodes
    rotated), so that node pairs come in every orientation."""
    rng = np.random.default_rng(seed)
    perm = rng.permutation(mesh.n_vertices)
    inverse = np.argsort(perm)
    tets = inverse[mesh.tets][rng.permutation(mesh.n_tets)]
    return mesh.vertices[perm], tets


def meshes():
    box = softsim.box_mesh((0, 0, 0), (0.1, 0.02, 0.02), (6, 2, 2))
    vertices, tets = renumbered(box, 1)
    yield "linear box", box.tets, 3 * box.n_vertices
    yield "linear renumbered", tets, 3 * len(vertices)
    quadratic = to_quadratic(softsim.box_mesh((0, 0, 0), (0.1, 0.02, 0.02), (3, 1, 1)))
    yield "quadratic", quadratic.tets, 3 * quadratic.n_vertices
    qv, qt = renumbered(quadratic, 2)
    yield "quadratic renumbered", qt, 3 * len(qv)
    yield "unused vertices, extra dofs", box.tets + 5, 3 * (box.n_vertices + 9) + 4


@pytest.mark.parametrize("name, tets, n_dofs", list(meshes()), ids=[m[0] for m in meshes()])
def test_element_entries_equal_the_sorting_construction(name, tets, n_dofs):
    keys, counts, sources = element_entries(tets, n_dofs)
    ref_keys, ref_sources, ref_counts = sorting_reference(tets, n_dofs)
    np.testing.assert_array_equal(keys, ref_keys)
    np.testing.assert_array_equal(counts, ref_counts)
    np.testing.assert_array_equal(sources, ref_sources)


def test_element_pattern_lists_the_same_entries():
    box = softsim.box_mesh((0, 0, 0), (0.1, 0.02, 0.02), (4, 2, 1))
    n = 3 * box.n_vertices
    pattern = ElementPattern(box.tets, n)
    keys = sorting_reference(box.tets, n)[0]
    np.testing.assert_array_equal(pattern.rows, keys // n)
    np.testing.assert_array_equal(pattern.cols, keys % n)
    assert np.all(pattern.rows <= pattern.cols)


def test_a_degenerate_element_falls_back_to_sorting():
    tets = np.array([[0, 1, 2, 3], [1, 1, 2, 4]])   # the second repeats node 1
    keys, counts, sources = element_entries(tets, 15)
    ref_keys, ref_sources, ref_counts = sorting_reference(tets, 15)
    np.testing.assert_array_equal(keys, ref_keys)
    np.testing.assert_array_equal(counts, ref_counts)
    np.testing.assert_array_equal(sources, ref_sources)


def test_merge_entries_keeps_order_and_says_where_each_key_went():
    merged, where = merge_entries([1, 5, 9, 20], [30, 7, 5, 0, 7, 9])
    np.testing.assert_array_equal(merged, [0, 1, 5, 7, 9, 20, 30])
    np.testing.assert_array_equal(where, [1, 2, 4, 5])
    merged, where = merge_entries([2, 4], [])
    np.testing.assert_array_equal(merged, [2, 4])
    np.testing.assert_array_equal(where, [0, 1])
    merged, where = merge_entries(np.zeros(0, np.int64), [3, 1, 3])
    np.testing.assert_array_equal(merged, [1, 3])
    assert len(where) == 0


@pytest.mark.parametrize("order", [1, 2])
def test_stiffness_assembler_pattern_and_gather_order_are_unchanged(order):
    from softsim.body import SoftBody
    from softsim.material import Material
    from softsim.solver.assembly import StiffnessAssembler

    mesh = softsim.box_mesh((0, 0, 0), (0.1, 0.02, 0.02), (4, 2, 2) if order == 1 else (2, 1, 1))
    if order == 2:
        mesh = to_quadratic(mesh)
    vertices, tets = renumbered(mesh, 3)
    body = SoftBody(TetMesh.from_arrays(vertices, tets, np.zeros(len(tets), int), fix_orientation=True),
                    Material(1e5, 0.3, 1000.0))
    n = body.n_dofs
    far = [0, 1, 2, n - 3, n - 2, n - 1]                        # a cable's end points: a new coupling
    block = BlockPattern(far, mask=np.eye(6, dtype=bool) | np.eye(6, k=3, dtype=bool))
    diagonal = DiagonalPattern(np.arange(0, n, 7))
    assembler = StiffnessAssembler(body, extra_dof_blocks=[far], patterns=[block, diagonal])
    extra = np.concatenate([np.add.outer(np.array(far) * n, far)[np.less_equal.outer(far, far)],
                            block.rows * n + block.cols, diagonal.rows * n + diagonal.cols])
    keys, sources, counts = sorting_reference(body.mesh.tets, n, extra)
    np.testing.assert_array_equal(assembler.rows * n + assembler.cols, keys)
    np.testing.assert_array_equal(host(assembler._src), sources)
    np.testing.assert_array_equal(host(assembler._ptr), np.r_[0, np.cumsum(counts)])
    np.testing.assert_array_equal(assembler.indptr, np.r_[0, np.cumsum(np.bincount(keys // n, minlength=n))])
    assert np.all(assembler.rows[assembler.slots(block)] * n + assembler.cols[assembler.slots(block)]
                  == block.rows * n + block.cols)
