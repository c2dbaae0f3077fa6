"""A PneuNet bending finger: six sealed chambers in one elastomer body over a stiff
strain-limiting bottom layer, inflated in steps — softsim's version of a SoftRobots PneuNet scene
(SurfacePressureConstraint on every chamber's wall).

SOFA / SoftRobots                                   softsim
--------------------------------------------------  ----------------------------------------------
MeshVTKLoader / MeshSTLLoader of body and cavities  build_mesh(): trimesh + manifold3d booleans,
                                                    tetrahedralize (cavities labelled cavity_<j>)
TetrahedronFEMForceField, 2 regions (E, ν)          SoftBody(mesh, {0: elastomer, 1: strain layer})
BoxROI + RestShapeSpringsForceField                 scene.add(FixedBox(lo, hi))
SurfacePressureConstraint(triangles=cavity,         scene.add(PressureCavity("cavity_<j>"))
  valueType="pressure" / "volumeGrowth")              .set_pressure(p) / .set_volume_growth(dV)
StaticSolver                                        scene.solve_static()

Geometry (mm): a 96 × 16 × 16 mm body (the elastomer, E = 150 kPa, ν = 0.45) whose bottom 2 mm
are the strain-limiting layer (E = 3 MPa), with six sealed 12 × 10 × 9 mm chambers in a row above
a 4 mm base (3 mm side and top walls, 3 mm between neighbouring chambers). The classic PneuNet's
gaps between the chamber blocks (whose walls push on each other) are left out, so no walls touch
and the scene needs no contact (softsim has self-contact, ``Contact(self_contact=True)``, which the
inchworm's floor gait can switch on; this scene does not add it): the chambers lengthen the top of the
finger against the layer. The end
x = 0 is clamped. The layer is the tets whose centroid lies below z = 2 mm (the mesh has no interface
plane there, so the layer's top is jagged at the element size).

``softsim run scenes/pneunet.py [--steps N] [--out DIR]`` inflates all chambers together in N
equal pressure steps (default 6) to 20 kPa (pressure control), then controls each chamber's volume
on its own: the three chambers nearest the clamp keep their volume, the three nearest the tip give
back half their growth (volume control; the multipliers are the pressures this takes). It writes
``pneunet_tip.csv`` (phase, pressure kPa and volume mm³ of every chamber, tip position mm, Newton
iterations), ``tip_trajectory.png``, ``pneunet.png`` (the inflated finger in 3-D, its chambers seen
through it), a frame per step with a ParaView ``.pvd`` index (the body and the chamber walls with
their pressure and volume; timestep = fraction of the pressure, 1 + 1/N for the volume-control
frame), and prints
the SoftRobots-style pressure / volume table after each phase.
"""
from pathlib import Path

import numpy as np

from softsim.actuators import PressureCavity
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.io import VTUSeries
from softsim.material import Material
from softsim.mesh import TetMesh, tetrahedralize
from softsim.scene import Scene
from softsim.units import MM
from softsim.viewer.sliders import ActuatorSlider, LiveScene

ELASTOMER = Material(150e3, 0.45, 1070.0)          # Pa, -, kg/m^3
STRAIN_LAYER = Material(3e6, 0.45, 1200.0)
LENGTH_MM, WIDTH_MM, BASE_MM, LAYER_MM, HEIGHT_MM = 96.0, 16.0, 4.0, 2.0, 16.0
CHAMBERS, PITCH_MM, BLOCK_MM, START_MM = 6, 15.0, 15.0, 3.0
END_WALL_MM, SIDE_WALL_MM = 1.5, 3.0               # chamber walls facing the next chamber / sides and top
MAX_PRESSURE = 20e3                                 # Pa (the chambers balloon past ~24 kPa: a limit point of pressure control)
TARGET_TETS = 4000


def chamber_boxes_mm():
    """(block lo, block hi, chamber lo, chamber hi) of every chamber, mm."""
    out = []
    half = WIDTH_MM / 2
    for k in range(CHAMBERS):
        x0 = START_MM + k * PITCH_MM
        block = (np.array([x0, -half, 0.0]), np.array([x0 + BLOCK_MM, half, HEIGHT_MM]))
        chamber = (np.array([x0 + END_WALL_MM, -half + SIDE_WALL_MM, BASE_MM]),
                   np.array([x0 + BLOCK_MM - END_WALL_MM, half - SIDE_WALL_MM, HEIGHT_MM - SIDE_WALL_MM]))
        out.append((*block, *chamber))
    return out


def _box(lo, hi):
    import trimesh
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(hi - lo).apply_translation((lo + hi) / 2)


def build_mesh(target_tets=None) -> TetMesh:
    """The finger's tet mesh (m): regions 0 (elastomer) and 1 (strain-limiting layer), surfaces
    ``cavity_0`` … ``cavity_5`` renamed in order of x (``chamber_0`` nearest the clamp)."""
    import trimesh
    from manifold3d import Manifold, Mesh

    def manifold(t):
        return Manifold(Mesh(vert_properties=np.asarray(t.vertices, np.float32), tri_verts=np.asarray(t.faces, np.uint32)))

    body = manifold(_box((0.0, -WIDTH_MM / 2, 0.0), (LENGTH_MM, WIDTH_MM / 2, BASE_MM)))
    for block_lo, block_hi, _, _ in chamber_boxes_mm():
        body = body + manifold(_box(block_lo, block_hi))
    m = body.to_mesh()
    outer = trimesh.Trimesh(np.asarray(m.vert_properties)[:, :3], np.asarray(m.tri_verts))
    voids = []
    for _, _, lo, hi in chamber_boxes_mm():
        void = _box(lo, hi)
        void.invert()
        voids.append(void)
    mesh = tetrahedralize(trimesh.util.concatenate([outer] + voids), target_tets=target_tets or TARGET_TETS, units="mm")
    centroid_z = mesh.vertices[mesh.tets].mean(axis=1)[:, 2]
    regions = np.where(centroid_z < LAYER_MM * MM, 1, 0)
    by_x = sorted((n for n in mesh.surfaces if n.startswith("cavity_")),
                  key=lambda n: mesh.vertices[mesh.surfaces[n]].mean(axis=(0, 1))[0])
    surfaces = {f"chamber_{k}": mesh.surfaces[n] for k, n in enumerate(by_x)}
    return TetMesh.from_arrays(mesh.vertices, mesh.tets, regions, {0: "elastomer", 1: "strain_limiting"},
                               surfaces=surfaces)


def build_scene(target_tets=None, **solver_options):
    """(scene, chambers, tip vertex indices): the clamped finger with one PressureCavity per chamber."""
    mesh = build_mesh(target_tets)
    scene = Scene(SoftBody(mesh, {0: ELASTOMER, 1: STRAIN_LAYER}), **solver_options)
    scene.add(FixedBox(np.array([-0.01, -WIDTH_MM, -1.0]) * MM, np.array([0.01, WIDTH_MM, HEIGHT_MM + 1]) * MM,
                       name="clamp"))
    chambers = [scene.add(PressureCavity(f"chamber_{k}")) for k in range(CHAMBERS)]
    tip = mesh.select_box(np.array([LENGTH_MM - 0.01, -WIDTH_MM, -1.0]) * MM, np.array([LENGTH_MM + 0.01, WIDTH_MM, 10.0]) * MM)
    return scene, chambers, tip


#: ``softsim run scenes/pneunet.py --view``: the finger live, a pressure slider per chamber.
VIEW = LiveScene(build=lambda: build_scene()[0],
                 sliders=[ActuatorSlider(f"chamber_{k}", "pressure", 0.0, MAX_PRESSURE) for k in range(CHAMBERS)])


def pressure_volume_table(chambers) -> str:
    """SoftRobots-style lines: chamber, mode, pressure (kPa), volume and volume growth (mm³)."""
    lines = [f"{'chamber':>10} {'mode':>8} {'pressure kPa':>13} {'volume mm3':>11} {'growth mm3':>11}"]
    for c in chambers:
        lines.append(f"{c.name:>10} {c.mode:>8} {c.pressure / 1e3:13.4f} {c.volume / MM ** 3:11.2f} "
                     f"{c.volume_growth / MM ** 3:11.2f}")
    return "\n".join(lines)


def _row(phase, scene, chambers, tip, iterations):
    return (phase, *[c.pressure / 1e3 for c in chambers], *[c.volume / MM ** 3 for c in chambers],
            *(scene.body.positions[tip].mean(axis=0) / MM), iterations)


def run(out_dir: Path, steps: int | None = None, progress=None) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene, chambers, tip = build_scene()
    n = steps or 6
    series = VTUSeries(out_dir, "pneunet", kind="static")   # timestep: the fraction of the pressure; 1 + 1/n: volume control
    series.write(scene, 0.0)
    bar = progress(total=n + 1, desc="pneunet inflation") if progress else None
    rows = [_row(0, scene, chambers, tip, 0)]
    # phase 1, pressure control: every chamber at the same pressure, in n steps
    for k in range(1, n + 1):
        p = MAX_PRESSURE * k / n
        for c in chambers:
            c.set_pressure(p)
        result = scene.solve_static(f"pneunet {p / 1e3:.2f} kPa: ")
        rows.append(_row(1, scene, chambers, tip, result.iterations))
        series.write(scene, k / n)
        if bar:
            bar.update(1)
            bar.set_postfix(pressure_kPa=f"{p / 1e3:.1f}")
    print(pressure_volume_table(chambers))
    inflated_tip = scene.body.positions[tip].mean(axis=0) / MM
    inflated = scene.body.positions
    # phase 2, volume control per chamber: the three nearest the clamp keep their volume, the three
    # nearest the tip give back half their growth; the multipliers are the pressures this takes
    for k, c in enumerate(chambers):
        c.set_volume_growth(c.volume_growth * (1.0 if k < CHAMBERS // 2 else 0.5))
    held = scene.solve_static("pneunet volume control: ")
    rows.append(_row(2, scene, chambers, tip, held.iterations))
    series.write(scene, (n + 1) / n)
    if bar:
        bar.update(1)
        bar.close()
    print(pressure_volume_table(chambers))
    table = np.array(rows)
    header = ("phase," + ",".join(f"pressure_{k}_kPa" for k in range(CHAMBERS)) + ","
              + ",".join(f"volume_{k}_mm3" for k in range(CHAMBERS)) + ",tip_x_mm,tip_y_mm,tip_z_mm,newton_iterations")
    np.savetxt(out_dir / "pneunet_tip.csv", table, delimiter=",", comments="", header=header,
               fmt=["%d"] + ["%.6f"] * (2 * CHAMBERS + 3) + ["%d"])
    summary = {"tets": scene.body.n_tets, "chambers": CHAMBERS, "final_pressure_kPa": MAX_PRESSURE / 1e3,
               "inflated_tip_mm": np.round(inflated_tip, 3).tolist(),
               "tip_deflection_mm": float(np.linalg.norm(inflated_tip - table[0, -4:-1])),
               "total_volume_growth_mm3": float(sum(rows[n][1 + CHAMBERS:1 + 2 * CHAMBERS]) - sum(rows[0][1 + CHAMBERS:1 + 2 * CHAMBERS])),
               "volume_control_pressures_kPa": np.round([c.pressure / 1e3 for c in chambers], 3).tolist(),
               "volume_control_tip_mm": np.round(table[-1, -4:-1], 3).tolist(),
               "table": str(out_dir / "pneunet_tip.csv"), "series": str(series.index_path)}
    summary["picture"] = str(plot_tip_trajectory(table, out_dir / "tip_trajectory.png"))
    draw_finger(scene, inflated, out_dir / "pneunet.png")
    return summary


def draw_finger(scene, positions, path) -> Path:
    """3-D picture of the finger at ``positions`` (the end of the inflation), see-through so its
    chambers (blue) show, with the rest shape's outline."""
    from softsim.viz import render_scene
    render_scene(scene, positions, path=path, cavities=True, body_alpha=0.35, show_rest=True, elev=20, azim=-70,
                 figsize=(7.2, 4.8), title=f"PneuNet finger at {MAX_PRESSURE / 1e3:.0f} kPa (rest outline in grey)")
    return Path(path)


def plot_tip_trajectory(table, path) -> Path:
    """PNG of the tip's path in the x-z plane, coloured by pressure (mm, kPa)."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=(5.5, 4.2), dpi=100)
    ax = fig.add_subplot()
    inflation = table[:, 0] <= 1
    x, z, p = table[:, -4], table[:, -2], table[:, 1:1 + CHAMBERS].mean(axis=1)
    ax.plot(x[inflation], z[inflation], "-", color="0.6")
    points = ax.scatter(x[inflation], z[inflation], c=p[inflation], cmap="viridis", zorder=3)
    fig.colorbar(points, ax=ax, label="pressure [kPa]")
    if np.any(~inflation):
        ax.plot(x[~inflation], z[~inflation], "s", color="tab:red", label="volume control: tip half released")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel("tip x [mm]")
    ax.set_ylabel("tip z [mm]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("PneuNet finger: tip trajectory")
    fig.savefig(path)
    return Path(path)


if __name__ == "__main__":
    from softsim.commands.run import script_main
    script_main(run, "out/pneunet", __doc__)
