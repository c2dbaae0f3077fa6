"""The two-chamber beam of ``multi_cavity.py`` driven by inverse actuation: its tip reaches 3-D
targets by the two chamber pressures and the cable's tension chosen by softsim's QP inverse solver
on the FEM model (SoftRobots.Inverse: two SurfacePressureActuators and a CableActuator with a
PositionEffector).

SOFA / SoftRobots.Inverse                          softsim
-------------------------------------------------  -----------------------------------------------
SurfacePressureActuator(minPressure, maxPressure)  ActuatorBounds(cavity, force=(p_min, p_max))
CableActuator(minForce=0, maxForce)                ActuatorBounds(cable, force=(0, T_max))
PositionEffector + EffectorGoal                    PositionGoal(tip, target)
QPInverseProblemSolver                             InverseSolver(scene, goals, bounds).solve()

The targets are tip positions of forward solves at known actuations inside the bounds (so they
are reachable), visited in order from rest; the last one is beyond reach (twice as far from the
rest tip as the left chamber's largest pressure brings it) and the solver ends at the bounds, its
constrained optimum.

``softsim run scenes/multi_cavity_inverse.py [--steps N] [--out DIR]`` visits N + 1 targets (default
N = 3; 6 with ``python scenes/multi_cavity_inverse.py --full``), prints the tracking error on the FEM
model, the pressures and the tension found against those that made each target.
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


_beam = _sibling("multi_cavity")
PRESSURE_RANGE = (0.0, 15e3)          # Pa, each chamber
MAX_TENSION = 0.6                     # N
TIP_MM = (_beam.LENGTH_MM - 2.0, 0.0, 0.0)
#: the actuations (left Pa, right Pa, tension N) whose tip positions are the reachable targets
ACTUATIONS = [(8e3, 0.0, 0.0), (8e3, 6e3, 0.2), (2e3, 10e3, 0.4), (12e3, 12e3, 0.0), (0.0, 12e3, 0.5),
              (5e3, 5e3, 0.3)]
FARTHEST = (15e3, 0.0, 0.0)   # the left chamber at its largest pressure: the unreachable target is twice as far


def run(out_dir: Path, steps: int | None = None, progress=None, full: bool = False) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene, cavities, cable, _ = _beam.build_scene()
    actuators = [cavities["left"], cavities["right"], cable]
    tip = EmbeddedPoints(scene.body.mesh, [np.array(TIP_MM) * MM], what="beam tip")
    n = min(steps or (6 if full else 3), len(ACTUATIONS))
    made = ACTUATIONS[:n] + [FARTHEST]
    rest = tip.positions(scene.body.positions)[0].copy()
    targets = []
    for pl, pr, t in made:
        cavities["left"].set_pressure(pl)
        cavities["right"].set_pressure(pr)
        cable.set_tension(t)
        scene.solve_static("multi-cavity targets: ")
        targets.append(tip.positions(scene.body.positions)[0].copy())
    targets[-1] = rest + 2.0 * (targets[-1] - rest)
    made[-1] = (np.nan, np.nan, np.nan)   # made by no actuation
    for a in actuators:
        a.set_force(0.0)
    scene.solve_static("multi-cavity rest: ")
    goal = PositionGoal(tip, targets[0])
    bounds = [ActuatorBounds(cavities["left"], force=PRESSURE_RANGE),
              ActuatorBounds(cavities["right"], force=PRESSURE_RANGE),
              ActuatorBounds(cable, force=(0.0, MAX_TENSION))]
    solver = InverseSolver(scene, [goal], bounds, tolerance=1e-5)
    series = VTUSeries(out_dir, "multi_cavity_inverse", kind="static")   # timestep: the target number
    series.write(scene, 0.0)
    rows = []
    bar = progress(total=len(targets), desc="multi-cavity inverse") if progress else None
    for k, (target, actuation) in enumerate(zip(targets, made)):
        goal.set_target(target)
        result = solver.solve()
        err_mm = goal.distance(scene.body.positions) / MM
        found = [a.force for a in actuators]
        rows.append((k, *(target / MM), err_mm, *found, *actuation, result.iterations, result.time))
        series.write(scene, float(k + 1))
        print(f"target {k}: error {err_mm:.4f} mm  pressures {found[0] / 1e3:.2f}, {found[1] / 1e3:.2f} kPa, "
              f"tension {found[2]:.3f} N (made by {actuation[0] / 1e3:.1f}, {actuation[1] / 1e3:.1f} kPa, "
              f"{actuation[2]:.2f} N)  {result.iterations} iterations  {result.status}  {result.time:.1f} s")
        if bar:
            bar.update(1)
    if bar:
        bar.close()
    table = np.array(rows, float)
    write_csv_table(out_dir / "multi_cavity_inverse.csv", table,
                    "target,target_x_mm,target_y_mm,target_z_mm,error_mm,left_Pa,right_Pa,tension_N,"
                    "made_left_Pa,made_right_Pa,made_tension_N,iterations,time_s")
    return {"tets": scene.body.n_tets, "targets": len(targets),
            "max_error_reachable_mm": float(table[:-1, 4].max()), "error_unreachable_mm": float(table[-1, 4]),
            "unreachable_right_kPa": float(table[-1, 6] / 1e3), "mean_iterations": float(table[:, -2].mean()),
            "series": str(series.index_path), "table": str(out_dir / "multi_cavity_inverse.csv")}


if __name__ == "__main__":
    from softsim.commands.run import script_main
    script_main(run, "out/multi_cavity_inverse", __doc__,
                extra_arguments=lambda p: p.add_argument("--full", action="store_true", help="6 targets"))
