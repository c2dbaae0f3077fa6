"""Write the inchworm body surface ``meshes/inchworm_body.stl`` (mm) and its parameters
``meshes/inchworm_body.json``.

Usage: ``python meshes/make_inchworm_body.py [--out-dir DIR] [--PARAM VALUE ...]`` where PARAM is
any field of :class:`softsim.apps.inchworm.body.InchwormBodyParams` (e.g. ``--length_mm 120``).
The JSON also records the region map (x ranges of front / grid / rear, mm, and the ``region_map``
boxes that ``softsim mesh`` / ``load_mesh`` apply automatically), the cable paths and the foot boxes.

``python meshes/make_inchworm_body.py --ship`` instead rebuilds the tetrahedral meshes shipped in
the package (``softsim/data/meshes``) and the default robot's warm-start library with the installed
mesher, warning about every difference; ``--check-shipped`` only compares. Both are the same as
``python -m softsim.apps.inchworm.rebuild --regenerate`` / ``--check`` (see :mod:`softsim.apps.inchworm.rebuild`).
"""
import argparse
import dataclasses
import json
import sys
from pathlib import Path

from softsim.apps.inchworm.body import (FRONT, GRID, REAR, REGION_NAMES, InchwormBodyParams, cable_path_mm, front_box_mm,
                                        make_inchworm_surface, rear_box_mm)


def region_map(params: InchwormBodyParams, pad_mm: float = 1.0) -> dict:
    """Region boxes read by :func:`softsim.mesh.io.apply_region_map` (front, rear; grid elsewhere)."""
    half_l, half_w, h = params.length_mm / 2 + pad_mm, params.width_mm / 2 + pad_mm, params.height_mm + pad_mm
    return {
        "units": "mm",
        "names": {str(k): v for k, v in REGION_NAMES.items()},
        "default": GRID,
        "boxes": [
            {"label": FRONT, "lo": [params.front_start_x_mm, -half_w, -pad_mm], "hi": [half_l, half_w, h]},
            {"label": REAR, "lo": [-half_l, -half_w, -pad_mm], "hi": [params.rear_end_x_mm, half_w, h]},
        ],
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out-dir", type=Path, default=Path(__file__).resolve().parent)
    parser.add_argument("--ship", action="store_true",
                        help="rebuild the meshes shipped in softsim/data/meshes (python -m softsim.apps.inchworm.rebuild --regenerate)")
    parser.add_argument("--check-shipped", action="store_true",
                        help="compare the shipped meshes with the installed mesher (python -m softsim.apps.inchworm.rebuild --check)")
    for f in dataclasses.fields(InchwormBodyParams):
        parser.add_argument(f"--{f.name}", type=type(f.default), default=f.default)
    args = parser.parse_args(argv)
    if args.ship or args.check_shipped:
        from softsim.apps.inchworm.rebuild import main as shipped_main
        return shipped_main(["--regenerate" if args.ship else "--check"])
    params = InchwormBodyParams(**{f.name: getattr(args, f.name) for f in dataclasses.fields(InchwormBodyParams)})
    surface = make_inchworm_surface(params)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    stl = args.out_dir / "inchworm_body.stl"
    surface.export(stl)
    half = params.length_mm / 2
    info = {
        "units": "mm",
        "params": params.as_dict(),
        "volume_mm3": float(surface.volume),
        "regions": {
            str(label): {"name": name, "x_range_mm": rng}
            for (label, name), rng in zip(sorted(REGION_NAMES.items()),
                                          [[params.front_start_x_mm, half],
                                           [params.rear_end_x_mm, params.front_start_x_mm],
                                           [-half, params.rear_end_x_mm]])
        },
        "region_rule": "label of a tet = region whose x range contains its centroid",
        "region_map": region_map(params),
        "cables_mm": {side: cable_path_mm(params, side).tolist() for side in ("left", "right")},
        "front_box_mm": [v.tolist() for v in front_box_mm(params)],
        "rear_box_mm": [v.tolist() for v in rear_box_mm(params)],
    }
    (args.out_dir / "inchworm_body.json").write_text(json.dumps(info, indent=2) + "\n")
    print(f"wrote {stl} ({len(surface.faces)} triangles, volume {surface.volume:.1f} mm^3, "
          f"watertight={surface.is_watertight}) and {args.out_dir / 'inchworm_body.json'}")


if __name__ == "__main__":
    sys.exit(main())
