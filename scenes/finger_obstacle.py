"""The SoftRobots cable finger pressing on an obstacle: the finger of ``scenes/finger.py`` bends
towards a rigid block (IPC contact with a box obstacle, friction μ = 0.5) and pushes on it as the
cable is pulled further — a grasp-like contact SOFA would model with a contact distance and a
penalty or LCP response; here the finger never enters the block.

``softsim run scenes/finger_obstacle.py [--steps N] [--out DIR]`` pulls the cable in N equal
increments (default 8) up to 20 mm, writes a frame per increment (``finger_obstacle.pvd``: the
body with its contact pressure, the cable, the block; timestep = fraction of the pull),
``finger_obstacle.csv`` (shortening, tip position, cable tension, contact force on the block,
smallest distance to the block, Newton iterations) and ``finger_obstacle.png``, a 3-D picture of the
pressed finger, its cable (red) and the block.
"""
from pathlib import Path

import numpy as np

from softsim.contact import Contact, Friction, MeshObstacle
from softsim.io import VTUSeries, write_csv_table
from softsim.units import MM
from softsim.viewer import ActuatorSlider, LiveScene

BLOCK_MM = ((-112.0, 30.0, -10.0), (-70.0, 45.0, 25.0))     # a block beside the fingertip, +y side
MAX_PULL_MM, MU = 20.0, 0.5


def build_scene():
    """The finger scene of ``scenes/finger.py`` plus the block: (scene, cable, tip, contact, block)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("finger_scene", Path(__file__).with_name("finger.py"))
    finger = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(finger)
    scene, cable, tip = finger.build_scene()
    block = MeshObstacle.box(np.array(BLOCK_MM[0]) * MM, np.array(BLOCK_MM[1]) * MM, name="block")
    contact = scene.add(Contact([block]))
    scene.add(Friction(contact, mu=MU))
    return scene, cable, tip, contact, block


#: ``softsim run scenes/finger_obstacle.py --view``: the finger live beside its block, its cable
#: pulled with a slider (each move solved again, in contact).
VIEW = LiveScene(build=lambda: build_scene()[0],
                 sliders=[ActuatorSlider("cable", "shortening", 0.0, MAX_PULL_MM * MM)])


def run(out_dir: Path, steps: int | None = None, progress=None) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene, cable, tip, contact, block = build_scene()
    body = scene.body
    n = steps or 8
    series = VTUSeries(out_dir, "finger_obstacle", kind="static")    # timestep: the fraction of the pull
    series.write(scene, 0.0)
    bar = progress(total=n, desc="finger on a block") if progress else None
    rows = []
    for k in range(1, n + 1):
        d = MAX_PULL_MM * k / n
        cable.set_shortening(d * MM)
        result = scene.solve_static(f"finger pull {d:.2f} mm: ")
        x = body.positions
        force = contact.total_force(x)
        rows.append((d, *(x[tip].mean(axis=0) / MM), cable.tension, *force, contact.minimum_distance(x) / MM,
                     result.iterations))
        series.write(scene, k / n)
        if bar:
            bar.update(1)
            bar.set_postfix(block_force_N=f"{np.linalg.norm(force):.3f}")
    if bar:
        bar.close()
    table = np.array(rows)
    write_csv_table(out_dir / "finger_obstacle.csv", table,
                    "shortening_mm,tip_x_mm,tip_y_mm,tip_z_mm,tension_N,block_force_x_N,block_force_y_N,"
                    "block_force_z_N,min_distance_mm,newton_iterations")
    summary = {"tets": body.n_tets, "final_shortening_mm": float(table[-1, 0]),
               "final_tip_mm": np.round(table[-1, 1:4], 3).tolist(), "final_tension_N": float(table[-1, 4]),
               "final_block_force_N": np.round(table[-1, 5:8], 4).tolist(),
               "smallest_distance_to_block_mm": float(np.nanmin(np.where(np.isfinite(table[:, 8]), table[:, 8], np.nan)))
               if np.any(np.isfinite(table[:, 8])) else None,
               "series": str(series.index_path), "table": str(out_dir / "finger_obstacle.csv")}
    try:
        from softsim.viz import render_scene
        png = out_dir / "finger_obstacle.png"
        render_scene(scene, path=png, elev=35, azim=-125, figsize=(7.2, 5.4),
                     title=f"finger pressing on a block: cable {MAX_PULL_MM:.0f} mm, "
                             f"block force {np.linalg.norm(table[-1, 5:8]):.3f} N")
        summary["picture"] = str(png)
    except ImportError:
        pass
    return summary


if __name__ == "__main__":
    from softsim.commands.run import script_main
    script_main(run, "out/finger_obstacle", __doc__)
