"""Cantilever under its own weight: tip deflection against Timoshenko as a function of the DOFs,
linear and quadratic tetrahedra on the same meshes, with fitted convergence rates.

The beam is the cantilever scene's (scenes/cantilever.py: 100 × 10 × 10 mm, E = 5 MPa, ρ = 1100
kg/m³, stable neo-Hookean, clamped face at x = 0), at the scene's ν = 0 or another ``--poisson``
(at ν > 0 the clamped face's restraint of the Poisson contraction makes the 3-D solid stiffer
than beam theory: the extrapolated reference shows by how much). Each mesh is a box of L×W×W hexahedral
cells of six tets; the quadratic mesh is the same one with mid-edge nodes
(``softsim.mesh.to_quadratic``). The tip deflection is the mean vertical displacement of the
tip face. Two references are printed: Timoshenko's beam theory (Cowper's shear factor) and the
Richardson extrapolation of the three finest quadratic meshes (the 3-D solution of the clamped
solid, which beam theory only approximates); the rate is fitted to |δ − δ_ref| ∝ DOFs^(−r/3),
i.e. r is the order in the mesh size h.

    python benchmarks/bench_cantilever_convergence.py [--quick | --smoke] [--json PATH] [--poisson NU]

:func:`cantilever_tip` and :func:`convergence_rows` are importable (``benchmarks/bench_convergence.py``
may call them).
"""
import argparse
import importlib.util
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import add_mode_arguments, mode_of, write_json  # noqa: E402

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "cantilever.py"

#: Cell counts (along x; y and z get x/10) of each mode.
SIZES = {"smoke": [(10, 1, 1), (20, 2, 2)], "quick": [(10, 1, 1), (20, 2, 2), (30, 3, 3), (40, 4, 4)],
         "full": [(10, 1, 1), (20, 2, 2), (30, 3, 3), (40, 4, 4), (60, 6, 6), (80, 8, 8)]}


def _scene_module():
    spec = importlib.util.spec_from_file_location("cantilever_scene", SCENE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def cantilever_tip(cells, order, scene_module=None, poisson_ratio=None) -> dict:
    """Solve the cantilever scene on ``cells`` with elements of ``order`` (1 or 2), at the scene's
    Poisson ratio or ``poisson_ratio``.

    Returns
    -------
    dict
        ``order``, ``cells``, ``tets``, ``dofs``, ``tip_mm`` (mean tip-face deflection, mm),
        ``timoshenko_mm``, ``error_vs_timoshenko`` (relative), ``solve_s`` (build + solve, s).
    """
    c = scene_module or _scene_module()
    nu = c.POISSON_RATIO if poisson_ratio is None else float(poisson_ratio)
    t0 = time.perf_counter()
    scene = c.build_scene(cells=tuple(cells), order=order, poisson_ratio=nu)
    result = scene.solve_static()
    wall = time.perf_counter() - t0
    if not result.converged:
        raise RuntimeError(f"cantilever {cells} order {order} did not converge")
    _, timo = c.beam_theory_tip_deflection(c.LENGTH, c.WIDTH, c.HEIGHT, c.YOUNGS_MODULUS, nu, c.DENSITY,
                                           -c.GRAVITY[2])
    tip = c.tip_deflection(scene)
    return {"order": order, "poisson_ratio": nu, "cells": "x".join(map(str, cells)), "tets": scene.body.n_tets, "dofs": scene.body.n_dofs,
            "tip_mm": tip * 1e3, "timoshenko_mm": timo * 1e3, "error_vs_timoshenko": tip / timo - 1.0,
            "solve_s": wall}


def richardson(h, values):
    """Extrapolate the last three values (mesh sizes ``h``) to h → 0 assuming δ = δ₀ + C hᵖ.

    Returns (δ₀, p)."""
    from scipy.optimize import brentq
    (h1, h2, h3), (v1, v2, v3) = h[-3:], values[-3:]
    ratio = (v1 - v2) / (v2 - v3)
    f = lambda p: (h1 ** p - h2 ** p) / (h2 ** p - h3 ** p) - ratio
    p = brentq(f, 0.2, 8.0) if f(0.2) * f(8.0) < 0 else 2.0
    c = (v2 - v3) / (h2 ** p - h3 ** p)
    return v3 - c * h3 ** p, p


def fitted_rate(h, errors) -> float:
    """Least-squares slope of log |error| against log h (the order in the mesh size)."""
    e = np.abs(np.asarray(errors, float))
    ok = e > 0
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(np.asarray(h, float)[ok]), np.log(e[ok]), 1)[0])


def convergence_rows(sizes, orders=(1, 2), poisson_ratio=None):
    """One row per (order, mesh) with errors against Timoshenko and against the extrapolated 3-D
    solution; and a summary dict (reference, fitted rates)."""
    c = _scene_module()
    rows = [cantilever_tip(cells, order, c, poisson_ratio) for order in orders for cells in sizes]
    h = {order: [1.0 / cells[0] for cells in sizes] for order in orders}
    quad = [r["tip_mm"] for r in rows if r["order"] == max(orders)]
    reference, p = richardson(h[max(orders)], quad) if len(sizes) >= 3 else (quad[-1], float("nan"))
    summary = {"reference_tip_mm": reference, "reference_order_p": p,
               "reference_vs_timoshenko": reference / rows[0]["timoshenko_mm"] - 1.0}
    for r in rows:
        r["error_vs_reference"] = r["tip_mm"] / reference - 1.0
    for order in orders:
        errs = [r["error_vs_reference"] for r in rows if r["order"] == order]
        summary[f"rate_h_order{order}"] = fitted_rate(h[order][:-1], errs[:-1]) if len(errs) > 2 else \
            fitted_rate(h[order], errs)
    return rows, summary


def main(argv=None):
    ap = add_mode_arguments(argparse.ArgumentParser(description=__doc__.split("\n\n")[0]),
                            quick_help="4 meshes up to 40x4x4 cells", smoke_help="2 coarse meshes")
    ap.add_argument("--poisson", type=float, default=None, metavar="NU",
                    help="Poisson ratio (default: the scene's)")
    args = ap.parse_args(argv)
    mode = mode_of(args)
    rows, summary = convergence_rows(SIZES[mode], poisson_ratio=args.poisson)
    print(f"cantilever, Poisson ratio {rows[0]['poisson_ratio']:g}")
    print(f"{'order':>5} {'cells':>8} {'tets':>7} {'dofs':>7} {'tip mm':>9} {'vs Timoshenko':>14} "
          f"{'vs 3-D ref':>11} {'solve s':>8}")
    for r in rows:
        print(f"{r['order']:>5} {r['cells']:>8} {r['tets']:>7} {r['dofs']:>7} {r['tip_mm']:>9.5f} "
              f"{100 * r['error_vs_timoshenko']:>+13.3f}% {100 * r['error_vs_reference']:>+10.3f}% {r['solve_s']:>8.2f}")
    print(f"3-D reference (Richardson, quadratic, p = {summary['reference_order_p']:.2f}): "
          f"{summary['reference_tip_mm']:.5f} mm = Timoshenko {100 * summary['reference_vs_timoshenko']:+.3f}%")
    print("fitted rates in h (error vs the 3-D reference, finest mesh left out; in DOFs: rate / 3): "
          + ", ".join(f"order {o}: {summary[f'rate_h_order{o}']:.2f}" for o in (1, 2)))
    write_json(args.json, "bench_cantilever_convergence", mode, rows, **summary)


if __name__ == "__main__":
    main()
