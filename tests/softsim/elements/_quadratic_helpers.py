"""Quadratic test meshes: small jittered boxes, and their straight 10-node versions."""
import numpy as np

import softsim
from softsim.mesh import to_quadratic  # noqa: F401  (re-exported for the tests)


def jittered_box(seed=0, size=(0.02, 0.015, 0.01), cells=(2, 2, 1), jitter=5e-4):
    """A linear box mesh with randomly moved vertices (no symmetry left), metres."""
    rng = np.random.default_rng(seed)
    mesh = softsim.box_mesh((0, 0, 0), size, cells)
    return softsim.TetMesh.from_arrays(mesh.vertices + jitter * rng.uniform(-1, 1, mesh.vertices.shape), mesh.tets,
                                       mesh.regions, fix_orientation=True)
