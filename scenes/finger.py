"""The SoftRobots cable-driven finger, pulled by its cable — softsim's version of the
CableConstraint example of SoftRobots (SofaDefrost/SoftRobots, examples/component/constraint/
CableConstraint).

SOFA / SoftRobots                              softsim
---------------------------------------------  --------------------------------------------
MeshVTKLoader(filename="finger.vtk")           load_mesh("finger.vtk", units="mm")
TetrahedronFEMForceField(E=600 kPa, ν=0.45)    Material(600e3, 0.45)  (stable neo-Hookean)
BoxROI(box=[-15,0,0,5,10,15]) + RestShapeSpringsForceField / FixedConstraint
                                               scene.add(FixedBox(lo, hi))
CableConstraint(indices=..., pullPoint=[0,12.5,2.5], valueType="displacement")
                                               scene.add(Cable(points, pull_point=...))
                                               cable.set_shortening(δ) / cable.set_tension(T)
StaticSolver                                   scene.solve_static()

``softsim run scenes/finger.py [--steps N] [--out DIR]`` pulls the cable in N equal increments
(default 10) up to 20 mm, writes a frame per increment with a ParaView ``.pvd`` index (the body
and the cable with its tension; timestep = fraction of the pull), a PNG of the bent finger
coloured by displacement with its cable, and prints the tip position and the cable tension.
"""
import json
from pathlib import Path

import numpy as np

from softsim.actuators import Cable
from softsim.assets import softrobots_asset
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.io import VTUSeries, write_csv_table
from softsim.material import Material
from softsim.mesh import load_mesh
from softsim.scene import Scene
from softsim.units import MM
from softsim.viewer.sliders import ActuatorSlider, LiveScene

YOUNGS_MODULUS, POISSON_RATIO, DENSITY = 600e3, 0.45, 1070.0     # Pa, -, kg/m^3
FIXED_BOX_MM = ((-15.0, 0.0, 0.0), (5.0, 10.0, 15.0))             # SoftRobots' BoxROI
PULL_POINT_MM = (0.0, 12.5, 2.5)
MAX_PULL_MM = 20.0
TIP_X_MM = -103.366                                               # the fingertip face


def build_scene():
    """The finger scene: body, fixed box and cable. Returns (scene, cable, tip vertex indices)."""
    mesh = load_mesh(softrobots_asset("finger.vtk"), units="mm")
    points = np.array(json.loads(softrobots_asset("finger_cable.json").read_text()), float) * MM
    scene = Scene(SoftBody(mesh, Material(YOUNGS_MODULUS, POISSON_RATIO, DENSITY)))
    scene.add(FixedBox(np.array(FIXED_BOX_MM[0]) * MM, np.array(FIXED_BOX_MM[1]) * MM, name="base"))
    cable = scene.add(Cable(points, pull_point=np.array(PULL_POINT_MM) * MM, name="cable"))
    tip = mesh.select_box(np.array([TIP_X_MM - 0.01, -1, -1]) * MM, np.array([TIP_X_MM + 0.01, 16, 16]) * MM)
    return scene, cable, tip


#: ``softsim run scenes/finger.py --view``: the finger live, its cable pulled with a slider.
VIEW = LiveScene(build=lambda: build_scene()[0],
                 sliders=[ActuatorSlider("cable", "shortening", 0.0, MAX_PULL_MM * MM)])


def pull(scene, cable, tip, shortenings_mm):
    """Solve the finger at each cable shortening (mm); returns rows of
    (shortening mm, tip x y z mm, tension N, Newton iterations)."""
    rows = []
    for d in shortenings_mm:
        cable.set_shortening(d * MM)
        result = scene.solve_static(f"finger pull {d:.2f} mm: ")
        tip_mm = scene.body.positions[tip].mean(axis=0) / MM
        rows.append((d, *tip_mm, cable.tension, result.iterations))
    return rows


def run(out_dir: Path, steps: int | None = None, progress=None) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene, cable, tip = build_scene()
    n = steps or 10
    series = VTUSeries(out_dir, "finger", kind="static")     # timestep: the fraction of the pull
    series.write(scene, 0.0)
    bar = progress(total=n, desc="finger pull") if progress else None
    rows = []
    for k in range(1, n + 1):
        rows += pull(scene, cable, tip, [MAX_PULL_MM * k / n])
        series.write(scene, k / n)
        if bar:
            bar.update(1)
            bar.set_postfix(tension_N=f"{cable.tension:.3f}")
    if bar:
        bar.close()
    table = np.array(rows)
    write_csv_table(out_dir / "finger_pull.csv", table,
                    "shortening_mm,tip_x_mm,tip_y_mm,tip_z_mm,tension_N,newton_iterations")
    summary = {"tets": scene.body.n_tets, "final_shortening_mm": table[-1, 0],
               "final_tip_mm": np.round(table[-1, 1:4], 3).tolist(), "final_tension_N": table[-1, 4],
               "series": str(series.index_path), "table": str(out_dir / "finger_pull.csv")}
    try:
        from softsim.viz import render_scene
        png = out_dir / "finger.png"
        render_scene(scene, path=png,
                     title=f"finger, cable pulled {MAX_PULL_MM:.0f} mm, tension {cable.tension:.2f} N")
        summary["picture"] = str(png)
    except ImportError:
        pass
    return summary


if __name__ == "__main__":
    from softsim.commands.run import script_main
    script_main(run, "out/finger", __doc__)
