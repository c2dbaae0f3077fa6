"""Drawing a :class:`~.frames.Frame` into a viser scene: the bodies (coloured surface), the cables
(coloured by tension), the cavity walls (by pressure), obstacles, the floor and the robot's path.

Each part is one scene node under a fixed name (``/body/NAME``, ``/cables``, ``/cavities``,
``/obstacles``, ``/floor``, ``/path``), replaced at every frame. A body's surface is a GLB mesh
with one colour per triangle corner (viser's plain meshes take a single colour).
"""
from __future__ import annotations

import io

import numpy as np

from .colors import colorize, corner_colors, value_range
from .frames import boundary_of

OBSTACLE_RGB = (200, 120, 80)
FLOOR_RGB = (215, 215, 210)
PATH_RGB = (230, 40, 40)


def glb_bytes(vertices, faces, rgb) -> bytes:
    """A GLB of triangles with per-vertex colours (trimesh; no processing)."""
    import trimesh

    rgba = np.concatenate([rgb, np.full((len(rgb), 1), 255, np.uint8)], axis=1)
    mesh = trimesh.Trimesh(vertices, faces, vertex_colors=rgba, process=False)
    with io.BytesIO() as buffer:
        mesh.export(buffer, file_type="glb")
        return buffer.getvalue()


def unshared(positions, faces):
    """Triangle corners as their own vertices: ((3 f, 3) points, (f, 3) faces 0..3f-1)."""
    corners = np.asarray(positions, np.float32)[faces].reshape(-1, 3)
    return corners, np.arange(len(corners), dtype=np.int64).reshape(-1, 3)


class SceneDrawer:
    """Draws frames into ``scene`` (a viser ``SceneApi``); keeps each topology's surface."""

    def __init__(self, scene, prefix: str = ""):
        self.scene, self.prefix = scene, prefix
        self._surfaces: dict = {}
        self._drawn: set = set()

    def surface(self, body):
        key = (body.tets.shape, body.tets[:1].tobytes(), body.tets[-1:].tobytes(), len(body.rest))
        if key not in self._surfaces:
            self._surfaces[key] = boundary_of(body.tets, len(body.rest))
        return self._surfaces[key]

    def draw(self, frame, field: str, ranges: dict, size: float):
        """Draw ``frame`` with its bodies coloured by ``field`` over ``ranges[field]`` (lo, hi);
        ``size`` (m) scales line thickness. Parts the frame lacks are removed."""
        drawn = set()
        lo, hi = ranges.get(field, (0.0, 0.0))
        for name, body in frame.bodies.items():
            surface = self.surface(body)
            vertices, faces = unshared(body.positions, surface.faces)
            rgb = corner_colors(body, surface, field, lo, hi)
            node = f"{self.prefix}/body/{name}"
            self.scene.add_glb(node, glb_bytes(vertices, faces, rgb))
            drawn.add(node)
        thickness = 0.004 * size
        if frame.cables is not None and len(frame.cables.ends):
            ends, values = frame.cables.ends, frame.cables.values
            t_lo, t_hi = ranges.get("tension", value_range(values))
            rgb = colorize(values, t_lo, t_hi, "plasma")
            self.scene.add_line_segments(self.prefix + "/cables", ends, np.repeat(rgb[:, None, :], 2, axis=1),
                                         thickness=thickness)
            drawn.add(self.prefix + "/cables")
        if frame.cavities is not None and len(frame.cavities.faces):
            cav = frame.cavities
            vertices, faces = unshared(cav.vertices, cav.faces)
            values = cav.values if cav.values is not None else np.zeros(len(cav.faces))
            p_lo, p_hi = ranges.get("pressure", value_range(values))
            rgb = np.repeat(colorize(values, p_lo, p_hi, "coolwarm"), 3, axis=0)
            self.scene.add_glb(self.prefix + "/cavities", glb_bytes(vertices, faces, rgb))
            drawn.add(self.prefix + "/cavities")
        for node, part, rgb in (("/obstacles", frame.obstacles, OBSTACLE_RGB), ("/floor", frame.floor, FLOOR_RGB)):
            if part is not None and len(part.faces):
                self.scene.add_mesh_simple(self.prefix + node, part.vertices.astype(np.float32), part.faces.astype(np.uint32),
                                           color=rgb, side="double", opacity=0.8 if node == "/floor" else None)
                drawn.add(self.prefix + node)
        if frame.path is not None and len(frame.path) > 1:
            p = np.asarray(frame.path, float) + [0.0, 0.0, 1e-3 * size]
            self.scene.add_line_segments(self.prefix + "/path", np.stack([p[:-1], p[1:]], axis=1), PATH_RGB,
                                         thickness=thickness)
            drawn.add(self.prefix + "/path")
        for node in self._drawn - drawn:
            self.scene.remove_by_name(node)
        self._drawn = drawn
