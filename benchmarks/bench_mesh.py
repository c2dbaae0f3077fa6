"""Tetrahedralisation timings of the inchworm body and of the SoftRobots finger and trunk.

Usage: ``python benchmarks/bench_mesh.py [--smoke | --quick] [--json PATH] [--repeat N]``

Threads: TetGen is single-threaded; NumPy post-processing uses whatever BLAS threads are set
(none matter here). The mesh cache and the shipped meshes are bypassed (``cache=False,
shipped=False``), so every row is a cold tetrahedralisation. ``--smoke`` runs one ~2k-tet inchworm
once (a few seconds), ``--quick`` 5k and 50k tets once (< 10 s); the full run adds 2k, 20k, 100k
and the SoftRobots surfaces shipped with the package (:func:`softsim.assets.softrobots_asset`).
"""
import argparse
import platform
import time

from _common import add_mode_arguments, mode_of, write_json
from softsim.assets import softrobots_asset
from softsim.errors import SoftsimError
from softsim.apps.inchworm import make_inchworm_mesh
from softsim.mesh import load_mesh


def best_of(repeat, fn):
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_mode_arguments(parser, quick_help="5k and 50k tets only, one repeat",
                       smoke_help="one ~2k-tet inchworm, one repeat, a few seconds")
    parser.add_argument("--repeat", type=int, default=None, help="repeats per row, best time kept (default 3; quick "
                                                                 "and smoke 1)")
    args = parser.parse_args(argv)
    mode = mode_of(args)
    if args.repeat is not None and args.repeat < 1:
        parser.error(f"--repeat must be at least 1, got {args.repeat}")
    repeat = args.repeat or (3 if mode == "full" else 1)
    targets = {"smoke": [2000], "quick": [5000, 50000], "full": [2000, 5000, 20000, 50000, 100000]}[mode]
    cases = [(f"inchworm target {t}", lambda t=t: make_inchworm_mesh(target_tets=t, cache=False, shipped=False))
             for t in targets]
    if mode == "full":
        for name, kwargs in (("finger.stl", {"max_volume": 20.0}), ("trunk.stl", {"target_tets": 5000})):
            try:
                path = softrobots_asset(name)
            except SoftsimError as exc:
                print(f"(row {name} left out: {exc})")
                continue
            cases.append((f"{name} {kwargs}", lambda p=path, k=kwargs: load_mesh(p, cache=False, **k)))
    rows = []
    print(f"{'case':<34} {'tets':>8} {'verts':>7} {'seconds':>8} {'min dihedral':>13} {'max aspect':>10}")
    for name, fn in cases:
        seconds, mesh = best_of(repeat, fn)
        q = mesh.quality()
        row = {"case": name, "tets": mesh.n_tets, "vertices": mesh.n_vertices, "seconds": seconds,
               "min_dihedral_deg": q.min_dihedral_deg, "max_aspect_ratio": q.max_aspect_ratio}
        rows.append(row)
        print(f"{name:<34} {mesh.n_tets:>8} {mesh.n_vertices:>7} {seconds:>8.3f} {q.min_dihedral_deg:>13.2f} "
              f"{q.max_aspect_ratio:>10.1f}", flush=True)
    write_json(args.json, "bench_mesh", mode, rows, machine=platform.processor() or platform.machine(),
               threads="TetGen single-threaded", repeat=repeat)


if __name__ == "__main__":
    main()
