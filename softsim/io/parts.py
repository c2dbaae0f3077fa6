"""The parts of a frame beside the body: what the scene's components draw (cables, cavity walls,
obstacles, the floor), asked for by one protocol and merged into one mesh per part.

The protocol, two methods every :class:`~softsim.constraints.base.Component` has (defaults: none):

``component.output_geometry(x) -> list[OutputPiece]``
    The component's own geometry at body positions ``x`` (n, 3) m: a cable its polyline, a cavity
    its wall, a contact its obstacles (each obstacle's :meth:`surface`, a plane as a finite square
    sized to the body).
``component.output_body_fields(x) -> dict``
    Fields the component adds to the body: ``{name: ("point" | "cell", values)}`` (a contact's
    ``contact_pressure_Pa``). Fields of the same name from several components are summed.

:func:`merge_pieces` joins the pieces of one part (every cable of the scene into ``cables``) into
a :class:`meshio.Mesh`: the points and cells of each item one after the other, the cell data of
every item (a number given per item is repeated on its cells), the cell data ``<item>_index``
(the item's number) and the names in field data ``<item>_name:<name>`` = [number] (the
convention of every softsim VTU, as ``region_name:<name>``; meshio cannot read VTK string
arrays). Per-item numbers of ``field_data`` (a cavity's ``volume_m3``) become arrays over the items.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: The parts a frame may have, in the order the ``.pvd`` numbers them (``body`` is part 0).
PART_ORDER = ("body", "cables", "cavities", "obstacles", "floor")
#: What one item of a part is called in its field and cell data (``cable_name:<name>``, ``cable_index``).
ITEM_NAMES = {"cables": "cable", "cavities": "cavity", "obstacles": "obstacle", "floor": "obstacle"}
#: The meshio cell type of each part.
CELL_TYPES = {"cables": "line", "cavities": "triangle", "obstacles": "triangle", "floor": "triangle"}


@dataclass
class OutputPiece:
    """One item of a part: a cable, a cavity's wall, an obstacle.

    Attributes
    ----------
    part : str
        ``"cables"`` (line cells), ``"cavities"``, ``"obstacles"`` or ``"floor"`` (triangles).
    name : str
        The item's name (the component's or obstacle's).
    points : (k, 3) array
        Positions in m (deformed: where the item is now).
    cells : (c, 2) or (c, 3) int array
        Segments (cables) or triangles, indices into ``points``.
    cell_data : dict
        ``name -> number`` (the same on every cell of the item) or ``(c,)`` array.
    field_data : dict
        ``name -> number`` per item (written as an array over the part's items).
    """

    part: str
    name: str
    points: np.ndarray
    cells: np.ndarray
    cell_data: dict = field(default_factory=dict)
    field_data: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.part not in CELL_TYPES:
            raise ValueError(f"output piece {self.name!r}: unknown part {self.part!r} (one of {sorted(CELL_TYPES)})")
        self.points = np.asarray(self.points, float).reshape(-1, 3)
        width = 2 if self.part == "cables" else 3
        self.cells = np.asarray(self.cells, np.int64).reshape(-1, width)
        if len(self.cells) and (self.cells.min() < 0 or self.cells.max() >= len(self.points)):
            raise ValueError(f"output piece {self.name!r}: a cell refers to a point outside its {len(self.points)}")


def polyline_piece(part, name, points, cell_data=None, field_data=None) -> OutputPiece:
    """A polyline through ``points`` (k, 3) m as k − 1 segments."""
    k = len(points)
    return OutputPiece(part, name, points, np.column_stack([np.arange(k - 1), np.arange(1, k)]),
                       dict(cell_data or {}), dict(field_data or {}))


def component_pieces(components, x) -> list[OutputPiece]:
    """Every component's :meth:`output_geometry` at positions ``x``, in the scene's order."""
    return [piece for c in components for piece in (getattr(c, "output_geometry", None) or (lambda x: []))(x)]


def component_body_fields(components, x) -> dict:
    """``{name: (kind, values)}`` from every component's :meth:`output_body_fields`, summed by name."""
    fields: dict = {}
    for c in components:
        for name, (kind, values) in ((getattr(c, "output_body_fields", None) or (lambda x: {}))(x)).items():
            values = np.asarray(values, float)
            if name in fields:
                if fields[name][0] != kind:
                    raise ValueError(f"body field {name!r} is given as {fields[name][0]} and as {kind} data")
                values = fields[name][1] + values
            fields[name] = (kind, values)
    return fields


def merge_pieces(pieces) -> dict:
    """``{part: (meshio.Mesh, field_data)}``: the pieces of each part joined (see the module)."""
    import meshio

    by_part: dict = {}
    for piece in pieces:
        by_part.setdefault(piece.part, []).append(piece)
    out = {}
    for part in sorted(by_part, key=PART_ORDER.index):
        items = by_part[part]
        item = ITEM_NAMES[part]
        names = [p.name for p in items]
        if len(set(names)) != len(names):
            raise ValueError(f"{part}: two items share a name ({names}); give every component its own name")
        offsets = np.cumsum([0] + [len(p.points) for p in items])
        cells = np.vstack([p.cells + o for p, o in zip(items, offsets)])
        keys = list(dict.fromkeys(k for p in items for k in p.cell_data))
        cell_data = {f"{item}_index": [np.concatenate([np.full(len(p.cells), i, np.int32) for i, p in enumerate(items)])]}
        for key in keys:
            cell_data[key] = [np.concatenate([np.broadcast_to(np.asarray(p.cell_data.get(key, np.nan), float),
                                                              (len(p.cells),)) for p in items])]
        field_data = {f"{item}_name:{name}": np.array([i], np.int32) for i, name in enumerate(names)}
        for key in dict.fromkeys(k for p in items for k in p.field_data):
            field_data[key] = np.array([float(p.field_data.get(key, np.nan)) for p in items])
        mesh = meshio.Mesh(np.vstack([p.points for p in items]), [(CELL_TYPES[part], cells)], cell_data=cell_data)
        out[part] = (mesh, field_data)
    return out
