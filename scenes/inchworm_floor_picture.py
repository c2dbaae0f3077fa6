"""A picture of the inchworm standing on the floor during the pull: one gait step from rest on the
floor z = 0 (gravity, IPC barrier, friction) in the paper's fixed-box mode and with the real
robot's switchable-friction legs, each drawn at the end of its pull phase, side by side.

``softsim run scenes/inchworm_floor_picture.py [--out DIR]`` writes ``inchworm_floor_pull.png``
(two side views from −y, coloured by height, the floor drawn in grey, each panel titled with the
lowest node's height above the floor), ``pull_fixed-box.pvd`` / ``pull_friction.pvd`` (one frame
each, timestep 1 = the end of the pull: the pulled body, its cables with their tension, the floor)
and ``pull_heights.csv`` (mode, l1, l2, lowest node height in mm, per phase), and prints
the lowest height: it is always > 0, nothing goes below the floor (0.075 mm fixed boxes, 0.100 mm
friction legs on the shipped 3,344-tet mesh; d̂ = 0.13 mm).
The picture in ``docs/images/inchworm_floor_pull.png`` is this script's output on the shipped
mesh. Much shorter than ``scenes/inchworm_floor.py`` (which runs the five regression inputs in
three modes): two gait steps in all.
"""
from pathlib import Path

import numpy as np

from softsim.apps.inchworm.floor import FloorInchworm, FloorParams
from softsim.units import MM

#: The cable shortenings (l1, l2) of the pull drawn, mm.
PULL_MM = (20.0, 20.0)
#: The modes drawn: (FloorParams.contact_mode, panel label).
MODES = (("fixed-box", "fixed boxes + floor"), ("friction", "friction legs + floor"))
PHASES = ("fix_front", "pull", "switch", "release")
#: Size of the robot's mesh (the default 3,000 picks the shipped 3,344-tet mesh).
TARGET_TETS = 3000


def pull_frames(pull_mm=PULL_MM, modes=MODES):
    """One gait step from rest per mode: ``[(label, robot, positions at the end of the pull (n, 3) m,
    {phase: lowest node height m}, what the components draw at the end of the pull)]``."""
    out = []
    for mode, label in modes:
        robot = FloorInchworm(floor=FloorParams(contact_mode=mode), target_tets=TARGET_TETS)
        robot.reset()
        result = robot.step(pull_mm[0] * MM, pull_mm[1] * MM, record=True)
        frames = result.info["frames"]
        lowest = {phase: float(frames[phase][:, 2].min()) for phase in PHASES if phase in frames}
        out.append((label, robot, frames["pull"], lowest, result.info["parts"]["pull"]))
    return out


def draw(panels, path, pull_mm=PULL_MM):
    """Side views (seen from −y, painter's order, faces coloured by height and shaded by how much
    they face the viewer) of each panel's body, the floor z = 0 drawn in grey."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import Normalize

    top = max(float(p[2][:, 2].max()) for p in panels) / MM
    norm, cmap = Normalize(0.0, top), plt.get_cmap("viridis")
    fig, axes = plt.subplots(len(panels), 1, figsize=(8.0, 2.7 * len(panels)), dpi=100, squeeze=False,
                             layout="constrained")
    for ax, (label, robot, x, lowest, _) in zip(axes[:, 0], panels):
        faces = robot.mesh.boundary_faces()[:, :3]
        tri = x[faces] / MM                                               # (f, 3, 3) mm
        order = np.argsort(-tri[:, :, 1].mean(axis=1))                     # farthest (largest y) first
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        facing = np.abs(normal[:, 1]) / np.maximum(np.linalg.norm(normal, axis=1), 1e-30)
        rgba = cmap(norm(tri[:, :, 2].mean(axis=1)))
        rgba[:, :3] *= (0.45 + 0.55 * facing)[:, None]
        ax.add_collection(PolyCollection(tri[order][:, :, [0, 2]], facecolors=rgba[order],
                                         edgecolors=(0, 0, 0, 0.12), linewidths=0.2))
        xs = x[:, 0] / MM
        ax.axhspan(-4.0, 0.0, color="0.7", zorder=0)
        ax.axhline(0.0, color="0.3", linewidth=0.8)
        ax.set_xlim(xs.min() - 5, xs.max() + 5)
        ax.set_ylim(-4.0, top + 3.0)
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("z [mm]")
        ax.set_title(f"{label}, end of the ({pull_mm[0]:g}, {pull_mm[1]:g}) mm pull: lowest node "
                     f"{lowest['pull'] / MM:.4f} mm above the floor", fontsize=9)
    fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=axes[:, 0].tolist(), label="height above the floor [mm]",
                 shrink=0.8)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path


def run(out_dir: Path, steps: int | None = None, progress=None) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    bar = progress(total=len(MODES), desc="inchworm pull on the floor") if progress else None
    panels = []
    for mode in MODES:
        panels += pull_frames(PULL_MM, (mode,))
        if bar:
            bar.update(1)
    if bar:
        bar.close()
    with open(out_dir / "pull_heights.csv", "w") as f:
        f.write("mode,l1_mm,l2_mm," + ",".join(f"lowest_{p}_mm" for p in PHASES) + "\n")
        for label, _, _, lowest, _ in panels:
            f.write(f"{label},{PULL_MM[0]:g},{PULL_MM[1]:g}," +
                    ",".join(f"{lowest.get(p, np.nan) / MM:.6g}" for p in PHASES) + "\n")
    from softsim.io import VTUSeries
    for (mode, _), (_, robot, x, _, parts) in zip(MODES, panels):
        robot.body.positions = x
        VTUSeries(out_dir, f"pull_{mode}", kind="static").write(robot.scene, 1.0, pieces=parts)
    summary = {"tets": panels[0][1].mesh.n_tets, "pull_mm": list(PULL_MM),
               "lowest_node_in_pull_mm": {label: lowest["pull"] / MM for label, _, _, lowest, _ in panels},
               "lowest_node_any_phase_mm": min(min(lowest.values()) for *_, lowest, _ in panels) / MM,
               "table": str(out_dir / "pull_heights.csv")}
    try:
        summary["picture"] = str(draw(panels, out_dir / "inchworm_floor_pull.png"))
    except ImportError:
        pass
    print(f"lowest node height in any phase: {summary['lowest_node_any_phase_mm']:.4f} mm (floor z = 0)")
    return summary


if __name__ == "__main__":
    from softsim.commands.run import script_main
    script_main(run, "out/inchworm_floor_picture", __doc__)
