"""Pneumatic actuation benchmark: the PneuNet finger (scenes/pneunet.py) inflated to full
pressure in one static solve, and the cost of a cavity's volume term against the size of its wall.

1. **finger**: six chambers at full pressure (20 kPa; 5 kPa in --smoke) from rest (after a
   warm-up solve that compiles the Taichi kernels): wall time,
   Newton iterations, load steps; then, at the solution, the per-iteration cost of the six
   cavity terms (energy, gradient, Hessian values in the per-face pattern and their scatter into
   the stiffness values) against the elastic term's (energy, gradient, element Hessians and their
   gather), timed interleaved (medians of several repetitions).
2. **scaling**: a spherical cavity wall of about 400, 4,000 (and 40,000 in the full run) nodes
   (closed spheres of exactly that many nodes, no tet mesh needed): the Hessian pattern's entries, the time of one volume,
   gradient and Hessian evaluation, and the size a dense block over the cavity's dofs would
   have, (3N)² values.

    python benchmarks/bench_pneumatic.py --quick --json pneumatic.json
"""
import argparse
import importlib.util
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import add_mode_arguments, mode_of, write_json  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def load_scene_module():
    spec = importlib.util.spec_from_file_location("scene_pneunet", ROOT / "scenes" / "pneunet.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def median_time(f, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def warm_up():
    """Compile the Taichi kernels (a hollow cube inflated once) so that no timing below includes them."""
    from softsim import FixedBox, Material, PressureCavity, Scene, SoftBody, box_mesh
    from softsim.actuators import CavitySurface
    from softsim.mesh import TetMesh
    cube = box_mesh(hi=(0.03, 0.03, 0.03), divisions=(3, 3, 3))
    keep = np.any(np.abs(cube.vertices[cube.tets].mean(axis=1) - 0.015) > 0.005, axis=1)
    mesh = TetMesh.from_arrays(cube.vertices, cube.tets[keep])
    scene = Scene(SoftBody(mesh, Material(1e5, 0.45)))
    scene.add(FixedBox((-1e-3, -1e-3, -1e-3), (1e-3, 0.031, 0.031)))
    scene.add(PressureCavity(CavitySurface.from_box(mesh, (0.0099,) * 3, (0.0201,) * 3))).set_pressure(1e3)
    scene.solve_static()


def bench_finger(target_tets, pressure, repeat):
    pneunet = load_scene_module()
    scene, chambers, tip = pneunet.build_scene(target_tets)
    for c in chambers:
        c.set_pressure(pressure)
    t = time.perf_counter()
    result = scene.solve_static()
    solve_s = time.perf_counter() - t
    problem = scene.static_solver.newton.problem
    problem.setup()
    x = scene.body.positions
    T = np.zeros(len(problem.constraints))
    active = np.ones(len(problem.constraints), bool)
    elastic = scene.elastic_term
    cavity_terms = [c.parts()[0] for c in chambers]

    def elastic_iteration():
        elastic.solution_changed(x)
        elastic.energy(x)
        elastic.gradient(x)
        problem.assemble(x, T, active, terms=[elastic])

    def cavity_iteration():
        for term in cavity_terms:
            term.energy(x)
            term.gradient(x)
        problem.assemble(x, T, active, terms=cavity_terms)

    elastic_s, cavity_s = [], []
    for _ in range(repeat):                     # interleaved
        elastic_s.append(median_time(elastic_iteration, 1))
        cavity_s.append(median_time(cavity_iteration, 1))
    e, c = float(np.median(elastic_s)), float(np.median(cavity_s))
    wall_nodes = int(sum(len(ch.surface.vertices) for ch in chambers))
    return {"case": "finger", "tets": scene.body.n_tets, "cavity_nodes": wall_nodes, "pressure_kPa": pressure / 1e3,
            "solve_s": solve_s, "iterations": int(result.iterations),
            "load_steps": int(getattr(result, "load_steps", 0) or 0),
            "tip_z_mm": float(scene.body.positions[tip, 2].mean() * 1e3),
            "elastic_ms_per_iteration": 1e3 * e, "cavity_ms_per_iteration": 1e3 * c, "cavity_over_elastic": c / e}


def sphere_wall(nodes, radius=0.01):
    """A closed triangulated sphere of exactly ``nodes`` vertices (Fibonacci points, convex hull),
    oriented into the enclosed region as a cavity wall: (vertices (n, 3) m, triangles (f, 3))."""
    from scipy.spatial import ConvexHull
    k = np.arange(nodes) + 0.5
    z = 1 - 2 * k / nodes
    phi = np.pi * (1 + 5 ** 0.5) * k
    points = radius * np.column_stack([np.sqrt(1 - z ** 2) * np.cos(phi), np.sqrt(1 - z ** 2) * np.sin(phi), z])
    tris = ConvexHull(points).simplices
    outward = np.einsum("ij,ij->i", np.cross(points[tris[:, 1]] - points[tris[:, 0]], points[tris[:, 2]] - points[tris[:, 0]]),
                        points[tris].mean(axis=1)) > 0
    tris[outward] = tris[outward][:, ::-1]              # every triangle points to the centre
    return points, tris


def bench_scaling(nodes, repeat):
    from softsim.actuators import CavitySurface
    points, tris = sphere_wall(nodes)
    t = time.perf_counter()
    surface = CavitySurface(points, tris, name="sphere")
    build_s = time.perf_counter() - t
    x = points * 1.01
    n = len(surface.vertices)
    times = {name: [] for name in ("volume", "gradient", "hessian", "projected_hessian")}
    for _ in range(repeat):                         # interleaved
        times["volume"].append(median_time(lambda: surface.volume(x), 1))
        times["gradient"].append(median_time(lambda: surface.gradient(x), 1))
        times["hessian"].append(median_time(lambda: surface.hessian_values(x, -1e4), 1))
        times["projected_hessian"].append(median_time(lambda: surface.hessian_values(x, -1e4, project=True), 1))
    entries = len(surface.pattern_rows)
    return {"case": "scaling", "cavity_nodes": n, "triangles": len(surface.triangles), "pattern_entries": entries,
            "dense_block_entries": (3 * n) ** 2, "dense_block_mb": (3 * n) ** 2 * 8 / 2 ** 20,
            "build_ms": 1e3 * build_s, **{f"{k}_ms": 1e3 * float(np.median(v)) for k, v in times.items()}}


def main(argv=None):
    parser = add_mode_arguments(argparse.ArgumentParser(description=__doc__.split("\n\n")[0]))
    args = parser.parse_args(argv)
    mode = mode_of(args)
    from softsim.backend import ensure_initialized
    ensure_initialized()
    warm_up()
    if mode == "smoke":
        fingers, sizes, repeat = [(1500, 5e3)], [400], 1
    elif mode == "quick":
        fingers, sizes, repeat = [(4000, 20e3)], [400, 4000], 5
    else:
        fingers, sizes, repeat = [(4000, 20e3), (12000, 20e3)], [400, 4000, 40000], 9
    rows = [bench_finger(t, p, repeat) for t, p in fingers] + [bench_scaling(n, repeat) for n in sizes]
    print("PneuNet finger, static inflation from rest (loaded machine: medians of interleaved repetitions)")
    print(f"{'tets':>6} {'wall nodes':>10} {'p kPa':>6} {'solve s':>8} {'Newton it':>9} {'elastic ms/it':>13} "
          f"{'cavity ms/it':>12} {'cavity/elastic':>14}")
    for r in rows:
        if r["case"] == "finger":
            print(f"{r['tets']:6d} {r['cavity_nodes']:10d} {r['pressure_kPa']:6.1f} {r['solve_s']:8.2f} "
                  f"{r['iterations']:9d} {r['elastic_ms_per_iteration']:13.2f} {r['cavity_ms_per_iteration']:12.2f} "
                  f"{r['cavity_over_elastic']:14.3f}")
    print("\ncavity wall size: per-face sparse Hessian vs a dense block")
    print(f"{'nodes':>7} {'triangles':>9} {'entries':>9} {'dense entries':>13} {'dense MB':>9} {'build ms':>9} "
          f"{'volume ms':>9} {'gradient ms':>11} {'hessian ms':>10} {'projected ms':>12}")
    for r in rows:
        if r["case"] == "scaling":
            print(f"{r['cavity_nodes']:7d} {r['triangles']:9d} {r['pattern_entries']:9d} {r['dense_block_entries']:13d} "
                  f"{r['dense_block_mb']:9.1f} {r['build_ms']:9.2f} {r['volume_ms']:9.3f} {r['gradient_ms']:11.3f} "
                  f"{r['hessian_ms']:10.3f} {r['projected_hessian_ms']:12.2f}")
    finger = [r for r in rows if r["case"] == "finger"]
    write_json(args.json, "bench_pneumatic", mode, rows,
               solve_s=finger[-1]["solve_s"], iterations=finger[-1]["iterations"],
               cavity_over_elastic=finger[-1]["cavity_over_elastic"])


if __name__ == "__main__":
    main()
