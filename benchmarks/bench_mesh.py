"""Tetrahedralisation timings of the inchworm body (and the SoftRobots finger/trunk if present).

Usage: ``python benchmarks/bench_mesh.py [--quick] [--json PATH] [--repeat N]``

Threads: TetGen is single-threaded; NumPy post-processing uses whatever BLAS threads are set
(none matter here). The mesh cache is bypassed (``cache=False``), so every row is a cold mesh.
``--quick`` runs 5k and 50k tets once (< 10 s); the full run adds 2k, 20k, 100k and the assets.
"""
import argparse
import json
import platform
import time
from pathlib import Path

from softsim.mesh import load_mesh, make_inchworm_mesh

ASSETS = Path(__file__).resolve().parents[1] / ".." / "shared" / "assets" / "softrobots"


def best_of(repeat, fn):
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="5k and 50k tets only, one repeat")
    parser.add_argument("--json", type=Path, help="write the rows as JSON")
    parser.add_argument("--repeat", type=int, default=None, help="repeats per row, best time kept (default 3; quick 1)")
    args = parser.parse_args(argv)
    repeat = args.repeat or (1 if args.quick else 3)
    targets = [5000, 50000] if args.quick else [2000, 5000, 20000, 50000, 100000]
    cases = [(f"inchworm target {t}", lambda t=t: make_inchworm_mesh(target_tets=t, cache=False)) for t in targets]
    if not args.quick:
        for name, kwargs in (("finger.stl", {"max_volume": 20.0}), ("trunk.stl", {"target_tets": 5000})):
            if (ASSETS / name).is_file():
                cases.append((f"{name} {kwargs}", lambda n=name, k=kwargs: load_mesh(ASSETS / n, cache=False, **k)))
    rows = []
    print(f"{'case':<34} {'tets':>8} {'verts':>7} {'seconds':>8} {'min dihedral':>13} {'max aspect':>10}")
    for name, fn in cases:
        seconds, mesh = best_of(repeat, fn)
        q = mesh.quality()
        row = {"case": name, "tets": mesh.n_tets, "vertices": mesh.n_vertices, "seconds": seconds,
               "min_dihedral_deg": q.min_dihedral_deg, "max_aspect_ratio": q.max_aspect_ratio}
        rows.append(row)
        print(f"{name:<34} {mesh.n_tets:>8} {mesh.n_vertices:>7} {seconds:>8.3f} {q.min_dihedral_deg:>13.2f} "
              f"{q.max_aspect_ratio:>10.1f}")
    if args.json:
        args.json.write_text(json.dumps({"machine": platform.processor() or platform.machine(),
                                         "threads": "TetGen single-threaded", "repeat": repeat, "rows": rows},
                                        indent=2) + "\n")


if __name__ == "__main__":
    main()
