"""``softsim mesh``: turn a surface (STL/OBJ/PLY) or volume mesh into a simulation-ready tet mesh.

Example::

    softsim mesh meshes/inchworm_body.stl -o body.vtu --target-tets 5000

prints the vertex/tet counts, the regions and the quality report, and writes ``body.vtu``
(coordinates in mm, cell data ``region``).
"""
from __future__ import annotations


def register(subparsers):
    p = subparsers.add_parser("mesh", help="tetrahedralise a surface / convert a volume mesh",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("input", metavar="IN", help="STL/OBJ/PLY/OFF surface or VTK/VTU/MSH/XDMF volume mesh")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output .vtu, .vtk or .msh")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--max-volume", type=float, metavar="MM3", help="largest tet volume in mm^3")
    size.add_argument("--target-tets", type=int, metavar="N", help="approximate number of tets")
    p.add_argument("--min-dihedral", type=float, default=None, metavar="DEG",
                   help="minimum dihedral angle bound in degrees (default 10)")
    p.add_argument("--radius-edge", type=float, default=None, metavar="R",
                   help="radius-edge ratio bound (default 1.5)")
    p.add_argument("--units", choices=("mm", "cm", "m"), default=None,
                   help="length unit of IN (default: recorded in the file, else mm)")
    p.add_argument("--out-units", choices=("mm", "cm", "m"), default="mm", help="length unit of OUT (default mm)")
    p.add_argument("--engine", choices=("tetgen", "tetwild"), default="tetgen",
                   help="tetgen (default, needs a clean surface) or tetwild (optional pytetwild; dirty surfaces)")
    p.add_argument("--fix-orientation", action="store_true", help="flip inverted tets of a volume mesh")
    p.add_argument("--no-cache", action="store_true", help="do not use the mesh cache")
    p.set_defaults(func=run)


def run(args) -> int:
    import time

    from ..mesh.io import DEFAULT_UNITS, load_mesh, save_mesh
    from ..mesh.tetrahedralize import DEFAULT_MIN_DIHEDRAL_DEG, DEFAULT_RADIUS_EDGE
    from ..units import length_scale

    max_volume = None
    if args.max_volume is not None:  # mm^3 -> (input unit)^3
        max_volume = args.max_volume * (1e-3 / length_scale(args.units or DEFAULT_UNITS)) ** 3
    start = time.perf_counter()
    mesh = load_mesh(args.input, units=args.units, max_volume=max_volume, target_tets=args.target_tets,
                     min_dihedral=DEFAULT_MIN_DIHEDRAL_DEG if args.min_dihedral is None else args.min_dihedral,
                     radius_edge=DEFAULT_RADIUS_EDGE if args.radius_edge is None else args.radius_edge,
                     fix_orientation=args.fix_orientation, cache=not args.no_cache, engine=args.engine)
    elapsed = time.perf_counter() - start
    out = save_mesh(mesh, args.output, units=args.out_units)
    lo, hi = mesh.bounding_box()
    print(f"{args.input}: {mesh.n_vertices} vertices, {mesh.n_tets} tets, "
          f"{len(mesh.boundary_faces())} boundary triangles ({elapsed:.2f} s)")
    print(f"bounding box: {(lo * 1e3).round(3).tolist()} .. {(hi * 1e3).round(3).tolist()} mm, "
          f"volume {mesh.total_volume() * 1e9:.6g} mm^3")
    labels, counts = (list(x) for x in __import__("numpy").unique(mesh.regions, return_counts=True))
    print("regions: " + ", ".join(f"{int(k)} {mesh.region_names.get(int(k), '')}".rstrip() + f": {int(n)} tets"
                                  for k, n in zip(labels, counts)))
    print(mesh.quality().summary("mm"))
    print(f"wrote {out} (coordinates in {args.out_units})")
    return 0
