"""A soft cube dropped on the floor (implicit Euler, IPC contact and friction): it falls, bounces
off the floor without ever passing through it, and comes to rest carrying its weight.

``softsim run scenes/cube_drop.py [--steps N] [--out DIR]`` takes N steps of 2 ms (default 150,
0.3 s), writes a frame per 5 steps with a ParaView ``.pvd`` index (the body with its velocity and
contact pressure, the floor; timestep = simulated time in s), ``cube_drop.csv`` (time, centre
height, lowest point, vertical velocity, contact force / weight, Newton iterations) and a picture
of the cube at rest on the floor, and prints the lowest point ever reached (always > 0: the floor is
z = 0).
"""
from pathlib import Path

import numpy as np

from softsim.body import SoftBody
from softsim.contact import Contact, Friction, Plane
from softsim.io import VTUSeries, write_csv_table
from softsim.material import Material
from softsim.mesh import box_mesh
from softsim.scene import Scene
from softsim.solver import ImplicitEuler
from softsim.units import MM

EDGE_MM, DROP_HEIGHT_MM, CELLS = 20.0, 5.0, 4               # cube edge, gap under it at t = 0, cells per edge
YOUNGS_MODULUS, POISSON_RATIO, DENSITY = 100e3, 0.45, 1100.0  # Pa, -, kg/m^3 (soft silicone)
DT, MU = 2e-3, 0.5                                          # s, floor friction
RAYLEIGH_MASS, RAYLEIGH_STIFFNESS = 2.0, 2e-3               # 1/s, s


def build_scene(cells=CELLS, drop_height_mm=DROP_HEIGHT_MM):
    """The cube above the floor z = 0: (scene, contact, integrator)."""
    h, a = drop_height_mm * MM, EDGE_MM * MM
    mesh = box_mesh((-a / 2, -a / 2, h), (a / 2, a / 2, h + a), (cells, cells, cells))
    scene = Scene(SoftBody(mesh, Material(YOUNGS_MODULUS, POISSON_RATIO, DENSITY)), gravity=(0.0, 0.0, -9.81))
    contact = scene.add(Contact([Plane(name="floor")]))
    scene.add(Friction(contact, mu=MU, slip_displacement=1e-3 * DT))      # ε_v = 1 mm/s
    integrator = ImplicitEuler(scene, DT, rayleigh_mass=RAYLEIGH_MASS, rayleigh_stiffness=RAYLEIGH_STIFFNESS,
                               newton_iterations=20, tolerance=1e-6)
    return scene, contact, integrator


def run(out_dir: Path, steps: int | None = None, progress=None) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene, contact, integrator = build_scene()
    body = scene.body
    weight = float(body.masses.sum()) * 9.81
    n = steps or 150
    series = VTUSeries(out_dir, "cube_drop", kind="dynamic")
    series.write(scene, 0.0, velocities=integrator.velocities)
    bar = progress(total=n, desc="cube drop") if progress else None
    rows = []
    for k in range(1, n + 1):
        result = integrator.step()
        x = body.positions
        rows.append((integrator.time, x[:, 2].mean() / MM, x[:, 2].min() / MM, integrator.velocities[:, 2].mean(),
                     contact.total_force(x)[2] / weight, result.iterations))
        if k % 5 == 0 or k == n:
            series.write(scene, integrator.time, velocities=integrator.velocities)
        if bar:
            bar.update(1)
            bar.set_postfix(lowest_mm=f"{rows[-1][2]:.3f}")
    if bar:
        bar.close()
    table = np.array(rows)
    write_csv_table(out_dir / "cube_drop.csv", table,
                    "time_s,centre_z_mm,lowest_z_mm,velocity_z_m_s,contact_force_over_weight,newton_iterations")
    summary = {"tets": body.n_tets, "steps": n, "time_s": float(table[-1, 0]),
               "lowest_point_ever_mm": float(table[:, 2].min()), "final_centre_z_mm": float(table[-1, 1]),
               "final_contact_force_over_weight": float(table[-1, 4]),
               "activation_distance_mm": contact.activation_distance / MM, "stiffness_N": contact.stiffness,
               "series": str(series.index_path), "table": str(out_dir / "cube_drop.csv")}
    try:
        from softsim.viz import render_scene
        png = out_dir / "cube_drop.png"
        render_scene(scene, path=png, elev=25, azim=-60,
                     title=f"cube on the floor at t = {integrator.time:.3f} s (lowest point "
                             f"{table[-1, 2]:.3f} mm)")
        summary["picture"] = str(png)
    except ImportError:
        pass
    return summary


if __name__ == "__main__":
    from softsim.commands.run import script_main
    script_main(run, "out/cube_drop", __doc__)
