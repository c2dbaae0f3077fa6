"""The PneuNet finger of ``pneunet.py`` driven by inverse actuation: its tip reaches targets in its
bending plane by the six chamber pressures chosen by softsim's QP inverse solver on the FEM model
(SoftRobots.Inverse: a SurfacePressureActuator per chamber and a PositionEffector with
``useDirections`` on the tip).

SOFA / SoftRobots.Inverse                          softsim
-------------------------------------------------  -----------------------------------------------
SurfacePressureActuator(minPressure=0,             ActuatorBounds(chamber, force=(0, 20 kPa))
  maxPressure=20 kPa) per chamber
PositionEffector(useDirections=[1, 0, 1])          PositionGoal(tip, target, directions=[x, z])
QPInverseProblemSolver                             InverseSolver(scene, goals, bounds).solve()

The targets are tip positions of forward solves at pressure patterns inside the bounds (the
chambers near the clamp inflated, all of them, those near the tip), visited in order from rest.
Six pressures for two goal coordinates: the solution is not unique, and the solver takes the
smallest change of pressures from where it stands (its regularisation), so the pressures found
differ from those that made the target while the tip is where it should be. The last target lies
beyond what 20 kPa in every chamber reaches: the solver ends with every chamber at its bound.

``softsim run scenes/pneunet_inverse.py [--steps N] [--out DIR]`` visits N + 1 targets (default 3,
at most 3), prints the tracking error (mm) on the FEM model and the pressures found.
"""
from pathlib import Path

import numpy as np

from softsim.embedding import EmbeddedPoints
from softsim.inverse import ActuatorBounds, InverseSolver, PositionGoal
from softsim.io import VTUSeries, write_csv_table
from softsim.units import MM


def _sibling(name):
    """The scene script ``name``.py next to this one, as a module."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(f"softsim_scene_{name}", Path(__file__).with_name(f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_pneunet = _sibling("pneunet")
MAX_PRESSURE = _pneunet.MAX_PRESSURE                 # Pa (the chambers balloon past ~24 kPa)
TIP_MM = (_pneunet.LENGTH_MM - 2.0, 0.0, 1.0)        # in the strain-limiting layer, 2 mm from the tip
BENDING_PLANE = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
PATTERNS_KPA = [(12, 12, 12, 0, 0, 0), (8, 8, 8, 8, 8, 8), (0, 0, 0, 14, 14, 14)]


def run(out_dir: Path, steps: int | None = None, progress=None) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene, chambers, _ = _pneunet.build_scene()
    tip = EmbeddedPoints(scene.body.mesh, [np.array(TIP_MM) * MM], what="PneuNet tip")
    patterns = PATTERNS_KPA[:min(steps or 3, len(PATTERNS_KPA))]
    rest = tip.positions(scene.body.positions)[0].copy()
    targets = []
    for pattern in patterns:
        for c, p in zip(chambers, pattern):
            c.set_pressure(p * 1e3)
        scene.solve_static("pneunet targets: ")
        targets.append(tip.positions(scene.body.positions)[0].copy())
    for c in chambers:
        c.set_pressure(MAX_PRESSURE)
    scene.solve_static("pneunet targets: ")
    targets.append(rest + 1.5 * (tip.positions(scene.body.positions)[0] - rest))   # beyond every bound
    for c in chambers:
        c.set_pressure(0.0)
    scene.solve_static("pneunet rest: ")
    goal = PositionGoal(tip, targets[0], directions=BENDING_PLANE)
    solver = InverseSolver(scene, [goal], [ActuatorBounds(c, force=(0.0, MAX_PRESSURE)) for c in chambers],
                           tolerance=1e-5)
    series = VTUSeries(out_dir, "pneunet_inverse", kind="static")   # timestep: the target number
    series.write(scene, 0.0)
    bar = progress(total=len(targets), desc="pneunet inverse") if progress else None
    rows = []
    for k, target in enumerate(targets):
        goal.set_target(target)
        result = solver.solve()
        err_mm = goal.distance(scene.body.positions) / MM
        rows.append((k, *(target / MM), err_mm, *(c.pressure for c in chambers), result.iterations, result.time))
        series.write(scene, float(k + 1))
        print(f"target {k}: error {err_mm:.4f} mm  pressures [{', '.join(f'{c.pressure / 1e3:.1f}' for c in chambers)}] "
              f"kPa  {result.iterations} iterations  {result.status}  {result.time:.1f} s")
        if bar:
            bar.update(1)
    if bar:
        bar.close()
    table = np.array(rows, float)
    write_csv_table(out_dir / "pneunet_inverse.csv", table, "target,target_x_mm,target_y_mm,target_z_mm,error_mm,"
                    + ",".join(f"{c.name}_Pa" for c in chambers) + ",iterations,time_s")
    return {"tets": scene.body.n_tets, "targets": len(targets), "max_error_reachable_mm": float(table[:-1, 4].max()),
            "error_unreachable_mm": float(table[-1, 4]), "mean_iterations": float(table[:, -2].mean()),
            "series": str(series.index_path), "table": str(out_dir / "pneunet_inverse.csv")}


if __name__ == "__main__":
    from softsim.commands.run import script_main
    script_main(run, "out/pneunet_inverse", __doc__)
