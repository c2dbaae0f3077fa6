"""A :class:`~.frames.Frame` of a live :class:`~softsim.scene.Scene`: its body, cables, cavity walls,
contact obstacles and floor planes now (what ``softsim run --view`` and :func:`~.notebook.show`
draw without writing files)."""
from __future__ import annotations

import numpy as np

from .frames import Body, Frame, Polylines, Triangles


def plane_square(plane, lo, hi, margin: float = 0.5) -> Triangles:
    """A finite square of ``plane`` (a :class:`~softsim.contact.Plane`) under the box [lo, hi]
    (m): centred on the box centre projected on the plane, side (1 + 2 ``margin``) × its size."""
    n = plane.normal
    t1, t2 = plane.tangents.T
    centre = (np.asarray(lo) + np.asarray(hi)) / 2
    centre = centre - (centre @ n - plane.offset) * n
    h = 0.5 * (1 + 2 * margin) * max(float(np.max(np.asarray(hi) - np.asarray(lo))), 1e-3)
    corners = [centre + h * (a * t1 + b * t2) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    faces = [[0, 1, 2], [0, 2, 3]] if np.cross(t1, t2) @ n > 0 else [[0, 2, 1], [0, 3, 2]]
    return Triangles(np.array(corners), faces)


def _merge(surfaces):
    if not surfaces:
        return None
    offsets = np.cumsum([0] + [len(s.vertices) for s in surfaces[:-1]])
    values = None
    if all(s.values is not None for s in surfaces):
        values = np.concatenate([s.values for s in surfaces])
    return Triangles(np.concatenate([s.vertices for s in surfaces]),
                     np.concatenate([s.faces + o for s, o in zip(surfaces, offsets)]), values)


def body_of(scene, stress: bool = True) -> Body:
    """The scene's body now (von Mises stress per tet when ``stress``; the fields its components add,
    such as a contact's ``contact_pressure_Pa`` per vertex)."""
    from ..io.parts import component_body_fields

    body = scene.body
    cells, points = {"region": body.mesh.regions}, {}
    if stress:
        from ..io.vtu import element_stresses
        cells["von_mises_Pa"] = element_stresses(body)[0]
    x = body.positions
    for name, (where, values) in component_body_fields(scene.components, x).items():   # contact_pressure_Pa
        if where == "cell" or len(values) == len(x):
            (cells if where == "cell" else points)[name] = values
    return Body(body.rest_positions, x - body.rest_positions, body.mesh.corner_tets, cells, points,
                region_names=dict(body.mesh.region_names))


def frame_from_scene(scene, time: float | None = None, stress: bool = True) -> Frame:
    """Everything of ``scene`` the viewer draws, at ``time`` (default ``scene.time``)."""
    from ..actuators import Cable, PressureCavity
    from ..contact import Contact, MeshObstacle, Plane

    body = body_of(scene, stress)
    frame = Frame(float(scene.time if time is None else time), {"body": body})
    x = scene.body.positions
    cables = [c for c in scene.components if isinstance(c, Cable)]
    if cables:
        frame.cables = Polylines.from_lines([c.points() for c in cables], [c.tension for c in cables],
                                            [scene.key_of(c) for c in cables])
    walls = [Triangles(x, c.surface.triangles, np.full(len(c.surface.triangles), c.pressure))
             for c in scene.components if isinstance(c, PressureCavity)]
    frame.cavities = _merge(walls)
    lo, hi = frame.bounds()
    contacts = [c for c in scene.components if isinstance(c, Contact)]
    obstacles = [o for c in contacts for o in c.obstacles]
    frame.obstacles = _merge([Triangles(o.vertices, o.faces) for o in obstacles if isinstance(o, MeshObstacle)])
    frame.floor = _merge([plane_square(o, lo, hi) for o in obstacles if isinstance(o, Plane)])
    return frame
