"""Static obstacles a body can touch: a half-space bounded by a plane (a floor, a wall) and any
triangle mesh (a box, a surface loaded from STL/OBJ/PLY/OFF).

Obstacles do not move and are not simulated; they only take part in the contact barrier
(:class:`~softsim.contact.barrier.Contact`) and in friction
(:class:`~softsim.contact.friction.Friction`). Every length is in metres.

Examples
--------
>>> from softsim.contact import MeshObstacle, Plane
>>> floor = Plane(point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0))      # the body stays at z > 0
>>> block = MeshObstacle.box((0.0, 0.0, 0.0), (0.01, 0.02, 0.005), name="block")
>>> floor.name, block.faces.shape
('floor', (12, 3))
"""
from pathlib import Path

import numpy as np

from ..errors import MeshError
from ..units import length_scale


class Obstacle:
    """Base class of the static obstacles (``name`` names it in friction tables and messages)."""

    name = "obstacle"
    #: The part of the output files that draws it (:mod:`softsim.io.parts`).
    output_part = "obstacles"

    def surface(self, body_positions):
        """The triangles that draw the obstacle beside a body at ``body_positions`` (n, 3) m:
        ``(vertices (k, 3) m, faces (f, 3))``."""
        raise NotImplementedError(f"{type(self).__name__}.surface")


class Plane(Obstacle):
    """The half-space ``n·(x − p) ≥ 0``: the body stays on the side the normal points to.

    Parameters
    ----------
    point : (3,) array
        A point on the plane, m.
    normal : (3,) array
        Normal pointing into the free side (normalised here).
    name : str
    """

    def __init__(self, point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0), name="floor"):
        p = np.asarray(point, float)
        n = np.asarray(normal, float)
        if p.shape != (3,) or n.shape != (3,) or not (np.all(np.isfinite(p)) and np.all(np.isfinite(n))):
            raise ValueError(f"plane {name!r}: point and normal must be 3 finite numbers, got {point!r}, {normal!r}")
        length = float(np.linalg.norm(n))
        if length == 0.0:
            raise ValueError(f"plane {name!r}: the normal must not be zero")
        self.point, self.normal, self.name = p, n / length, str(name)
        # an orthonormal tangent basis (t1, t2, n) of the plane, for friction
        helper = np.eye(3)[int(np.argmin(np.abs(self.normal)))]
        t1 = np.cross(self.normal, helper)
        t1 /= np.linalg.norm(t1)
        self.tangents = np.column_stack([t1, np.cross(self.normal, t1)])   # (3, 2)

    @property
    def offset(self) -> float:
        """n·p, m: the plane is n·x = offset."""
        return float(self.normal @ self.point)

    def signed_distances(self, x) -> np.ndarray:
        """n·x − n·p of points ``x`` (k, 3) m: positive on the free side."""
        return np.asarray(x, float) @ self.normal - self.offset

    output_part = "floor"

    def surface(self, body_positions):
        """A finite square of the plane under the body: centred on the body's bounding-box centre
        projected onto the plane, as wide as the body's footprint plus its largest dimension (at
        least 1 mm), two triangles whose normal is the plane's."""
        x = np.asarray(body_positions, float).reshape(-1, 3)
        lo, hi = x.min(axis=0), x.max(axis=0)
        centre = 0.5 * (lo + hi)
        centre = centre - (centre @ self.normal - self.offset) * self.normal
        t = self.tangents                                      # (3, 2)
        span = (x @ t).max(axis=0) - (x @ t).min(axis=0)       # the footprint along t1, t2
        half = 0.5 * span + 0.5 * max(float(np.max(hi - lo)), 1e-3)
        corners = np.array([centre + a * half[0] * t[:, 0] + b * half[1] * t[:, 1]
                            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
        return corners, np.array([[0, 1, 2], [0, 2, 3]])

    def __repr__(self):
        return f"Plane(point={self.point.tolist()}, normal={self.normal.tolist()}, name={self.name!r})"


class MeshObstacle(Obstacle):
    """A static triangle surface (closed or not): the body may touch it from either side but never
    pass through it.

    Parameters
    ----------
    vertices : (k, 3) array
        m.
    faces : (f, 3) int array
    name : str
    """

    def __init__(self, vertices, faces, name="obstacle"):
        v = np.asarray(vertices, float)
        f = np.asarray(faces, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0 or not np.all(np.isfinite(v)):
            raise MeshError(f"obstacle {name!r}: vertices must be a non-empty (k, 3) array of finite numbers (m)")
        if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
            raise MeshError(f"obstacle {name!r}: faces must be a non-empty (f, 3) array of vertex indices")
        if f.min() < 0 or f.max() >= len(v):
            raise MeshError(f"obstacle {name!r}: a face refers to vertex {int(f.max())}, but there are {len(v)}")
        used = np.unique(f)
        remap = -np.ones(len(v), dtype=np.int64)
        remap[used] = np.arange(len(used))
        self.vertices, self.faces, self.name = v[used], remap[f], str(name)

    @classmethod
    def box(cls, lo, hi, name="box"):
        """The closed surface of the axis-aligned box [lo, hi] (m), 12 outward triangles."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        if lo.shape != (3,) or hi.shape != (3,) or np.any(hi <= lo):
            raise ValueError(f"box {name!r}: need 3 numbers each with hi > lo, got lo={lo.tolist()}, hi={hi.tolist()}")
        corners = np.array([[(hi if (i >> a) & 1 else lo)[a] for a in range(3)] for i in range(8)])
        faces = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                          [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]])
        return cls(corners, faces, name)

    @classmethod
    def from_file(cls, path, units="mm", name=None):
        """A surface file (STL, OBJ, PLY, OFF; read with trimesh) in ``units`` (default mm, as CAD
        files), converted to metres."""
        from ..mesh.io import load_surface

        path = Path(path)
        surface = load_surface(path)
        surface.merge_vertices()          # STL repeats every corner per triangle
        return cls(np.asarray(surface.vertices, float) * length_scale(units), np.asarray(surface.faces),
                   name or path.stem)

    def surface(self, body_positions):
        """Its own triangles, ``(vertices, faces)`` (static: the body does not change them)."""
        return self.vertices, self.faces

    def __repr__(self):
        return f"MeshObstacle({len(self.vertices)} vertices, {len(self.faces)} faces, name={self.name!r})"
