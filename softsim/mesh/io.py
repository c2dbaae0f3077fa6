"""Reading and writing meshes.

* Surfaces (STL, OBJ, PLY, OFF) are read with trimesh, checked and tetrahedralised
  (:func:`~softsim.mesh.tetrahedralize.tetrahedralize`); results are cached
  (:mod:`softsim.mesh.cache`), so the second load is instant.
* Volume meshes (legacy VTK, XML VTU, Gmsh MSH, XDMF, Medit) are read with meshio. Only the
  tetrahedra are kept (SOFA files mix vertices, lines and triangles in); quadratic tets
  (``tetra10``, VTK_QUADRATIC_TETRA) stay quadratic (``order=1`` keeps their corners only). The
  file format is sniffed from the content, so an XML VTU named ``.vtk`` still loads.
* :func:`save_mesh` writes VTU/VTK/MSH with the region labels as cell data ``region`` (VTU, VTK)
  or Gmsh physical tags (MSH 2.2); region names are kept in VTU field data and MSH physical names.
  A quadratic mesh is written as ``tetra10`` cells (VTK type 24, which ParaView draws curved).
  A VTU also keeps the mesh's named boundary surfaces (e.g. a cavity wall ``cavity_0``) as a
  ``triangle`` cell block with cell data ``surface`` (the surface's index; -1 on tets,
  ``region`` is -1 on triangles) and field data ``surface_name:<name>``.

Length units: every file softsim writes is in metres by default (SI, as the simulator's own
VTU output); ``units="mm"`` (``softsim mesh --out-units mm``) is the explicit choice. VTU files
carry their unit as field data, visible in ParaView's Information panel: ``length_unit:<unit>``
and ``softsim_metres_per_unit`` (the scale), which :func:`load_mesh` honours when ``units`` is
not given; MSH files carry ``length_unit:<unit>`` as an empty dimension-0 physical name. Legacy
VTK files carry no unit; untagged volume files and surfaces (CAD files) are read as ``units``,
"mm" by default. :class:`TetMesh` is always in metres.
"""
from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from ..errors import MeshError
from ..units import length_scale
from . import cache as mesh_cache
from .tetmesh import TetMesh
from .tetrahedralize import DEFAULT_MIN_DIHEDRAL_DEG, DEFAULT_RADIUS_EDGE, TetSettings, tetrahedralize

SURFACE_SUFFIXES = {".stl": "stl", ".obj": "obj", ".ply": "ply", ".off": "off"}
VOLUME_SUFFIXES = {".vtk": "vtk", ".vtu": "vtu", ".msh": "gmsh", ".xdmf": "xdmf", ".xmf": "xdmf",
                   ".mesh": "medit"}
WRITE_FORMATS = {".vtu": "vtu", ".vtk": "vtk", ".msh": "gmsh"}
DEFAULT_UNITS = "mm"
#: Length unit of the files softsim writes unless told otherwise.
WRITE_UNITS = "m"
#: Field-data key recording metres per file unit in files written by :func:`save_mesh`.
UNIT_FIELD = "softsim_metres_per_unit"
#: Field-data key prefix naming the length unit (``length_unit:m``), for people and ParaView.
UNIT_NAME_PREFIX = "length_unit:"
#: Field-data key prefix naming boundary surfaces (``surface_name:cavity_0``) in VTU files.
SURFACE_NAME_PREFIX = "surface_name:"
#: Field-data key prefix naming region labels in VTU/VTK files written by :func:`save_mesh`.
REGION_NAME_PREFIX = "region_name:"
#: Cell-data keys read as region labels, in order of preference.
REGION_KEYS = ("region", "gmsh:physical", "CellEntityIds", "medit:ref", "RegionId", "tetgen:ref")
#: Plausible body size (bounding-box diagonal) in metres; outside it a unit mistake is likely.
PLAUSIBLE_SIZE_M = (1e-3, 10.0)


def detect_format(path) -> tuple[str, str]:
    """``(kind, format)`` of a mesh file: kind is ``"surface"`` or ``"volume"``, format a meshio /
    trimesh name. Content is sniffed first (XML VTU/XDMF, legacy VTK, Gmsh), then the suffix.

    Raises
    ------
    MeshError
        Missing or empty file, or an unknown format.
    """
    path = Path(path)
    if not path.exists():
        raise MeshError(f"mesh file not found: {path}")
    if not path.is_file():
        raise MeshError(f"not a file: {path}")
    if path.stat().st_size == 0:
        raise MeshError(f"mesh file is empty: {path}")
    with open(path, "rb") as f:
        head = f.read(4096)
    stripped = head.lstrip()
    if stripped.startswith(b"<"):
        if b"<VTKFile" in head and b"UnstructuredGrid" in head:
            return "volume", "vtu"
        if b"<Xdmf" in head or b"<Xdmf".lower() in head.lower():
            return "volume", "xdmf"
    if head.startswith(b"# vtk DataFile"):
        return "volume", "vtk"
    if stripped.startswith(b"$MeshFormat"):
        return "volume", "gmsh"
    suffix = path.suffix.lower()
    if suffix in SURFACE_SUFFIXES:
        return "surface", SURFACE_SUFFIXES[suffix]
    if suffix in VOLUME_SUFFIXES:
        return "volume", VOLUME_SUFFIXES[suffix]
    known = sorted(SURFACE_SUFFIXES) + sorted(VOLUME_SUFFIXES)
    raise MeshError(f"unknown mesh format {suffix or '(no suffix)'!r} for {path.name}; expected one of {known}")


def load_surface(path):
    """Read a triangle surface (file units, nothing repaired) as a ``trimesh.Trimesh``."""
    import trimesh

    path = Path(path)
    kind, fmt = detect_format(path)
    if kind != "surface":
        raise MeshError(f"{path.name} is a volume mesh ({fmt}), not a surface")
    if fmt == "stl":
        _check_stl(path)
    try:
        loaded = trimesh.load(path, file_type=fmt, force="mesh", process=False)
    except Exception as exc:
        raise MeshError(f"could not read {path.name} as {fmt.upper()}: the file is malformed or truncated "
                        f"({type(exc).__name__}: {exc})") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise MeshError(f"{path.name} contains no triangles")
    return loaded


def _check_stl(path: Path):
    """Check an STL's framing before parsing: a binary STL must be exactly 84 + 50·n bytes for
    the n triangles its header announces, an ASCII STL must end with ``endsolid``."""
    size = path.stat().st_size
    with open(path, "rb") as f:
        head = f.read(84)
    if len(head) == 84:
        n = int(np.frombuffer(head[80:84], dtype="<u4")[0])
        if size == 84 + 50 * n:
            if n == 0:
                raise MeshError(f"{path.name}: binary STL with 0 triangles")
            return
    with open(path, "rb") as f:
        f.seek(max(0, size - 1024))
        tail = f.read()
    if head.lstrip().lower().startswith(b"solid"):
        if b"endsolid" in tail.lower():
            return
        raise MeshError(f"{path.name}: ASCII STL ends without 'endsolid' ({size} bytes): the file is truncated")
    if len(head) == 84:
        raise MeshError(f"{path.name}: binary STL header announces {n} triangles ({84 + 50 * n} bytes) but the "
                        f"file has {size} bytes: the file is truncated or not an STL")
    raise MeshError(f"{path.name}: {size} bytes is too short for an STL: the file is truncated")


def load_mesh(path, *, units: str | None = None, max_volume: float | None = None,
              target_tets: int | None = None, min_dihedral: float = DEFAULT_MIN_DIHEDRAL_DEG,
              radius_edge: float = DEFAULT_RADIUS_EDGE, fix_orientation: bool = False,
              cache: bool = True, region_map=None, engine: str = "tetgen", order: int | None = None,
              region_sizes: dict | None = None) -> TetMesh:
    """Load a surface (tetrahedralised) or volume mesh as a :class:`TetMesh` in metres.

    Parameters
    ----------
    path : str or Path
        STL/OBJ/PLY/OFF surface, or VTK/VTU/MSH/XDMF/MESH volume mesh.
    units : {"mm", "m", "cm"}, optional
        Length unit of the file. Default: the unit tagged in the file (VTU/MSH written by softsim),
        else ``"mm"``.
    max_volume : float, optional
        Surfaces only: largest tet volume in ``units``³ (e.g. mm³).
    target_tets : int, optional
        Surfaces only: approximate number of tets (exclusive with ``max_volume``). Neither given:
        the default density (:func:`~softsim.mesh.sizing.default_element_size`: at least 3
        elements through the thinnest wall, 20 along the bounding-box diagonal).
    min_dihedral, radius_edge : float
        Surfaces only: quality bounds (degrees; circumradius / shortest edge).
    fix_orientation : bool
        Volume meshes only: flip inverted tets instead of raising.
    cache : bool
        Surfaces only: reuse / store the result in the mesh cache (multi-shell surfaces, whose
        meshes carry named ``surfaces``, are always meshed afresh: the cache keeps none).
    engine : {"tetgen", "tetwild"}
        Surfaces only: mesher; ``"tetwild"`` (optional pytetwild) copes with dirty surfaces.
    region_map : dict, str, Path or False, optional
        Surfaces only: region boxes labelling the tets (see :func:`apply_region_map`). Default: the
        sidecar ``<stem>.json`` next to the surface if it has a ``"region_map"`` entry (as
        ``meshes/inchworm_body.json`` does); ``False`` disables it.
    region_sizes : dict, optional
        Surfaces of several bodies only: element size per body, ``{"body_1": 0.5}`` in ``units``
        (see :func:`~softsim.mesh.tetrahedralize.tetrahedralize`).
    order : {None, 1}, optional
        Volume meshes only: ``None`` keeps the file's elements (quadratic ``tetra10`` cells make a
        quadratic mesh), ``1`` keeps only the corners of quadratic cells. (A quadratic mesh from a
        linear one: :func:`~softsim.mesh.quadratic.to_quadratic`.)

    Returns
    -------
    TetMesh

    Raises
    ------
    MeshError
        Missing/empty/unreadable file, unknown format, unusable surface (open, inconsistent winding,
        self-intersecting), TetGen failure, no tetrahedra, NaN/inf coordinates, zero-volume or
        inverted tets (unless ``fix_orientation``).

    Warns
    -----
    UserWarning
        If the mesh is implausibly large or small for the stated units.
    """
    path = Path(path)
    if order not in (None, 1):
        raise MeshError(f"order must be None (as in the file) or 1 (corners only), got {order!r}; "
                        "make a quadratic mesh with softsim.mesh.to_quadratic")
    kind, fmt = detect_format(path)
    if units is not None:
        length_scale(units)  # validate early
    if kind == "surface":
        mesh = _load_and_tetrahedralize(path, units or DEFAULT_UNITS, max_volume, target_tets,
                                        min_dihedral, radius_edge, cache, engine, region_sizes)
        _warn_if_implausible(mesh, path, units or DEFAULT_UNITS)
        region_map = find_region_map(path) if region_map is None else region_map
        if region_map:
            mesh = apply_region_map(mesh, region_map)
        return mesh
    if max_volume is not None or target_tets is not None:
        warnings.warn(f"{path.name} is already a volume mesh; max_volume/target_tets are ignored", stacklevel=2)
    if region_sizes:
        raise MeshError(f"{path.name} is already a volume mesh: region_sizes apply to surfaces only")
    mesh, file_units = _read_volume(path, fmt, units, fix_orientation, order)
    _warn_if_implausible(mesh, path, file_units)
    return mesh


def find_region_map(path) -> dict | None:
    """The ``"region_map"`` entry of the sidecar ``<stem>.json`` next to ``path``, if any."""
    sidecar = Path(path).with_suffix(".json")
    if not sidecar.is_file():
        return None
    try:
        data = json.loads(sidecar.read_text())
    except (OSError, ValueError) as exc:
        raise MeshError(f"region sidecar {sidecar.name} is not valid JSON: {exc}") from exc
    return data.get("region_map") if isinstance(data, dict) else None


def apply_region_map(mesh: TetMesh, region_map) -> TetMesh:
    """Label tets by the first region box containing their centroid (inclusive bounds).

    Parameters
    ----------
    mesh : TetMesh
    region_map : dict, str or Path
        ``{"units": "mm", "names": {"0": "front", ...}, "default": 1,
        "boxes": [{"label": 0, "lo": [x, y, z], "hi": [x, y, z]}, ...]}`` (or a JSON file holding
        it, at top level or under ``"region_map"``). Unmatched tets get ``default`` (0 if absent).

    Returns
    -------
    TetMesh
        The same mesh with ``regions`` and ``region_names`` set.
    """
    if isinstance(region_map, (str, Path)):
        try:
            data = json.loads(Path(region_map).read_text())
        except (OSError, ValueError) as exc:
            raise MeshError(f"cannot read region map {region_map}: {exc}") from exc
        region_map = data.get("region_map", data)
    try:
        scale = length_scale(region_map.get("units", DEFAULT_UNITS))
        centroids = mesh.vertices[mesh.corner_tets].mean(axis=1) / scale
        labels = np.full(mesh.n_tets, int(region_map.get("default", 0)), dtype=np.int32)
        assigned = np.zeros(mesh.n_tets, dtype=bool)
        for box in region_map["boxes"]:
            lo, hi = np.asarray(box["lo"], dtype=float), np.asarray(box["hi"], dtype=float)
            inside = ~assigned & np.all((centroids >= lo) & (centroids <= hi), axis=1)
            labels[inside] = int(box["label"])
            assigned |= inside
        names = {int(k): str(v) for k, v in region_map.get("names", {}).items()}
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise MeshError(f"malformed region map ({type(exc).__name__}: {exc}); expected "
                        "{'units', 'names', 'default', 'boxes': [{'label', 'lo', 'hi'}]}") from exc
    mesh.regions = labels
    mesh.region_names = names
    return mesh


def _load_and_tetrahedralize(path, units, max_volume, target_tets, min_dihedral, radius_edge, use_cache, engine,
                             region_sizes=None):
    settings = TetSettings(max_volume, target_tets, float(min_dihedral), float(radius_edge), engine)
    params = {"kind": "surface", "units": units, **settings.as_dict()}
    if max_volume is None and target_tets is None and engine == "tetgen":
        params["default_size"] = "sizing-v1"  # the default density (softsim.mesh.sizing) made it
    if region_sizes:
        params["region_sizes"] = sorted((str(k), float(v)) for k, v in region_sizes.items())
    key = mesh_cache.cache_key(path.read_bytes(), params)
    if use_cache:
        hit = mesh_cache.load(key)
        if hit is not None:
            return hit
    surface = load_surface(path)
    try:
        mesh = tetrahedralize(surface, max_volume=max_volume, target_tets=target_tets, min_dihedral=min_dihedral,
                              radius_edge=radius_edge, units=units, engine=engine,
                              **({"region_sizes": region_sizes} if region_sizes else {}))
    except MeshError as exc:
        raise MeshError(f"{path.name}: {exc}") from exc
    if use_cache and not mesh.surfaces:  # the cache keeps no named surfaces: multi-shell meshes are redone
        mesh_cache.store(key, mesh)
    return mesh


def _read_volume(path, fmt, units, fix_orientation, order=None):
    import meshio

    try:
        data = meshio.read(path, file_format=fmt)
    except (Exception, SystemExit) as exc:  # meshio's legacy VTK reader calls sys.exit on bad headers
        raise MeshError(f"could not read {path.name} as {fmt.upper()}: {exc or type(exc).__name__}") from None
    blocks, labels, triangles = [], [], []
    kinds = {b.type for b in data.cells} & {"tetra", "tetra10"}
    if kinds == {"tetra", "tetra10"} and order is None:
        raise MeshError(f"{path.name} mixes linear (tetra) and quadratic (tetra10) tetrahedra; load it with "
                        "order=1 to keep the corners of all")
    nodes = 10 if kinds == {"tetra10"} and order is None else 4
    for i, block in enumerate(data.cells):
        if block.type in ("triangle", "triangle6") and "surface" in data.cell_data:
            triangles.append((np.asarray(block.data)[:, :3], np.asarray(data.cell_data["surface"][i]).ravel()))
        if block.type not in ("tetra", "tetra10"):
            continue
        tets = np.asarray(block.data)[:, :nodes]
        blocks.append(tets)
        labels.append(_block_regions(data, i, len(tets)))
    if not blocks:
        types = sorted({b.type for b in data.cells}) or ["none"]
        raise MeshError(f"{path.name} contains no tetrahedra (cell types: {', '.join(types)})")
    recorded = data.field_data.get(UNIT_FIELD)
    tagged = [k[len(UNIT_NAME_PREFIX):] for k in data.field_data if k.startswith(UNIT_NAME_PREFIX)]
    if units is None and recorded is not None:
        scale, file_units = float(np.ravel(recorded)[0]), _unit_name(float(np.ravel(recorded)[0]))
    elif units is None and tagged:
        file_units = tagged[0]
        try:
            scale = length_scale(file_units)
        except (ValueError, KeyError) as exc:
            raise MeshError(f"{path.name}: unknown length unit tag {file_units!r}: {exc}") from None
    else:
        file_units = units or DEFAULT_UNITS
        scale = length_scale(file_units)
    names = _region_names(data.field_data)
    surface_names = {int(np.ravel(v)[0]): k[len(SURFACE_NAME_PREFIX):] for k, v in data.field_data.items()
                     if k.startswith(SURFACE_NAME_PREFIX)}
    surfaces = {}
    for tris, ids in triangles:
        for sid in np.unique(ids[ids >= 0]):
            name = surface_names.get(int(sid), f"surface_{int(sid)}")
            surfaces[name] = np.vstack([surfaces[name], tris[ids == sid]]) if name in surfaces else tris[ids == sid]
    try:
        mesh = TetMesh.from_arrays(np.asarray(data.points, dtype=np.float64)[:, :3] * scale, np.vstack(blocks),
                                   np.concatenate(labels), names, fix_orientation=fix_orientation,
                                   drop_unused=True, surfaces=surfaces)
    except MeshError as exc:
        raise MeshError(f"{path.name}: {exc}") from exc
    return mesh, file_units


def _block_regions(data, block_index, n):
    for key in REGION_KEYS:
        values = data.cell_data.get(key)
        if values is not None and len(values) > block_index and len(values[block_index]) == n:
            return np.asarray(values[block_index]).astype(np.int32).ravel()
    return np.zeros(n, dtype=np.int32)


def _region_names(field_data) -> dict:
    names = {}
    for key, value in field_data.items():
        value = np.ravel(value)
        if key.startswith(REGION_NAME_PREFIX) and len(value):
            names[int(value[0])] = key[len(REGION_NAME_PREFIX):]
        elif key.startswith((UNIT_NAME_PREFIX, SURFACE_NAME_PREFIX)):
            continue
        elif key != UNIT_FIELD and len(value) == 2 and int(value[1]) == 3:  # gmsh physical volume
            names[int(value[0])] = key
    return names


def _unit_name(scale: float) -> str:
    for name in ("m", "cm", "mm"):
        if np.isclose(scale, length_scale(name)):
            return name
    return f"{scale:g} m"


def _warn_if_implausible(mesh: TetMesh, path: Path, units: str):
    lo, hi = mesh.bounding_box()
    size = float(np.linalg.norm(hi - lo))
    if not PLAUSIBLE_SIZE_M[0] <= size <= PLAUSIBLE_SIZE_M[1]:
        warnings.warn(f"{path.name} is {size:.3g} m across when read as {units!r}; is the unit right? "
                      f"(pass units='mm' or units='m')", UserWarning, stacklevel=3)


def unit_field_data(units: str) -> dict:
    """The VTU field data that tags a file's length unit (see the module notes)."""
    return {UNIT_FIELD: np.array([length_scale(units)]), f"{UNIT_NAME_PREFIX}{units}": np.array([1], dtype=np.int32)}


def save_mesh(mesh: TetMesh, path, *, units: str = WRITE_UNITS) -> Path:
    """Write ``mesh`` to VTU, VTK (legacy) or MSH (Gmsh 2.2), with the regions as cell data
    (``tetra`` cells, or ``tetra10`` for a quadratic mesh; its named surfaces as ``triangle6``).

    Parameters
    ----------
    mesh : TetMesh
    path : str or Path
        Output file; the suffix picks the format.
    units : {"m", "mm", "cm"}
        Length unit of the written coordinates (default metres, as every file softsim writes).
        VTU files are tagged with it (field data ``length_unit:<unit>`` and
        ``softsim_metres_per_unit``), MSH files with an empty dimension-0 physical name
        ``length_unit:<unit>``, so that :func:`load_mesh` reads them back in metres; legacy VTK
        files are not (read them back with ``units=``).

    Returns
    -------
    Path
        The written file.
    """
    import meshio

    path = Path(path)
    fmt = WRITE_FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise MeshError(f"cannot write {path.suffix or '(no suffix)'!r}; use one of {sorted(WRITE_FORMATS)}")
    scale = length_scale(units)
    points = mesh.vertices / scale
    regions = mesh.regions.astype(np.int32)
    cells = [("tetra" if mesh.order == 1 else "tetra10", mesh.tets.astype(np.int64))]
    if fmt == "gmsh":
        cell_data = {"gmsh:physical": [regions], "gmsh:geometrical": [regions]}
        field_data = {name: np.array([label, 3]) for label, name in mesh.region_names.items()}
        field_data[f"{UNIT_NAME_PREFIX}{units}"] = np.array([0, 0])  # an empty dimension-0 physical name
    else:
        cell_data = {"region": [regions]}
        field_data = unit_field_data(units)
        field_data.update({f"{REGION_NAME_PREFIX}{name}": np.array([label], dtype=np.int32)
                           for label, name in mesh.region_names.items()})
        if fmt == "vtu" and mesh.surfaces:
            names = list(mesh.surfaces)
            tris = np.vstack([mesh.surfaces[n] for n in names]).astype(np.int64)
            ids = np.concatenate([np.full(len(mesh.surfaces[n]), i, dtype=np.int32) for i, n in enumerate(names)])
            cells.append(("triangle", tris) if mesh.order == 1 else ("triangle6", mesh.quadratic_triangles(tris)))
            cell_data = {"region": [regions, np.full(len(tris), -1, dtype=np.int32)],
                         "surface": [np.full(len(regions), -1, dtype=np.int32), ids]}
            field_data.update({f"{SURFACE_NAME_PREFIX}{n}": np.array([i], dtype=np.int32) for i, n in enumerate(names)})
    out = meshio.Mesh(points, cells, cell_data=cell_data, field_data=field_data if fmt == "gmsh" else {})
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        meshio.write(path, out, file_format="gmsh22" if fmt == "gmsh" else fmt)
        if fmt == "vtu":  # meshio reads VTU field data but does not write it
            add_vtu_field_data(path, field_data)
    except Exception as exc:
        raise MeshError(f"could not write {path}: {exc}") from exc
    return path


def add_vtu_field_data(path, field_data: dict):
    """Add a ``<FieldData>`` block (ASCII arrays) right after ``<UnstructuredGrid>`` of a VTU
    file, e.g. ``add_vtu_field_data(path, unit_field_data("m"))`` to tag a VTU that meshio wrote
    (meshio reads VTU field data but does not write it)."""
    path = Path(path)
    from xml.sax.saxutils import quoteattr

    arrays = []
    for name, value in field_data.items():
        value = np.ravel(value)
        vtk_type, text = (("Float64", " ".join(repr(float(v)) for v in value)) if value.dtype.kind == "f"
                          else ("Int32", " ".join(str(int(v)) for v in value)))
        arrays.append(f'<DataArray type="{vtk_type}" Name={quoteattr(name)} NumberOfTuples="{len(value)}" '
                      f'format="ascii">{text}</DataArray>')
    block = ("<FieldData>" + "".join(arrays) + "</FieldData>").encode()
    raw = path.read_bytes()
    tag = b"<UnstructuredGrid>"
    at = raw.find(tag)
    if at < 0:
        raise MeshError(f"unexpected VTU layout in {path.name}: no <UnstructuredGrid> element")
    path.write_bytes(raw[:at + len(tag)] + block + raw[at + len(tag):])

