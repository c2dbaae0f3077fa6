"""Fixed regions (Dirichlet conditions), selected by a box or by vertex indices, on all three
components or on chosen ones (rollers, symmetry planes: :func:`SymmetryPlane`).

A fixed region can be switched at run time. When it is (re-)enabled it fixes its vertices
*where they are at that moment* — this is how the inchworm's friction-switching legs are
modelled: fix the front, pull, fix the rear where it has moved to, release.
"""
import numpy as np

from .base import Dirichlet


class FixedRegion(Dirichlet):
    """Fix a set of vertices.

    Parameters
    ----------
    vertices : array of int, optional
        Vertex indices.
    box : (lo, hi), optional
        Select the vertices whose *rest* position lies in the axis-aligned box (inclusive,
        SOFA's BoxROI semantics), in metres: every node, a quadratic mesh's mid-edge nodes
        included (fixing only the corners would leave the edges between them free to bulge).
    enabled : bool
        Whether the region starts fixed. On attach it fixes the vertices at their current
        positions.
    name : str
        For reports.
    axes : str or sequence of int
        The components fixed: ``"xyz"`` (default, SOFA's FixedConstraint), or some of them, e.g.
        ``"z"`` (a roller on a floor: the vertices slide in x and y) or ``(0, 2)`` (SOFA's
        PartialFixedConstraint). The others are free and the targets' other columns unused.
    """

    def __init__(self, vertices=None, box=None, enabled=True, name="fixed", axes="xyz"):
        if (vertices is None) == (box is None):
            raise ValueError("give exactly one of vertices= or box=")
        self.axes = parse_axes(axes, name)
        self._given = None if vertices is None else np.unique(np.asarray(vertices, dtype=np.int64))
        self.box = None if box is None else (np.asarray(box[0], float), np.asarray(box[1], float))
        self.enabled = bool(enabled)
        self.name = name

    def attach(self, body):
        super().attach(body)
        self.vertices = selected_vertices(body, self._given, self.box, f"{self.name}: the fixed region")
        self.targets = body.positions[self.vertices]
        self._committed = self._requested = self.targets.copy()

    def enable(self):
        """Fix the vertices where they are now."""
        self.targets = self.body.positions[self.vertices]
        self._committed = self._requested = self.targets.copy()
        self.enabled = True

    def disable(self):
        """Release the vertices."""
        self.enabled = False

    def set_targets(self, targets):
        """Move the fixed vertices to prescribed positions (n_fixed, 3) at the next solve. If that
        solve needs load steps, the targets move there in increments from where the vertices
        are now."""
        targets = np.asarray(targets, float).reshape(len(self.vertices), 3)
        self._committed = self.body.positions[self.vertices]
        self._requested = targets.copy()
        self.targets = targets.copy()

    def control_values(self, which="applied"):
        targets = {"applied": self.targets, "requested": self._requested, "committed": self._committed}[which]
        return {"enabled": self.enabled, "targets": np.array(targets, float)}

    def set_control_values(self, values, which="requested"):
        targets = np.asarray(values["targets"], float).reshape(len(self.vertices), 3)
        if which == "requested":
            if bool(values["enabled"]) and not self.enabled:   # a switched-on region ramps from here
                self._committed = self.body.positions[self.vertices]
            self._requested = targets.copy()
        self.targets = targets.copy()
        self.enabled = bool(values["enabled"])

    def commit(self):
        self._committed = self._requested = self.targets.copy()


def FixedBox(lo, hi, enabled=True, name="fixed_box", axes="xyz") -> FixedRegion:
    """A :class:`FixedRegion` selecting the vertices inside the box ``[lo, hi]`` (metres)."""
    return FixedRegion(box=(lo, hi), enabled=enabled, name=name, axes=axes)


def SymmetryPlane(axis, position: float = 0.0, tolerance: float = 1e-9, name="symmetry") -> FixedRegion:
    """The symmetry condition on the plane ``x[axis] = position`` (metres): the vertices whose rest
    position lies on it (within ``tolerance``) keep their normal component there and slide freely
    in the plane, so a quarter (or half) model of a symmetric body and load equals the whole.

    Only planes normal to a coordinate axis: a slanted plane needs a rotated dof basis (not
    supported; rotate the mesh instead).
    """
    (a,) = parse_axes(axis, name) if not isinstance(axis, (int, np.integer)) else (int(axis),)
    if a not in (0, 1, 2):
        raise ValueError(f"{name}: axis must be 0, 1, 2 or 'x', 'y', 'z', got {axis!r}")
    lo, hi = np.full(3, -np.inf), np.full(3, np.inf)
    lo[a], hi[a] = position - tolerance, position + tolerance
    return FixedRegion(box=(lo, hi), name=name, axes=(a,))


def parse_axes(axes, name="fixed") -> tuple:
    """``"xz"``, ``"z"``, ``(0, 2)`` -> the sorted tuple of axis indices; ValueError naming the problem."""
    letters = {"x": 0, "y": 1, "z": 2}
    try:
        if isinstance(axes, str):
            out = tuple(sorted({letters[c] for c in axes.lower()}))
        else:
            out = tuple(sorted({int(a) for a in axes}))
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"{name}: axes must be letters of 'xyz' or indices 0-2, got {axes!r}") from None
    if not out or any(a not in (0, 1, 2) for a in out):
        raise ValueError(f"{name}: axes must be a non-empty choice of x, y, z (0-2), got {axes!r}")
    return out


def selected_vertices(body, given, box, what: str) -> np.ndarray:
    """The vertices ``given`` (checked against the body) or those whose rest position lies in
    ``box`` = (lo, hi) m; ValueError naming ``what`` when out of range or empty."""
    if given is not None:
        if len(given) and (given.min() < 0 or given.max() >= body.n_vertices):
            raise ValueError(f"{what}: vertex index out of range [0, {body.n_vertices})")
        vertices = given
    else:
        vertices = body.mesh.select_box(*box)
    if len(vertices) == 0:
        where = f" (box {np.asarray(box[0]).tolist()}..{np.asarray(box[1]).tolist()} m)" if box is not None else ""
        raise ValueError(f"{what} selects no vertex{where}")
    return vertices
