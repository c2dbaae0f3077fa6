"""Mirror-symmetric meshes: mesh one half, reflect it, and merge the shared plane.

Delaunay meshers do not produce symmetric meshes from symmetric surfaces, and a robot whose mesh
is not mirror symmetric turns a little even when both of its cables pull the same. Reflecting a
half mesh gives an exactly symmetric one; it is conforming because the faces on the mirror plane
are their own mirror images.
"""
import numpy as np

from ..errors import MeshError
from .tetmesh import TetMesh


def mirror_merge(half: TetMesh, axis: int = 1, plane: float = 0.0, tolerance: float = 1e-9) -> TetMesh:
    """Reflect ``half`` (lying on one side of the plane ``x[axis] = plane``) and join the two.

    Vertices within ``tolerance`` (m) of the plane are shared; they are snapped onto it.
    """
    v = half.vertices.copy()
    side = v[:, axis] - plane
    on_plane = np.abs(side) <= tolerance
    if (side < -tolerance).any() and (side > tolerance).any():
        raise MeshError("mirror_merge: the half mesh lies on both sides of the mirror plane")
    if not on_plane.any():
        raise MeshError("mirror_merge: no vertex on the mirror plane; the halves would not connect")
    v[on_plane, axis] = plane
    n = len(v)
    mirrored = v.copy()
    mirrored[:, axis] = 2 * plane - mirrored[:, axis]
    # Index of each mirrored vertex in the merged array: shared plane vertices map to themselves.
    off_plane = np.flatnonzero(~on_plane)
    index = np.arange(n)
    index[off_plane] = n + np.arange(len(off_plane))
    vertices = np.vstack([v, mirrored[off_plane]])
    tets = np.vstack([half.tets, index[half.tets][:, [0, 2, 1, 3]]])  # reflection flips orientation
    regions = np.concatenate([half.regions, half.regions])
    return TetMesh(vertices, tets, regions, dict(half.region_names))
