"""The SoftRobots trunk driven by inverse actuation: its tip follows a 3-D path (a circle around
and below the tip's rest position), the tensions of its 8 cables chosen at every waypoint by
softsim's QP inverse solver on the FEM model — softsim's version of SoftRobots' trunk example
(SofaDefrost/SoftRobots, examples/tutorials/Trunk: 4 long and 4 short cables, CableActuator,
PositionEffector, QPInverseProblemSolver).

SOFA / SoftRobots.Inverse                          softsim
-------------------------------------------------  ------------------------------------------------
MeshVTKLoader(trunk.vtk)                           load_mesh(trunk.stl) tetrahedralised by TetGen
TetrahedronFEMForceField(E=450, ν=0.45), mm/kg/s   Material(450e3 Pa, 0.45), SI units
BoxROI([-20,-20,0],[20,20,20]) + fixed             FixedBox((-20, -20, 0), (20, 20, 20)) mm
cableL0..3 (20 points + pull point, to z ≈ 184)    Cable(points, name="long0".."long3")
cableS0..3 (10 points + pull point, to z ≈ 97)     Cable(points, name="short0".."short3")
CableActuator(maxPositiveDisp=40, minForce=0)      ActuatorBounds(cable, force=(0, T_max), stroke=(0, 40 mm))
PositionEffector([0, 0, 195]) + EffectorGoal       PositionGoal(tip, target)
QPInverseProblemSolver                             InverseSolver(scene, goals, bounds).solve()

The cable paths are SoftRobots' (``Trunk.__addCables``): for cable i, the points
``(0, d_y·17.5·j + 10, d_z·17.5·j + 21)`` and ``(…, d_z·17.5·j + 27)`` (mm), j = 0 … 9 (long) or
0 … 4 (short), d the unit vector along (0, 2 − 10, 195), turned by 1.57·i rad about the trunk's
axis; the first point (0, 10, 0) turned likewise is the pull point, in the fixed base. Eyelets
that lie outside the shipped trunk.stl (its necks are narrower than SoftRobots' trunk.vtk) are
moved toward the axis to 0.5 mm inside it (:func:`inside_surface`). Gravity is left out: at
SoftRobots' E = 450 kPa and 42 g the horizontal trunk droops 144 mm under its weight (measured
here), and the path is about what the cables do; 0.1 N on one long cable moves the tip 35 mm.

``softsim run scenes/trunk_inverse.py [--steps N] [--out DIR]`` visits N waypoints of the circle
(default 4; 12 with ``python scenes/trunk_inverse.py --full``), prints the tracking error on the
FEM model per waypoint, writes ``trunk_inverse.csv`` and a VTU per waypoint.
"""
from pathlib import Path

import numpy as np

from softsim.actuators import Cable
from softsim.assets import softrobots_asset
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.embedding import EmbeddedPoints
from softsim.inverse import ActuatorBounds, InverseSolver, PositionGoal
from softsim.io import VTUSeries, write_csv_table
from softsim.material import Material
from softsim.mesh import load_mesh
from softsim.scene import Scene
from softsim.units import MM

YOUNGS_MODULUS, POISSON_RATIO, TOTAL_MASS = 450e3, 0.45, 0.042     # Pa, -, kg (SoftRobots: 450 in mm/kg/s)
LENGTH1, LENGTH2, LENGTH_TRUNK = 10.0, 2.0, 195.0                  # mm
MAX_STROKE_MM, MAX_TENSION = 40.0, 0.5                             # mm, N
TIP_MM = (0.0, 0.0, 193.0)
CIRCLE_RADIUS_MM, CIRCLE_DROP_MM = 25.0, 10.0
TARGET_TETS = 1500


def cable_points_mm(i, long=True):
    """SoftRobots' trunk cable i (0..3), long or short: pull point first, then the eyelets, mm."""
    d = np.array([0.0, LENGTH2 - LENGTH1, LENGTH_TRUNK])
    d /= np.linalg.norm(d)
    theta = 1.57 * i
    c, s = np.cos(theta), np.sin(theta)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    pts = [[0.0, LENGTH1, 0.5]]   # the pull point, 0.5 mm inside the base face (SoftRobots: on it)
    for j in range(10 if long else 5):
        for dz in (21.0, 27.0):
            pts.append([d[0], d[1] * 17.5 * j + LENGTH1, d[2] * 17.5 * j + dz])
    return np.array(pts) @ R.T


def inside_surface(points_mm, surface, margin_mm=0.5, step_mm=0.1):
    """The points moved radially toward the trunk's axis, where they lie outside the shipped
    surface, to the first radius ``margin_mm`` inside it (SoftRobots' own trunk.vtk is fuller at a
    few eyelets than trunk.stl, and its BarycentricMapping extrapolates points outside from the
    nearest tet). One batched signed-distance query over every candidate radius."""
    p = np.array(points_mm, float)
    r = np.hypot(p[:, 0], p[:, 1])
    shrink = np.arange(0.0, r.max(), step_mm)
    factor = np.clip((r[:, None] - shrink[None, :]) / np.where(r > 0, r, 1.0)[:, None], 0.0, 1.0)   # (p, s)
    cand = np.concatenate([p[:, None, :2] * factor[..., None], np.repeat(p[:, None, 2:], len(shrink), 1)], axis=2)
    depth = surface.nearest.signed_distance(cand.reshape(-1, 3)).reshape(len(p), len(shrink))   # > 0 inside
    ok = depth >= margin_mm
    if not ok.any(axis=1).all():
        bad = int(np.flatnonzero(~ok.any(axis=1))[0])
        raise ValueError(f"trunk cable point {bad} at {p[bad]} mm: no point toward the axis lies inside the surface")
    return cand[np.arange(len(p)), ok.argmax(axis=1)]


def build_scene(target_tets=TARGET_TETS):
    """(scene, cables, tip points): the trunk, its fixed base and 8 cables."""
    mesh = load_mesh(softrobots_asset("trunk.stl"), units="mm", target_tets=target_tets)
    density = TOTAL_MASS / float(mesh.volumes().sum())   # kg/m^3 (SoftRobots gives the total mass)
    scene = Scene(SoftBody(mesh, Material(YOUNGS_MODULUS, POISSON_RATIO, density)))   # no gravity: see the docstring
    scene.add(FixedBox(np.array([-20.0, -20.0, -1.0]) * MM, np.array([20.0, 20.0, 20.0]) * MM, name="base"))
    import trimesh
    surface = trimesh.load(softrobots_asset("trunk.stl"))      # mm
    cables = [scene.add(Cable(inside_surface(cable_points_mm(i, long), surface) * MM, max_shortening=MAX_STROKE_MM * MM,
                              name=f"{'long' if long else 'short'}{i}"))
              for long in (True, False) for i in range(4)]
    tip = EmbeddedPoints(mesh, [np.array(TIP_MM) * MM], what="trunk tip")
    return scene, cables, tip


def waypoints(rest_tip, n):
    """n points of a circle of CIRCLE_RADIUS_MM around the rest tip, CIRCLE_DROP_MM nearer the base, m."""
    phi = 2 * np.pi * np.arange(n) / n
    ring = np.stack([np.cos(phi), np.sin(phi), np.zeros(n)], axis=1) * CIRCLE_RADIUS_MM
    return rest_tip + (ring + [0.0, 0.0, -CIRCLE_DROP_MM]) * MM


def run(out_dir: Path, steps: int | None = None, progress=None, full: bool = False) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene, cables, tip = build_scene()
    for c in cables:
        c.set_tension(0.0)
    scene.solve_static("trunk under gravity: ")
    rest_tip = tip.positions(scene.body.positions)[0].copy()
    path = waypoints(rest_tip, steps or (12 if full else 4))
    goal = PositionGoal(tip, path[0])
    bounds = [ActuatorBounds(c, force=(0.0, MAX_TENSION), stroke=(0.0, MAX_STROKE_MM * MM)) for c in cables]
    solver = InverseSolver(scene, [goal], bounds, tolerance=1e-5)
    series = VTUSeries(out_dir, "trunk_inverse", kind="static")   # timestep: the target number
    series.write(scene, 0.0)
    bar = progress(total=len(path), desc="trunk inverse") if progress else None
    rows = []
    for k, target in enumerate(path):
        goal.set_target(target)
        result = solver.solve()
        err_mm = goal.distance(scene.body.positions) / MM
        rows.append((k, *(target / MM), err_mm, *(c.tension for c in cables), result.iterations, result.time))
        series.write(scene, float(k + 1))
        print(f"waypoint {k}: ({', '.join(f'{v:.1f}' for v in target / MM)}) mm  error {err_mm:.4f} mm  "
              f"tensions [{', '.join(f'{c.tension:.2f}' for c in cables)}] N  {result.iterations} iterations  "
              f"{result.status}  {result.time:.1f} s")
        if bar:
            bar.update(1)
    if bar:
        bar.close()
    table = np.array(rows, float)
    header = "waypoint,target_x_mm,target_y_mm,target_z_mm,error_mm," + ",".join(f"tension_{c.name}_N" for c in cables)
    write_csv_table(out_dir / "trunk_inverse.csv", table, header + ",iterations,time_s")
    return {"tets": scene.body.n_tets, "waypoints": len(path), "max_error_mm": float(table[:, 4].max()),
            "mean_error_mm": float(table[:, 4].mean()), "mean_iterations": float(table[:, -2].mean()),
            "mean_time_per_waypoint_s": float(table[:, -1].mean()), "series": str(series.index_path),
            "table": str(out_dir / "trunk_inverse.csv")}


if __name__ == "__main__":
    from softsim.commands.run import script_main
    script_main(run, "out/trunk_inverse", __doc__,
                extra_arguments=lambda p: p.add_argument("--full", action="store_true", help="12 waypoints"))
