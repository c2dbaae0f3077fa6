"""Combined actuation: a soft beam with two chambers controlled independently and a cable, in
static and dynamic solves (SoftRobots: two SurfacePressureConstraints and a CableConstraint in one
scene).

Geometry (mm): an 80 × 20 × 20 beam along x clamped at x = 0 (E = 200 kPa, ν = 0.45), with two
sealed 64 × 6 × 12 mm chambers side by side (left y > 0, right y < 0) and a cable along the top
(z = 8 mm) from a motor behind the clamp to an anchor near the tip.

``softsim run scenes/multi_cavity.py [--steps N] [--out DIR]`` runs

1. **force / pressure control** (static): the left chamber alone (the beam bends to the right),
   then the right one too (it straightens and lengthens), then the cable's tension on top (it
   bends up);
2. **displacement / volume control** (static): the volumes and the cable shortening reached in 1
   are imposed exactly; the multipliers give back the pressures and the tension;
3. **dynamics**: implicit Euler (N steps of 5 ms, default 40) after the left chamber is vented
   (zero pressure) and the cable released, the right chamber still held at its volume.

It writes ``multi_cavity.csv`` (phase, chamber pressures kPa and volumes mm³, cable tension N and
shortening mm, tip position mm, time s), ``tip.png``, ``multi_cavity.png`` (the beam after
phase 1 in 3-D, its chambers and cable seen through it), the series ``multi_cavity.pvd`` (the
static phases; timestep = load case / 4) and ``multi_cavity_dynamic.pvd`` (timestep = s since
the venting) with the body, the chamber walls (pressure, volume) and the cable (tension), and
prints the
SoftRobots-style table of the cavities and the cable after each static phase.
"""
from pathlib import Path

import numpy as np

from softsim.actuators import Cable, PressureCavity
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.io import VTUSeries
from softsim.material import Material
from softsim.mesh import TetMesh, tetrahedralize
from softsim.scene import Scene
from softsim.solver import ImplicitEuler
from softsim.viewer.sliders import ActuatorSlider, LiveScene
from softsim.units import MM

MATERIAL = Material(200e3, 0.45, 1070.0)
LENGTH_MM, HALF_MM = 80.0, 10.0
CHAMBERS_MM = {"left": ((8.0, 2.0, -6.0), (72.0, 8.0, 6.0)), "right": ((8.0, -8.0, -6.0), (72.0, -2.0, 6.0))}
CABLE_Z_MM = 8.0
PRESSURE, TENSION = 12e3, 0.4                      # Pa, N
DT = 5e-3                                          # s
TARGET_TETS = 3000


def _box(lo, hi):
    import trimesh
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(hi - lo).apply_translation((lo + hi) / 2)


def build_scene(target_tets=None):
    """(scene, {"left": cavity, "right": cavity}, cable, tip vertices)."""
    import trimesh
    voids = []
    for lo, hi in CHAMBERS_MM.values():
        v = _box(lo, hi)
        v.invert()
        voids.append(v)
    surface = trimesh.util.concatenate([_box((0.0, -HALF_MM, -HALF_MM), (LENGTH_MM, HALF_MM, HALF_MM))] + voids)
    mesh = tetrahedralize(surface, target_tets=target_tets or TARGET_TETS, units="mm")
    named = {}
    for name in (n for n in mesh.surfaces if n.startswith("cavity_")):
        side = "left" if mesh.vertices[mesh.surfaces[name]].mean(axis=(0, 1))[1] > 0 else "right"
        named[side] = mesh.surfaces[name]
    mesh = TetMesh.from_arrays(mesh.vertices, mesh.tets, mesh.regions, mesh.region_names, surfaces=named)
    scene = Scene(SoftBody(mesh, MATERIAL))
    scene.add(FixedBox(np.array([-0.01, -11, -11]) * MM, np.array([0.01, 11, 11]) * MM, name="clamp"))
    cavities = {side: scene.add(PressureCavity(side)) for side in ("left", "right")}
    points = np.column_stack([np.linspace(2.0, 76.0, 6), np.zeros(6), np.full(6, CABLE_Z_MM)]) * MM
    cable = scene.add(Cable(points, pull_point=np.array([-5.0, 0.0, CABLE_Z_MM]) * MM, name="cable"))
    tip = mesh.select_box(np.array([LENGTH_MM - 0.01, -11, -11]) * MM, np.array([LENGTH_MM + 0.01, 11, 11]) * MM)
    return scene, cavities, cable, tip


#: ``softsim run scenes/multi_cavity.py --view``: the arm live (implicit Euler), both chambers'
#: pressures and the cable's tension on sliders.
VIEW = LiveScene(build=lambda: build_scene()[0], dt=DT,
                 sliders=[ActuatorSlider("left", "pressure", 0.0, 2 * PRESSURE),
                          ActuatorSlider("right", "pressure", 0.0, 2 * PRESSURE),
                          ActuatorSlider("cable", "tension", 0.0, 2 * TENSION)],
                 integrator_options=dict(rayleigh_mass=2.0, rayleigh_stiffness=0.005, newton_iterations=5,
                                         tolerance=1e-8))


def actuation_table(cavities, cable) -> str:
    """SoftRobots-style lines: every cavity's mode, pressure, volume, growth; the cable's tension."""
    lines = [f"{'actuator':>8} {'mode':>12} {'pressure kPa':>13} {'volume mm3':>11} {'growth mm3':>11}"]
    for c in cavities.values():
        lines.append(f"{c.name:>8} {c.mode:>12} {c.pressure / 1e3:13.4f} {c.volume / MM ** 3:11.2f} "
                     f"{c.volume_growth / MM ** 3:11.2f}")
    lines.append(f"{'cable':>8} {cable.mode:>12} tension {cable.tension:.4f} N, shortening {cable.shortening / MM:.4f} mm")
    return "\n".join(lines)


def _row(phase, scene, cavities, cable, tip, time_s):
    c = list(cavities.values())
    return (phase, *[x.pressure / 1e3 for x in c], *[x.volume / MM ** 3 for x in c], cable.tension,
            cable.shortening / MM, *(scene.body.positions[tip].mean(axis=0) / MM), time_s)


def run(out_dir: Path, steps: int | None = None, progress=None) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene, cavities, cable, tip = build_scene()
    left, right = cavities["left"], cavities["right"]
    n = 40 if steps is None else steps
    # the static phases: timestep = the load case's number / 4 (rest, left, +right, +cable, volume control)
    series = VTUSeries(out_dir, "multi_cavity", kind="static")
    series.write(scene, 0.0)
    rows = [_row(0, scene, cavities, cable, tip, 0.0)]
    bar = progress(total=5 + n, desc="multi-cavity") if progress else None
    # 1. force / pressure control
    cable.set_tension(0.0)
    for setting in (lambda: left.set_pressure(PRESSURE), lambda: right.set_pressure(PRESSURE),
                    lambda: cable.set_tension(TENSION)):
        setting()
        scene.solve_static()
        rows.append(_row(1, scene, cavities, cable, tip, 0.0))
        series.write(scene, (len(rows) - 1) / 4)
        if bar:
            bar.update(1)
    print(actuation_table(cavities, cable))
    forced = scene.body.positions.copy()
    draw_beam(scene, out_dir / "multi_cavity.png")
    # 2. displacement / volume control at the reached volumes and shortening, from rest
    targets = {k: c.volume_growth for k, c in cavities.items()}
    shortening = cable.shortening
    scene.body.positions = scene.body.rest_positions
    for k, c in cavities.items():
        c.set_volume_growth(targets[k])
    cable.set_shortening(shortening)
    scene.solve_static()
    rows.append(_row(2, scene, cavities, cable, tip, 0.0))
    series.write(scene, (len(rows) - 1) / 4)
    if bar:
        bar.update(1)
    print(actuation_table(cavities, cable))
    same_state_mm = float(np.abs(scene.body.positions - forced).max() / MM)
    # 3. dynamics: vent the left chamber, release the cable, hold the right chamber's volume
    left.set_pressure(0.0)
    cable.release()
    integrator = ImplicitEuler(scene, DT, rayleigh_mass=2.0, rayleigh_stiffness=0.005, newton_iterations=5,
                               tolerance=1e-8)
    dynamic = VTUSeries(out_dir, "multi_cavity_dynamic", kind="dynamic")   # timestep: s since the venting
    dynamic.write(scene, 0.0, velocities=integrator.velocities)
    for k in range(n):
        integrator.step()
        rows.append(_row(3, scene, cavities, cable, tip, integrator.time))
        if (k + 1) % 5 == 0 or k + 1 == n:
            dynamic.write(scene, integrator.time, velocities=integrator.velocities)
        if bar:
            bar.update(1)
    if bar:
        bar.update(1)
        bar.close()
    table = np.array(rows)
    header = ("phase,pressure_left_kPa,pressure_right_kPa,volume_left_mm3,volume_right_mm3,tension_N,"
              "shortening_mm,tip_x_mm,tip_y_mm,tip_z_mm,time_s")
    np.savetxt(out_dir / "multi_cavity.csv", table, delimiter=",", comments="", header=header,
               fmt=["%d"] + ["%.6f"] * 10)
    summary = {"tets": scene.body.n_tets,
               "pressure_tip_mm": np.round(table[3, 7:10], 3).tolist(),
               "volume_control_pressures_kPa": np.round(table[4, 1:3], 4).tolist(),
               "volume_control_tension_N": round(float(table[4, 5]), 5),
               "volume_vs_pressure_state_mm": same_state_mm,
               "dynamic_steps": n, "final_tip_mm": np.round(table[-1, 7:10], 3).tolist(),
               "right_pressure_after_venting_kPa": round(float(right.pressure / 1e3), 4),
               "table": str(out_dir / "multi_cavity.csv"), "series": str(series.index_path)}
    summary["picture"] = str(plot_tip(table, out_dir / "tip.png"))
    return summary


def draw_beam(scene, path) -> Path:
    """3-D picture of the beam (see-through: its two chambers in blue, the cable in red)."""
    from softsim.viz import render_scene
    render_scene(scene, path=path, cavities=True, body_alpha=0.3, show_rest=True, elev=25, azim=-55,
                 figsize=(7.2, 4.8), title="chambers at 12 kPa, cable at 0.4 N (grey: rest)")
    return Path(path)


def plot_tip(table, path) -> Path:
    """PNG of the tip's y and z (mm) through the static phases and over time in the dynamic one."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=(6.4, 3.6), dpi=100)
    ax_static, ax_dyn = fig.subplots(1, 2)
    static = table[table[:, 0] < 3]
    ax_static.plot(static[:, 8], static[:, 9], "o-")
    for k, label in enumerate(["rest", "left", "+right", "+cable", "volume ctl"][:len(static)]):
        ax_static.annotate(label, static[k, 8:10], fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax_static.set_xlabel("tip y [mm]")
    ax_static.set_ylabel("tip z [mm]")
    ax_static.set_title("static phases", fontsize=9)
    dyn = table[table[:, 0] == 3]
    ax_dyn.plot(dyn[:, 10], dyn[:, 8], label="y")
    ax_dyn.plot(dyn[:, 10], dyn[:, 9], label="z")
    ax_dyn.set_xlabel("time [s]")
    ax_dyn.set_ylabel("tip [mm]")
    ax_dyn.set_title("left vented, cable released", fontsize=9)
    ax_dyn.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    return Path(path)


if __name__ == "__main__":
    from softsim.commands.run import script_main
    script_main(run, "out/multi_cavity", __doc__)
