"""Structured tetrahedral meshes of simple shapes (for tests, benchmarks and scenes)."""
import numpy as np

from .tetmesh import TetMesh

# Six tets per hexahedron (Kuhn subdivision along the main diagonal 0-6); conforming across
# neighbouring cells because every cell uses the same diagonal direction.
_HEX_TO_TETS = np.array([[0, 1, 2, 6], [0, 2, 3, 6], [0, 3, 7, 6], [0, 7, 4, 6], [0, 4, 5, 6], [0, 5, 1, 6]])


def box_mesh(lo=(0.0, 0.0, 0.0), hi=(1.0, 1.0, 1.0), divisions=(1, 1, 1), region=0) -> TetMesh:
    """Tetrahedral mesh of the box ``[lo, hi]`` (metres) with ``divisions`` hexahedral cells per
    axis, each split into six tets (``6 * nx * ny * nz`` tets)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    nx, ny, nz = (int(d) for d in divisions)
    if min(nx, ny, nz) < 1:
        raise ValueError(f"divisions must be >= 1, got {divisions}")
    xs, ys, zs = (np.linspace(lo[i], hi[i], n + 1) for i, n in enumerate((nx, ny, nz)))
    X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
    vertices = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])

    def vid(i, j, k):
        return (i * (ny + 1) + j) * (nz + 1) + k

    i, j, k = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    i, j, k = i.ravel(), j.ravel(), k.ravel()
    corners = np.stack([vid(i, j, k), vid(i + 1, j, k), vid(i + 1, j + 1, k), vid(i, j + 1, k),
                        vid(i, j, k + 1), vid(i + 1, j, k + 1), vid(i + 1, j + 1, k + 1), vid(i, j + 1, k + 1)],
                       axis=1)
    tets = corners[:, _HEX_TO_TETS].reshape(-1, 4)
    return TetMesh.from_arrays(vertices, tets, np.full(len(tets), region), fix_orientation=True)


def beam_mesh(length, width, height, cells_along_length, cells_across=None) -> TetMesh:
    """A beam along +x from the origin: ``[0, length] x [-width/2, width/2] x [-height/2, height/2]``."""
    if cells_across is None:
        cells_across = max(1, round(cells_along_length * max(width, height) / length))
    ny = max(1, round(cells_across * width / max(width, height)))
    nz = max(1, round(cells_across * height / max(width, height)))
    return box_mesh((0.0, -width / 2, -height / 2), (length, width / 2, height / 2),
                    (cells_along_length, ny, nz))
