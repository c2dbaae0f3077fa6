"""``softsim mesh``: turn a surface (STL/OBJ/PLY) or volume mesh into a simulation-ready tet mesh.

Example::

    softsim mesh meshes/inchworm_body.stl -o body.vtu --target-tets 5000

prints the vertex/tet counts, the shells (bodies and sealed cavities), the regions and the quality
report, and writes ``body.vtu`` (coordinates in metres, tagged ``length_unit:m``; cell data
``region``; cavity walls as a ``triangle`` block with cell data ``surface``). ``--order 2`` writes
quadratic (10-node, VTK ``tetra10``) tets, their boundary mid-edge nodes snapped to the input
surface (or to ``--surface FILE`` for a volume input).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

from ..arguments import int_in, positive_float

#: Estimated tet count above which ``softsim mesh`` refuses to start without ``--yes``.
MAX_TETS_UNCONFIRMED = 5_000_000
#: Estimated meshing time (s) above which the estimate is printed before meshing.
ANNOUNCE_SECONDS = 60.0


def register(subparsers):
    p = subparsers.add_parser("mesh", help="tetrahedralise a surface / convert a volume mesh",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("input", metavar="IN", help="STL/OBJ/PLY/OFF surface or VTK/VTU/MSH/XDMF volume mesh")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output .vtu, .vtk or .msh")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--max-volume", type=positive_float, metavar="MM3", help="largest tet volume in mm^3")
    size.add_argument("--target-tets", type=int_in(1), metavar="N", help="approximate number of tets")
    p.add_argument("--region-size", action="append", default=[], metavar="BODY=MM",
                   help="element size (edge, mm) of one body of a surface of several bodies, e.g. body_1=0.5 "
                        "(repeatable; the others keep the global size; bodies are named body_0, body_1, ... by "
                        "decreasing volume)")
    p.add_argument("--min-dihedral", type=float, default=None, metavar="DEG",
                   help="minimum dihedral angle TetGen aims at, degrees (default 10; a target of its "
                        "optimisation, not a guarantee: the reached minimum is printed, with a warning "
                        "when it is below)")
    p.add_argument("--radius-edge", type=float, default=None, metavar="R",
                   help="radius-edge ratio bound, enforced (default 1.5)")
    p.add_argument("--units", choices=("mm", "cm", "m"), default=None,
                   help="length unit of IN (default: recorded in the file, else mm)")
    p.add_argument("--out-units", choices=("m", "mm", "cm"), default="m",
                   help="length unit of OUT (default m, as every file softsim writes; VTU and MSH files are tagged "
                        "with it)")
    p.add_argument("--engine", choices=("tetgen", "tetwild"), default="tetgen",
                   help="tetgen (default, needs a clean surface) or tetwild (optional pytetwild; dirty surfaces)")
    p.add_argument("--order", type=int, choices=(1, 2), default=None,
                   help="element order of OUT: 1 linear tets, 2 quadratic 10-node tets (tetra10) with the boundary "
                        "mid-edge nodes snapped to the surface (default: 1 for a surface, as in the file for a volume mesh)")
    p.add_argument("--surface", metavar="FILE", default=None,
                   help="with --order 2: the surface (STL/OBJ/PLY/OFF, in --units) to snap the boundary mid-edge nodes "
                        "to (default: IN itself when it is a surface; a volume IN without it stays straight-sided)")
    p.add_argument("--fix-orientation", action="store_true", help="flip inverted tets of a volume mesh")
    p.add_argument("--no-cache", action="store_true", help="do not use the mesh cache")
    p.add_argument("--yes", action="store_true",
                   help=f"mesh even when the estimate exceeds {MAX_TETS_UNCONFIRMED:,} tets")
    p.set_defaults(func=run)


def _check_output(path: Path):
    """Refuse an output that cannot be written, before any meshing work."""
    from ..errors import MeshError
    from ..mesh.io import WRITE_FORMATS

    if path.suffix.lower() not in WRITE_FORMATS:
        raise MeshError(f"cannot write {path.name}: use one of {sorted(WRITE_FORMATS)}")
    if path.is_dir():
        raise MeshError(f"output {path} is a directory")
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise MeshError(f"cannot create {path}: {parent} is not a writable directory")


def _fmt_bytes(n):
    for unit in ("B", "KB", "MB", "GB", "TB"):
        if n < 1024 or unit == "TB":
            return f"{n:.3g} {unit}"
        n /= 1024


def _estimate(args, max_volume, file_units):
    """Estimate the tet count, memory and time of meshing a surface input; refuse huge jobs."""
    from ..errors import MeshError
    from ..mesh.io import detect_format, load_surface
    from ..mesh.tetrahedralize import estimate_cost

    kind, _ = detect_format(args.input)
    if kind != "surface" or (max_volume is None and args.target_tets is None):
        return
    surface = load_surface(args.input)
    volume = abs(float(surface.volume)) if surface.is_watertight else float(surface.convex_hull.volume)
    cost = estimate_cost(volume, max_volume=max_volume, target_tets=args.target_tets, n_faces=len(surface.faces))
    text = (f"estimate: ~{cost['tets']:,.0f} tets, ~{_fmt_bytes(cost['memory_bytes'])} of memory, "
            f"~{cost['seconds']:,.0f} s on one core")
    if cost["tets"] > MAX_TETS_UNCONFIRMED and not args.yes:
        raise MeshError(f"{text}: more than {MAX_TETS_UNCONFIRMED:,} tets; pass --yes to mesh anyway")
    if cost["seconds"] > ANNOUNCE_SECONDS or cost["tets"] > MAX_TETS_UNCONFIRMED:
        print(text, flush=True)


def _to_quadratic(mesh, args, file_units):
    """The quadratic mesh of ``mesh``, snapped to ``--surface`` or to a surface IN, and a report line."""
    from ..mesh.io import detect_format
    from ..mesh.quadratic import to_quadratic

    surface = args.surface or (args.input if detect_format(args.input)[0] == "surface" else None)
    if surface is None:
        return to_quadratic(mesh), "mid-edge nodes: straight (no surface to snap to; give --surface FILE)"
    mesh, r = to_quadratic(mesh, surface, surface_units=args.units or file_units, return_report=True)
    note = (f"boundary mid-edge nodes snapped to {Path(surface).name}: {r.n_snapped} of {r.n_boundary_nodes} "
            f"(largest move {r.max_distance * 1e3:.4g} mm; smallest det J / straight {r.min_jacobian_ratio:.3f})")
    if r.n_too_far or r.n_undone:
        note += f"; left straight: {r.n_too_far} too far from their edge, {r.n_undone} that would invert a tet"
    return mesh, note


def _region_sizes(items, file_units):
    """``--region-size BODY=MM`` items as ``{BODY: edge in the input unit}``."""
    from ..errors import MeshError
    from ..units import length_scale

    sizes = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            size = float(value)
        except ValueError:
            size = None
        if not sep or not name.strip() or size is None:
            raise MeshError(f"--region-size {item!r}: expected BODY=MM, e.g. body_1=0.5")
        sizes[name.strip()] = size * 1e-3 / length_scale(file_units)
    return sizes


def _size_rule(args, max_volume, file_units):
    """The line saying which rule chose the element size of a surface input."""
    from ..mesh.io import detect_format, load_surface
    from ..units import length_scale

    if detect_format(args.input)[0] != "surface":
        return None
    regional = "".join(f"; {item} mm" for item in args.region_size)
    if args.target_tets is not None:
        return f"element size: from --target-tets {args.target_tets}{regional}"
    if max_volume is not None:
        return f"element size: from --max-volume {args.max_volume:g} mm^3{regional}"
    if args.engine != "tetgen":
        return "element size: fTetWild's own default (no --max-volume or --target-tets)"
    from ..mesh.sizing import default_element_size
    from ..mesh.tetrahedralize import check_surface

    size = default_element_size(check_surface(load_surface(args.input)))
    return "element size: " + size.describe("mm", length_scale(file_units) * 1e3) + \
        " (no --max-volume or --target-tets)" + regional


def run(args) -> int:
    """``softsim mesh``: the warnings of meshing are printed as they come, one readable line each
    (``softsim mesh: warning: ...``, no source file and line of the library)."""
    import warnings

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"softsim mesh: warning: {' '.join(str(message).split())}", file=sys.stderr, flush=True)

    with warnings.catch_warnings():
        warnings.showwarning = show
        return _mesh(args)


def _mesh(args) -> int:
    import time

    import numpy as np

    from ..mesh.io import DEFAULT_UNITS, detect_format, load_mesh, load_surface, save_mesh
    from ..mesh.tetrahedralize import DEFAULT_MIN_DIHEDRAL_DEG, DEFAULT_RADIUS_EDGE, analyse_shells, dihedral_shortfall
    from ..units import length_scale

    output = Path(args.output)
    _check_output(output)
    if args.surface is not None and args.order != 2:
        from ..errors import MeshError
        raise MeshError("--surface snaps quadratic meshes: use it with --order 2")
    file_units = args.units or DEFAULT_UNITS
    max_volume = None
    if args.max_volume is not None:  # mm^3 -> (input unit)^3
        max_volume = args.max_volume * (1e-3 / length_scale(file_units)) ** 3
    _estimate(args, max_volume, file_units)
    region_sizes = _region_sizes(args.region_size, file_units)
    min_dihedral = DEFAULT_MIN_DIHEDRAL_DEG if args.min_dihedral is None else args.min_dihedral
    start = time.perf_counter()
    mesh = load_mesh(args.input, units=args.units, max_volume=max_volume, target_tets=args.target_tets,
                     min_dihedral=min_dihedral,
                     radius_edge=DEFAULT_RADIUS_EDGE if args.radius_edge is None else args.radius_edge,
                     fix_orientation=args.fix_orientation, cache=not args.no_cache, engine=args.engine,
                     **({"region_sizes": region_sizes} if region_sizes else {}),
                     **({"order": 1} if args.order == 1 and detect_format(args.input)[0] == "volume" else {}))
    snap_note = None
    if args.order == 2 and mesh.order == 1:
        mesh, snap_note = _to_quadratic(mesh, args, file_units)
    elapsed = time.perf_counter() - start
    size_note = _size_rule(args, max_volume, file_units)
    out = save_mesh(mesh, output, units=args.out_units)
    lo, hi = mesh.bounding_box()
    kind = "" if mesh.order == 1 else " quadratic (10-node)"
    print(f"{args.input}: {mesh.n_vertices} vertices, {mesh.n_tets}{kind} tets, "
          f"{len(mesh.boundary_faces())} boundary triangles ({elapsed:.2f} s)")
    if mesh.order == 2:
        corners = len(mesh.corner_vertices())
        print(f"nodes: {corners} corners + {mesh.n_vertices - corners} mid-edge; quality below is of the corner tets")
    if snap_note:
        print(snap_note)
    if size_note:
        print(size_note)
    print(f"bounding box: {(lo * 1e3).round(3).tolist()} .. {(hi * 1e3).round(3).tolist()} mm, "
          f"volume {mesh.total_volume() * 1e9:.6g} mm^3")
    cavities = sorted(n for n in mesh.surfaces if n.startswith("cavity_"))
    n_bodies = len(set(mesh.regions.tolist())) if mesh.surfaces else 1
    if mesh.surfaces:
        print(f"shells: {len(mesh.surfaces)} ({n_bodies} bodies, {len(cavities)} sealed cavities, kept empty)")
        flipped = set()
        if detect_format(args.input)[0] == "surface" and args.engine == "tetgen":
            flipped = {s.name for s in analyse_shells(load_surface(args.input)) if s.reoriented and s.depth > 0}
        for name in cavities:
            note = "; its triangles pointed into the solid: flipped" if name in flipped else ""
            print(f"  {name}: volume {mesh.surface_enclosed_volume(name) * 1e9:.6g} mm^3, "
                  f"wall {mesh.surface_area(name) * 1e6:.6g} mm^2 ({len(mesh.surfaces[name])} triangles{note})")
        if output.suffix.lower() != ".vtu":
            print(f"note: the named boundary surfaces ({', '.join(mesh.surfaces)}) are kept in .vtu output only")
    labels, counts = np.unique(mesh.regions, return_counts=True)
    print("regions: " + ", ".join(f"{int(k)} {mesh.region_names.get(int(k), '')}".rstrip() + f": {int(n)} tets"
                                  for k, n in zip(labels, counts)))
    print(mesh.quality().summary("mm"))
    meshed = detect_format(args.input)[0] == "surface" and args.engine == "tetgen"
    shortfall = dihedral_shortfall(mesh, min_dihedral) if meshed else None
    if shortfall:
        print(f"softsim mesh: warning: {shortfall}", file=sys.stderr)
    tag = "tagged in the file" if out.suffix.lower() in (".vtu", ".msh") else \
        f"not recorded in {out.suffix} files: read it back with --units {args.out_units}"
    print(f"wrote {out} (coordinates in {args.out_units}, {tag})")
    return 0
