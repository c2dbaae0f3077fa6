"""The SoftRobots finger driven by inverse actuation: its tip follows a sequence of targets, the
cable tension chosen at every target by softsim's QP inverse solver on the FEM model —
softsim's version of SoftRobots.Inverse's finger example (PositionEffector on the tip,
CableActuator, QPInverseProblemSolver).

SOFA / SoftRobots.Inverse                        softsim
-----------------------------------------------  -------------------------------------------------
PositionEffector(indices=tip, effectorGoal=...)  PositionGoal(tip_points, target)
CableActuator(maxPositiveDisp=..., minForce=0)   ActuatorBounds(cable, force=(0, max), stroke=(0, max))
QPInverseProblemSolver                           InverseSolver(scene, goals, bounds).solve()

The targets lie on the finger's reachable curve (one cable, one degree of freedom): the tip
positions of forward solves at tensions spread over the range, visited in order (3-D goals: the
finger curls, so its tip's height and sideways position alone would be met twice along the curve).
One last target is out of reach (past the largest tension allowed): the solver ends at the bound,
its constrained optimum.

``softsim run scenes/finger_inverse.py [--steps N] [--out DIR]`` visits N targets (default 4; 12
with ``python scenes/finger_inverse.py --full``), prints the tracking error (mm) on the FEM model and the iterations per target,
writes ``finger_inverse.csv`` and a VTU per target.
"""
from pathlib import Path

import numpy as np

from softsim.embedding import EmbeddedPoints
from softsim.inverse import ActuatorBounds, InverseSolver, PositionGoal
from softsim.io import VTUSeries, write_csv_table
from softsim.units import MM



def _sibling(name):
    """The scene script ``name``.py next to this one, as a module (scenes/finger.py builds the finger)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(f"softsim_scene_{name}", Path(__file__).with_name(f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_finger = _sibling("finger")
TIP_X_MM, build_scene = _finger.TIP_X_MM, _finger.build_scene

MAX_TENSION = 3.0                    # N
TIP_MM = (TIP_X_MM + 2.0, 7.5, 7.5)  # the effector point, 2 mm inside the tip face


def targets(scene, cable, tip, n):
    """n reachable tip targets (forward solves at tensions spread over (0, 0.8 MAX_TENSION]) and one
    beyond reach, m; the scene is returned to rest."""
    out = []
    for t in np.linspace(0.8 * MAX_TENSION / n, 0.8 * MAX_TENSION, n):
        cable.set_tension(float(t))
        scene.solve_static("finger targets: ")
        out.append(tip.positions(scene.body.positions)[0].copy())
    cable.set_tension(MAX_TENSION * 1.2)
    scene.solve_static("finger targets: ")
    out.append(tip.positions(scene.body.positions)[0].copy())
    cable.set_tension(0.0)
    scene.solve_static("finger rest: ")
    return out


def run(out_dir: Path, steps: int | None = None, progress=None, full: bool = False) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene, cable, _ = build_scene()
    tip = EmbeddedPoints(scene.body.mesh, [np.array(TIP_MM) * MM], what="fingertip")
    n = steps or (12 if full else 4)
    goals = targets(scene, cable, tip, n)
    goal = PositionGoal(tip, goals[0])
    solver = InverseSolver(scene, [goal], [ActuatorBounds(cable, force=(0.0, MAX_TENSION),
                                                          stroke=(0.0, cable.max_shortening))], tolerance=1e-5)
    series = VTUSeries(out_dir, "finger_inverse", kind="static")   # timestep: the target number
    series.write(scene, 0.0)
    bar = progress(total=len(goals), desc="finger inverse") if progress else None
    rows = []
    for k, target in enumerate(goals):
        goal.set_target(target)
        result = solver.solve()
        err_mm = goal.distance(scene.body.positions) / MM
        rows.append((k, *(target / MM), err_mm, cable.tension, cable.shortening / MM, result.iterations,
                     result.status == "reached", result.time))
        series.write(scene, float(k + 1))
        print(f"target {k}: ({', '.join(f'{c:.2f}' for c in target / MM)}) mm  error {err_mm:.4f} mm  "
              f"tension {cable.tension:.3f} N  shortening {cable.shortening / MM:.2f} mm  "
              f"{result.iterations} iterations  {result.status}  {result.time:.2f} s")
        if bar:
            bar.update(1)
    if bar:
        bar.close()
    table = np.array(rows, float)
    write_csv_table(out_dir / "finger_inverse.csv", table, "target,target_x_mm,target_y_mm,target_z_mm,error_mm,"
                    "tension_N,shortening_mm,iterations,reached,time_s")
    reachable = table[:-1]
    return {"tets": scene.body.n_tets, "targets": len(goals),
            "max_error_reachable_mm": float(reachable[:, 4].max()),
            "error_unreachable_mm": float(table[-1, 4]), "unreachable_tension_N": float(table[-1, 5]),
            "mean_iterations": float(table[:, 7].mean()), "mean_time_per_target_s": float(table[:, 9].mean()),
            "series": str(series.index_path), "table": str(out_dir / "finger_inverse.csv")}


if __name__ == "__main__":
    from softsim.commands.run import script_main
    script_main(run, "out/finger_inverse", __doc__,
                extra_arguments=lambda p: p.add_argument("--full", action="store_true", help="12 targets"))
