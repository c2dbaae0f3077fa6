"""Quadratic test meshes: ``softsim.mesh.to_quadratic`` (straight mid-edge nodes) of small boxes."""
import numpy as np

import softsim
from softsim.elements.quadratic import EDGES


def to_quadratic(mesh):
    """The straight 10-node version of a linear mesh (softsim.mesh.to_quadratic where present)."""
    try:
        from softsim.mesh import to_quadratic as library
    except ImportError:    # private fallback: one node per unique edge, at its midpoint
        library = None
    if library is not None:
        return library(mesh)
    tets = mesh.tets
    pairs = np.sort(tets[:, list(EDGES)], axis=2).reshape(-1, 2)
    edges, inverse = np.unique(pairs, axis=0, return_inverse=True)
    mid = 0.5 * (mesh.vertices[edges[:, 0]] + mesh.vertices[edges[:, 1]])
    quadratic = object.__new__(softsim.TetMesh)
    quadratic.vertices = np.vstack([mesh.vertices, mid])
    quadratic.tets = np.hstack([tets, mesh.n_vertices + inverse.reshape(-1, 6)])
    quadratic.regions, quadratic.region_names, quadratic.surfaces = mesh.regions.copy(), {}, {}
    return quadratic


def jittered_box(seed=0, size=(0.02, 0.015, 0.01), cells=(2, 2, 1), jitter=5e-4):
    """A linear box mesh with randomly moved vertices (no symmetry left), metres."""
    rng = np.random.default_rng(seed)
    mesh = softsim.box_mesh((0, 0, 0), size, cells)
    return softsim.TetMesh.from_arrays(mesh.vertices + jitter * rng.uniform(-1, 1, mesh.vertices.shape), mesh.tets,
                                       mesh.regions, fix_orientation=True)
