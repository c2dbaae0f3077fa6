"""The procedural inchworm body: two solid end blocks joined by a diamond-lattice middle.

Geometry (all in millimetres, the CAD edge; :func:`make_inchworm_mesh` returns metres)::

      z                 rear block      diamond grid (through-holes along y)      front block
      ^            +-----------+---------------------------------------------+-----------+
      |            |           | \\/  \\/  \\/  \\/  \\/  \\/   (top triangles)   |           |
      |            |           | <>  <>  <>  <>  <>  <>  <>  (diamonds)        |           |
      |            |           | /\\  /\\  /\\  /\\  /\\  /\\   (bottom triangles) |           |
      |            |           |  solid bottom plate (cables run inside it)  |           |
      +--> x       +-----------+---------------------------------------------+-----------+
                 -L/2                                                                  +L/2

The side profile (x–z) is a rectangle minus the lattice holes; it is extruded through the width
(y), so the surface is a watertight prism by construction (manifold3d booleans).
"""
from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...errors import MeshError
from ...units import MM

if TYPE_CHECKING:
    import trimesh

FRONT, GRID, REAR = 0, 1, 2
REGION_NAMES = {FRONT: "front", GRID: "grid", REAR: "rear"}
#: Radius-edge bound used when the default bound cannot reach a coarse ``target_tets``.
COARSE_RADIUS_EDGE = 2.0


@dataclass(frozen=True)
class InchwormBodyParams:
    """Dimensions of the inchworm body, in millimetres.

    The body lies along +x (front at +x), centred at the origin in x and y, bottom face at z = 0.

    Parameters
    ----------
    length_mm : float
        Total length along x (120 mm).
    width_mm : float
        Width along y (36 mm).
    height_mm : float
        Height along z (22 mm).
    front_block_mm, rear_block_mm : float
        Lengths of the solid end blocks (18 mm each); the motor sits in the front block, the cable
        anchors in the rear block, the legs under both.
    bottom_plate_mm : float
        Thickness of the solid plate under the lattice (7 mm). The cables run inside it, so it
        must exceed ``cable_z_mm`` plus the cable's material cover.
    top_skin_mm : float
        Thickness of the solid skin above the lattice (3 mm; thinner skins give more sliver tets
        at the default resolution). Lattice band = height - plate - skin = 12 mm.
    n_cells : int
        Number of full diamonds along the grid (7 → pitch 12 mm for the defaults, so with the
        12 mm band the struts run at 45 deg and the diamonds are 7 x 7 mm squares). Between
        neighbouring diamonds a triangular half-cell opens at the top and at the bottom of the
        lattice band, so the band is a true crossed-strut diamond lattice that folds when the
        cables pull (arching the middle and bringing the end blocks together).
    web_mm : float
        Perpendicular thickness of the lattice struts (3.5 mm). With the default mesh
        (~4,000 tets, edge ~5 mm) each strut is at least one tet thick; the diamonds are 7 mm and
        the half-cell triangles 7 x 3.5 mm, so no sliver holes (default mesh: min dihedral ~5 deg).
    cable_z_mm : float
        Height of the cables above the bottom face (4.5 mm).
    cable_inset_mm : float
        Distance of each cable from its side face: cables at ``y = ±(width/2 - inset)`` (5 mm).
    cable_spacing_mm : float
        Spacing of the cable polyline points (5 mm).
    foot_box_height_mm : float
        Height of the fixed/contact boxes under each end block (2 mm).
    """

    length_mm: float = 120.0
    width_mm: float = 36.0
    height_mm: float = 22.0
    front_block_mm: float = 18.0
    rear_block_mm: float = 18.0
    bottom_plate_mm: float = 7.0
    top_skin_mm: float = 3.0
    n_cells: int = 7
    web_mm: float = 3.5
    cable_z_mm: float = 4.5
    cable_inset_mm: float = 5.0
    cable_spacing_mm: float = 5.0
    foot_box_height_mm: float = 2.0

    def __post_init__(self):
        positive = ["length_mm", "width_mm", "height_mm", "front_block_mm", "rear_block_mm",
                    "bottom_plate_mm", "top_skin_mm", "web_mm", "cable_spacing_mm", "foot_box_height_mm"]
        for name in positive:
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise MeshError(f"InchwormBodyParams.{name} must be positive and finite, got {value}")
        if int(self.n_cells) < 1:
            raise MeshError(f"InchwormBodyParams.n_cells must be >= 1, got {self.n_cells}")
        if self.grid_length_mm <= 0:
            raise MeshError(f"end blocks ({self.rear_block_mm} + {self.front_block_mm} mm) leave no room "
                            f"for the grid in a {self.length_mm} mm body")
        if self.lattice_height_mm <= 0:
            raise MeshError(f"bottom plate + top skin ({self.bottom_plate_mm} + {self.top_skin_mm} mm) "
                            f"fill the whole {self.height_mm} mm height")
        if self._hole_scale() <= 0.05:
            raise MeshError(f"web_mm={self.web_mm} is too thick for {self.n_cells} cells: the diamond holes vanish")
        if not 0 < self.cable_z_mm < self.bottom_plate_mm:
            raise MeshError(f"cable_z_mm={self.cable_z_mm} must lie inside the bottom plate (0, {self.bottom_plate_mm})")
        if not 0 < self.cable_inset_mm < self.width_mm / 2:
            raise MeshError(f"cable_inset_mm={self.cable_inset_mm} must be in (0, width/2)")

    # ------------------------------------------------------------------ derived sizes (mm)
    @property
    def grid_length_mm(self) -> float:
        return self.length_mm - self.front_block_mm - self.rear_block_mm

    @property
    def lattice_height_mm(self) -> float:
        return self.height_mm - self.bottom_plate_mm - self.top_skin_mm

    @property
    def rear_end_x_mm(self) -> float:
        """x where the rear block ends and the grid begins."""
        return -self.length_mm / 2 + self.rear_block_mm

    @property
    def front_start_x_mm(self) -> float:
        """x where the grid ends and the front block begins."""
        return self.length_mm / 2 - self.front_block_mm

    @property
    def cell_pitch_mm(self) -> float:
        return self.grid_length_mm / int(self.n_cells)

    def _hole_scale(self) -> float:
        """Scale of a hole relative to its lattice cell (rhombus shrunk by web/2 on every edge)."""
        a, b = self.cell_pitch_mm / 2, self.lattice_height_mm / 2  # half diagonals of a cell
        inradius = a * b / np.hypot(a, b)
        return 1.0 - (self.web_mm / 2) / inradius

    def hole_polygons_mm(self) -> list[np.ndarray]:
        """The lattice holes in the side (x, z) plane, each a counter-clockwise (k, 2) polygon, mm."""
        k = self._hole_scale()
        a, b = k * self.cell_pitch_mm / 2, k * self.lattice_height_mm / 2
        z0, z1 = self.bottom_plate_mm, self.height_mm - self.top_skin_mm
        zc = (z0 + z1) / 2
        holes = []
        for i in range(int(self.n_cells)):
            xc = self.rear_end_x_mm + (i + 0.5) * self.cell_pitch_mm
            holes.append(np.array([[xc, zc - b], [xc + a, zc], [xc, zc + b], [xc - a, zc]]))
        for i in range(1, int(self.n_cells)):
            xc = self.rear_end_x_mm + i * self.cell_pitch_mm
            holes.append(np.array([[xc - a, z0], [xc + a, z0], [xc, z0 + b]]))  # bottom triangle
            holes.append(np.array([[xc - a, z1], [xc, z1 - b], [xc + a, z1]]))  # top triangle
        return holes

    def as_dict(self) -> dict:
        return asdict(self)


def make_inchworm_surface(params: InchwormBodyParams | None = None, half: bool = False) -> trimesh.Trimesh:
    """Watertight, outward-oriented surface of the body, in millimetres (with ``half=True`` only
    its left half, y >= 0, closed by the plane y = 0)."""
    import manifold3d
    import trimesh   # here, not at import: 0.4 s that a robot built from a cached mesh never needs

    p = params or InchwormBodyParams()
    L, W, H = p.length_mm, p.width_mm, p.height_mm
    profile = manifold3d.CrossSection([np.array([[-L / 2, 0.0], [L / 2, 0.0], [L / 2, H], [-L / 2, H]])])
    holes = manifold3d.CrossSection.batch_boolean(
        [manifold3d.CrossSection([poly]) for poly in p.hole_polygons_mm()], manifold3d.OpType.Add)
    profile = profile - holes
    # Extrude the (x, z) profile along its normal, then rotate +90 deg about x: (u, v, w) -> (u, -w, v).
    depth = W / 2 if half else W
    solid = manifold3d.Manifold.extrude(profile, depth).rotate((90.0, 0.0, 0.0)).translate((0.0, depth / 2 if not half else W / 2, 0.0))
    out = solid.to_mesh64()
    mesh = trimesh.Trimesh(np.asarray(out.vert_properties)[:, :3], np.asarray(out.tri_verts), process=True)
    if not mesh.is_watertight or mesh.volume <= 0:
        raise MeshError("inchworm surface came out open or inverted (manifold3d); check the parameters")
    return mesh


def inchworm_region_labels(params: InchwormBodyParams | None, points_m) -> np.ndarray:
    """Region label of each point (typically tet centroids), in metres: 0 front, 1 grid, 2 rear."""
    p = params or InchwormBodyParams()
    x_mm = np.asarray(points_m, dtype=float)[:, 0] / MM
    labels = np.full(len(x_mm), GRID, dtype=np.int32)
    labels[x_mm >= p.front_start_x_mm] = FRONT
    labels[x_mm <= p.rear_end_x_mm] = REAR
    return labels


def cable_path_mm(params: InchwormBodyParams | None = None, side: str = "left") -> np.ndarray:
    """Cable polyline from the rear anchor to the front pull point, (k, 3) in mm.

    ``side="left"`` is +y, ``"right"`` is -y. The cable runs straight along x at height
    ``cable_z_mm``, from the middle of the rear block to the middle of the front block (where the
    motor sits), with points about ``cable_spacing_mm`` apart; it lies inside the bottom plate, so
    every point is inside material.
    """
    p = params or InchwormBodyParams()
    if side not in ("left", "right"):
        raise ValueError(f"side must be 'left' or 'right', got {side!r}")
    y = (p.width_mm / 2 - p.cable_inset_mm) * (1.0 if side == "left" else -1.0)
    x0 = -p.length_mm / 2 + p.rear_block_mm / 2
    x1 = p.length_mm / 2 - p.front_block_mm / 2
    n = max(2, int(np.ceil((x1 - x0) / p.cable_spacing_mm)) + 1)
    x = np.linspace(x0, x1, n)
    return np.column_stack([x, np.full(n, y), np.full(n, p.cable_z_mm)])


def front_box_mm(params: InchwormBodyParams | None = None, margin_mm: float = 0.5):
    """``(lo, hi)`` box (mm) covering the bottom ``foot_box_height_mm`` of the front block, grown by
    ``margin_mm`` outward so that boundary vertices are caught robustly."""
    p = params or InchwormBodyParams()
    m = margin_mm
    lo = np.array([p.front_start_x_mm, -p.width_mm / 2 - m, -m])
    hi = np.array([p.length_mm / 2 + m, p.width_mm / 2 + m, p.foot_box_height_mm])
    return lo, hi


def rear_box_mm(params: InchwormBodyParams | None = None, margin_mm: float = 0.5):
    """``(lo, hi)`` box (mm) covering the bottom ``foot_box_height_mm`` of the rear block."""
    p = params or InchwormBodyParams()
    m = margin_mm
    lo = np.array([-p.length_mm / 2 - m, -p.width_mm / 2 - m, -m])
    hi = np.array([p.rear_end_x_mm, p.width_mm / 2 + m, p.foot_box_height_mm])
    return lo, hi


def sole_vertices(mesh, params: InchwormBodyParams | None = None, foot: str = "front",
                  tolerance_mm: float = 1e-6) -> np.ndarray:
    """Indices of the vertices on a foot's sole: the bottom face z = 0 of the end block
    (``foot`` "front" or "rear"), its edges included, every node of it (a quadratic mesh's
    mid-edge nodes too): a fixed patch of the body's surface, resolved by every mesh's nodes
    (unlike :func:`front_box_mm`'s bottom 2 mm, which holds a layer of nodes as deep as the mesh
    puts them). The meshes do not follow the block's end with their edges, so the patch ends
    there to within an element, as the material regions (labelled by tet centroid) do.

    Parameters
    ----------
    mesh : TetMesh
        In metres, the body as :func:`make_inchworm_mesh` places it (bottom face at z = 0).
    tolerance_mm : float
        How far from the face a node may lie and still be on it (mm).
    """
    p = params or InchwormBodyParams()
    if foot not in ("front", "rear"):
        raise ValueError(f"foot must be 'front' or 'rear', got {foot!r}")
    x_mm = np.asarray(mesh.vertices, float) / MM
    tol = tolerance_mm
    on_bottom = np.abs(x_mm[:, 2]) <= tol
    if foot == "front":
        under = x_mm[:, 0] >= p.front_start_x_mm - tol
    else:
        under = x_mm[:, 0] <= p.rear_end_x_mm + tol
    found = np.flatnonzero(on_bottom & under)
    if len(found) < 3:
        raise MeshError(f"the {foot} foot's sole (z = 0 under the {foot} block) holds {len(found)} mesh nodes; "
                        "is the mesh the inchworm's, in metres, with its bottom face at z = 0?")
    return found


def make_inchworm_mesh(params: InchwormBodyParams | None = None, target_tets: int | None = 4000, *,
                       max_volume_mm3: float | None = None, min_dihedral: float | None = None,
                       radius_edge: float | None = None, cache: bool = True, symmetric: bool = True,
                       shipped: bool = True, order: int = 1):
    """Tetrahedral mesh of the inchworm body, in metres, with regions front/grid/rear.

    The meshes of the default body at the sizes the presets, scenes, tests and benchmarks use
    (:data:`softsim.apps.inchworm.shipped.SHIPPED_TARGETS`) are shipped with the package, so they do not
    depend on the installed TetGen / trimesh / manifold3d; with the default arguments such a size
    is read from the package (content hash verified), never regenerated.

    Parameters
    ----------
    params : InchwormBodyParams, optional
        Dimensions (defaults if omitted).
    target_tets : int, optional
        Approximate number of tets (default 4,000). Ignored when ``max_volume_mm3`` is given.
    max_volume_mm3 : float, optional
        Largest tet volume in mm³ instead of a target count.
    min_dihedral, radius_edge : float, optional
        Quality bounds (defaults of :func:`~softsim.mesh.tetrahedralize.tetrahedralize`). If
        ``radius_edge`` is not given and the default bound cannot get as coarse as ``target_tets``
        (below ~2,900 tets for the default body), :data:`COARSE_RADIUS_EDGE` is used instead.
    cache : bool
        Reuse a cached mesh for the same parameters and settings (see :mod:`softsim.mesh.cache`).
        Shipped meshes never go through the cache.
    symmetric : bool
        Mesh the left half and mirror it (default), so the mesh is exactly symmetric about y = 0
        and equal cable pulls walk straight (see :mod:`softsim.mesh.symmetry`).
    shipped : bool
        Return the shipped mesh when one matches the parameters and settings (default). With
        ``False`` the mesh is generated (or taken from the cache) with the installed mesher, and a
        :class:`~softsim.apps.inchworm.shipped.ShippedMeshWarning` names the difference if it differs from
        the shipped one.
    order : {1, 2}
        Element order: 1 linear tets (default), 2 the quadratic (10-node) mesh of that linear mesh
        (:func:`quadratic_inchworm_mesh`).

    Returns
    -------
    TetMesh
        ``regions`` labels 0 "front", 1 "grid", 2 "rear" by tet centroid; ``mesh.provenance`` is a
        dict saying where it comes from (``source``: "shipped", "generated" or "cache"; generator
        parameters, settings, mesher versions, ``sha256`` content hash, counts).

    Raises
    ------
    MeshError
        If the shipped file is corrupted (its content differs from the recorded hash).
    """
    from ...mesh import cache as mesh_cache
    from . import shipped as shipped_meshes
    from ...mesh.tetrahedralize import DEFAULT_MIN_DIHEDRAL_DEG, DEFAULT_RADIUS_EDGE

    if order not in (1, 2):
        raise ValueError(f"order must be 1 (linear tets) or 2 (quadratic tets), got {order!r}")
    if order == 2:
        return quadratic_inchworm_mesh(make_inchworm_mesh(
            params, target_tets, max_volume_mm3=max_volume_mm3, min_dihedral=min_dihedral, radius_edge=radius_edge,
            cache=cache, symmetric=symmetric, shipped=shipped))
    p = params or InchwormBodyParams()
    settings = shipped_meshes.inchworm_settings(target_tets, max_volume_mm3, min_dihedral, radius_edge, symmetric)
    entry = shipped_meshes.find_shipped(p, settings)
    if shipped and entry is not None:
        return shipped_meshes.load_shipped(entry)
    if max_volume_mm3 is not None:
        target_tets = None
    legacy = {"target_tets": target_tets, "max_volume": max_volume_mm3,
              "min_dihedral": DEFAULT_MIN_DIHEDRAL_DEG if min_dihedral is None else float(min_dihedral),
              "radius_edge": DEFAULT_RADIUS_EDGE if radius_edge is None else float(radius_edge)}
    key = mesh_cache.cache_key(repr(sorted(p.as_dict().items())).encode(),
                               {"kind": "inchworm", "symmetric": bool(symmetric), **legacy})
    mesh = mesh_cache.load(key) if cache else None
    if mesh is not None:
        mesh.provenance = shipped_meshes.provenance(mesh, p, settings, source="cache")
    else:
        mesh = generate_inchworm_mesh(p, settings)
        if cache:
            mesh_cache.store(key, mesh)
    if entry is not None:
        shipped_meshes.warn_if_differs(mesh, entry)
    return mesh


def quadratic_inchworm_mesh(linear):
    """The quadratic (10-node) mesh of a linear inchworm mesh, with its provenance.

    The body is polyhedral (boxes and a diamond lattice of flat struts), so every boundary
    mid-edge node already lies on the body's surface: nothing is snapped (snapping the shipped
    meshes to :func:`make_inchworm_surface` moves no node by more than 1e-11 mm). The mesh stays
    mirror symmetric. ``mesh.provenance`` is the linear mesh's with ``element_order`` 2 and the
    linear mesh's hash as ``linear_sha256``.
    """
    from ...mesh.quadratic import to_quadratic

    mesh = to_quadratic(linear)
    provenance = dict(getattr(linear, "provenance", None) or {})
    provenance["linear_sha256"] = provenance.get("sha256")
    provenance["element_order"] = 2
    provenance["n_vertices"], provenance["n_tets"] = int(mesh.n_vertices), int(mesh.n_tets)
    mesh.provenance = provenance
    return mesh


def generate_inchworm_mesh(params: InchwormBodyParams, settings: dict):
    """Tetrahedralise the body with the installed mesher (no shipped file, no cache).

    Parameters
    ----------
    params : InchwormBodyParams
    settings : dict
        As made by :func:`softsim.apps.inchworm.shipped.inchworm_settings`.

    Returns
    -------
    TetMesh
        With ``mesh.provenance`` (``source`` "generated").
    """
    from . import shipped as shipped_meshes
    from ...mesh.tetrahedralize import DEFAULT_RADIUS_EDGE, tetrahedralize

    p = params
    symmetric = settings["symmetric"]
    target_tets = settings["target_tets"]
    tet = {"target_tets": target_tets, "max_volume": settings["max_volume_mm3"],
           "min_dihedral": settings["min_dihedral_deg"],
           "radius_edge": DEFAULT_RADIUS_EDGE if settings["radius_edge"] is None else settings["radius_edge"]}
    surface = make_inchworm_surface(p, half=symmetric)
    if symmetric and target_tets is not None:
        tet["target_tets"] = max(1, target_tets // 2)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mesh = tetrahedralize(surface, units="mm", **tet)
    if settings["radius_edge"] is None and any("not reached" in str(w.message) for w in caught):
        # The default radius-edge bound floors the count (~2,900 tets for the default body); a
        # coarser target needs the looser bound (min dihedral stays ~5 deg for the default body).
        tet["radius_edge"] = COARSE_RADIUS_EDGE
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            mesh = tetrahedralize(surface, units="mm", **tet)
    for w in caught:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if symmetric:
        from ...mesh.symmetry import mirror_merge
        mesh = mirror_merge(mesh, axis=1, plane=0.0)
    centroids = mesh.vertices[mesh.tets].mean(axis=1)
    mesh.regions = inchworm_region_labels(p, centroids)
    mesh.region_names = dict(REGION_NAMES)
    mesh.provenance = shipped_meshes.provenance(mesh, p, settings, radius_edge_used=tet["radius_edge"])
    mesh.provenance["mesher_warnings"] = [str(w.message) for w in caught]
    return mesh
