"""What the viewer draws: one :class:`Frame` per time, made of parts (bodies, cables, cavity walls,
obstacles, the floor), in metres and SI units, independent of where it came from (a run folder,
a robot trajectory, a live scene).

A body keeps its rest positions and its displacement apart (``positions = rest + displacement``),
so the colour by displacement magnitude needs no second file; its boundary surface (the triangles
the viewer draws) is computed once per topology by :func:`boundary_of`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Faces of a tetrahedron (local corner indices), outward for a positively oriented tet.
TET_FACES = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])


@dataclass
class Body:
    """One soft body at one time.

    Attributes
    ----------
    rest : (n, 3) float array
        Rest positions, m.
    displacement : (n, 3) float array
        Current minus rest positions, m.
    tets : (m, 4) int array
        Corner vertices of the tetrahedra (a quadratic mesh's mid-edge nodes are not drawn).
    cell_fields : dict
        Per-tet arrays by name (``region``, ``von_mises_Pa``, ``contact_pressure_Pa``, ...).
    point_fields : dict
        Per-vertex arrays by name.
    region_names : dict
        Region number -> name.
    """

    rest: np.ndarray
    displacement: np.ndarray
    tets: np.ndarray
    cell_fields: dict = field(default_factory=dict)
    point_fields: dict = field(default_factory=dict)
    region_names: dict = field(default_factory=dict)

    def __post_init__(self):
        self.rest = np.asarray(self.rest, dtype=float).reshape(-1, 3)
        self.displacement = np.asarray(self.displacement, dtype=float).reshape(self.rest.shape)
        self.tets = np.asarray(self.tets, dtype=np.int64)[:, :4]
        if self.tets.size and (self.tets.min() < 0 or self.tets.max() >= len(self.rest)):
            raise ValueError(f"tets name vertices outside 0..{len(self.rest) - 1}")
        for name, values in self.cell_fields.items():
            if len(values) != len(self.tets):
                raise ValueError(f"cell field {name!r} has {len(values)} values for {len(self.tets)} tets")

    @property
    def positions(self) -> np.ndarray:
        """Deformed positions, (n, 3) m."""
        return self.rest + self.displacement


@dataclass
class Polylines:
    """Cables as line segments: end points ``ends`` (s, 2, 3) m (deformed) and a value per segment
    (its cable's tension, N); ``names`` the cables' names where known."""

    ends: np.ndarray
    values: np.ndarray
    names: list = field(default_factory=list)

    def __post_init__(self):
        self.ends = np.asarray(self.ends, dtype=float).reshape(-1, 2, 3)
        self.values = np.asarray(self.values, dtype=float).reshape(len(self.ends))

    @classmethod
    def from_lines(cls, lines, values, names=()) -> "Polylines":
        """One polyline of points (k, 3) per cable, with one value each."""
        lines = [np.asarray(p, dtype=float).reshape(-1, 3) for p in lines]
        ends = [np.stack([p[:-1], p[1:]], axis=1) for p in lines]
        counts = [len(e) for e in ends]
        return cls(np.concatenate(ends) if ends else np.zeros((0, 2, 3)),
                   np.repeat(np.asarray(values, dtype=float), counts), list(names))

    def points(self) -> np.ndarray:
        """Every segment end, (2 s, 3) m."""
        return self.ends.reshape(-1, 3)


@dataclass
class Triangles:
    """A triangle surface (cavity walls, an obstacle, the floor), m, with an optional value per
    triangle (a cavity's pressure, Pa)."""

    vertices: np.ndarray
    faces: np.ndarray
    values: np.ndarray | None = None

    def __post_init__(self):
        self.vertices = np.asarray(self.vertices, dtype=float).reshape(-1, 3)
        self.faces = np.asarray(self.faces, dtype=np.int64).reshape(-1, 3)
        if self.values is not None:
            self.values = np.asarray(self.values, dtype=float).reshape(len(self.faces))


@dataclass
class Frame:
    """Everything drawn at one time ``time`` (s, or the load fraction of a static run)."""

    time: float
    bodies: dict = field(default_factory=dict)        # name -> Body
    cables: Polylines | None = None
    cavities: Triangles | None = None
    obstacles: Triangles | None = None
    floor: Triangles | None = None
    path: np.ndarray | None = None                    # (k, 3) the robot's path so far, m

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned box (lo, hi) of the bodies, cables and cavities (not the floor), m."""
        points = [b.positions for b in self.bodies.values()]
        if self.cables is not None:
            points.append(self.cables.points())
        if self.cavities is not None:
            points.append(self.cavities.vertices)
        points = [p for p in points if len(p)]
        if not points:
            return np.zeros(3), np.ones(3)
        allp = np.concatenate(points)
        return allp.min(axis=0), allp.max(axis=0)


@dataclass
class Surface:
    """The boundary triangles of a tet mesh, (f, 3) vertex indices, and the tet of each, (f,)."""

    faces: np.ndarray
    cells: np.ndarray


def boundary_of(tets: np.ndarray, n_vertices: int) -> Surface:
    """Boundary triangles (faces of exactly one tet, outward as the tet's) and their tets."""
    tets = np.asarray(tets, dtype=np.int64)[:, :4]
    faces = tets[:, TET_FACES].reshape(-1, 3)
    key = np.sort(faces, axis=1)
    n = np.int64(max(n_vertices, 1))
    key = (key[:, 0] * n + key[:, 1]) * n + key[:, 2] if n < 2 ** 21 else key
    _, inverse, counts = np.unique(key, axis=0 if key.ndim == 2 else None, return_inverse=True,
                                   return_counts=True)
    once = counts[inverse.ravel()] == 1
    return Surface(faces[once], np.repeat(np.arange(len(tets)), 4)[once])
