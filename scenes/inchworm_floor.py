"""The inchworm walking on a floor with contact (gravity, IPC barrier, friction): the paper's
fixed-box legs and the real robot's switchable-friction legs side by side, against the no-floor
gait (kinematic set-down of the rear foot).

``softsim run scenes/inchworm_floor.py [--steps N] [--out DIR]``:

- ``modes.csv`` / ``modes.md``: Δy1, Δy2 (mm), Δθ (deg) of one gait step from rest for each of the
  regression inputs (l1, l2) in the three modes, with the lowest point of the body during the
  pull (mm above the floor; the floor is z = 0);
- ``pull.png``: a side view of the body on the floor at the end of a (20, 20) mm pull (friction
  legs), coloured by height, the floor drawn, the lowest point in the title;
- N further gait steps of (20, 20) mm with the friction legs (default 2): ``walk.pvd`` + VTUs (the
  body with its contact pressure, the cables, the floor; timestep = gait steps).
"""
from pathlib import Path

import numpy as np

from softsim.apps.inchworm import Inchworm
from softsim.errors import ActuationError
from softsim.apps.inchworm.floor import FloorInchworm, FloorParams
from softsim.io import VTUSeries
from softsim.units import MM

#: The regression inputs (tests/regression/references.json), mm.
INPUTS_MM = ((10.0, 10.0), (18.0, 27.0), (25.0, 5.0), (30.0, 30.0), (5.0, 25.0))
MODES = ("no floor", "fixed-box + floor", "friction legs + floor")


def _robot(mode):
    if mode == "no floor":
        return Inchworm()
    return FloorInchworm(floor=FloorParams(contact_mode="fixed-box" if mode.startswith("fixed") else "friction"))


def compare_modes(inputs_mm=INPUTS_MM, progress=None):
    """One gait step from rest per input and mode: rows (mode, l1, l2, Δy1 mm, Δy2 mm, Δθ deg,
    lowest point during the pull mm, Newton iterations, seconds)."""
    rows = []
    for mode in MODES:
        robot = _robot(mode)
        for l1, l2 in inputs_mm:
            robot.reset()
            before = robot.state()
            try:
                result = robot.step(l1 * MM, l2 * MM, record=True)
            except ActuationError as exc:       # reported in the table, not hidden
                rows.append((mode, l1, l2, np.nan, np.nan, np.nan, np.nan, 0, np.nan))
                print(f"{mode} ({l1:g}, {l2:g}) mm failed: {exc}")
                if progress:
                    progress.update(1)
                continue
            d = result.state - before
            lowest = float(result.info["frames"]["pull"][:, 2].min() / MM)
            rows.append((mode, l1, l2, d[0] / MM, d[1] / MM, np.degrees(d[2]), lowest,
                         result.info["newton_iterations"], result.info["time"]))
            if progress:
                progress.update(1)
    return rows


def side_view(robot, positions, path, title):
    """Side view (along −y) of the body at ``positions`` coloured by height, with the floor."""
    from softsim.viz import render_surface
    fig = render_surface(robot.mesh, positions, values=positions[:, 2] / MM, label="height above the floor [mm]",
                         elev=0, azim=-90, title=title, figsize=(8, 3.6), dpi=120)
    ax = fig.axes[0]
    x = positions[:, 0] / MM
    xx, yy = np.meshgrid([x.min() - 5, x.max() + 5], [-25, 25])
    ax.plot_surface(xx, yy, np.zeros_like(xx), color="0.6", alpha=0.35)
    fig.savefig(path)
    return fig


def run(out_dir: Path, steps: int | None = None, progress=None) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    n_walk = 2 if steps is None else int(steps)
    bar = progress(total=len(MODES) * len(INPUTS_MM) + n_walk + 1, desc="inchworm on the floor") if progress else None
    rows = compare_modes(INPUTS_MM, bar)
    with open(out_dir / "modes.csv", "w") as f:
        f.write("mode,l1_mm,l2_mm,dy1_mm,dy2_mm,dtheta_deg,lowest_point_in_pull_mm,newton_iterations,seconds\n")
        for r in rows:
            f.write(",".join([r[0]] + [f"{v:.6g}" for v in r[1:]]) + "\n")
    lines = ["| l1, l2 (mm) | " + " | ".join(f"{m}: Δy1, Δy2 (mm), Δθ (°)" for m in MODES) + " |",
             "|---|" + "---|" * len(MODES)]
    for l1, l2 in INPUTS_MM:
        cells = [f"{r[3]:.2f}, {r[4]:.2f}, {r[5]:.2f}" for m in MODES for r in rows if r[0] == m and r[1:3] == (l1, l2)]
        lines.append(f"| {l1:g}, {l2:g} | " + " | ".join(cells) + " |")
    (out_dir / "modes.md").write_text("\n".join(lines) + "\n")
    # the picture, and a short walk with the friction legs
    robot = _robot("friction legs + floor")
    robot.reset()
    result = robot.step(20 * MM, 20 * MM, record=True)
    pulled = result.info["frames"]["pull"]
    summary = {"modes_table": str(out_dir / "modes.md"),
               "lowest_point_in_any_pull_mm": float(np.nanmin([r[6] for r in rows if r[0] != "no floor"])),
               "lowest_point_no_floor_mm": float(np.nanmin([r[6] for r in rows if r[0] == "no floor"]))}
    try:
        side_view(robot, pulled, out_dir / "pull.png",
                  f"friction legs, (20, 20) mm pull: lowest point {pulled[:, 2].min() / MM:.4f} mm above the floor")
        summary["picture"] = str(out_dir / "pull.png")
    except ImportError:
        pass
    if bar:
        bar.update(1)
    series = VTUSeries(out_dir, "walk", kind="static")    # timestep: gait steps
    series.write(robot.scene, 0.0)
    states = [robot.state()]
    for k in range(n_walk):
        states.append(robot.step(20 * MM, 20 * MM).state)
        series.write(robot.scene, float(k + 1))
        if bar:
            bar.update(1)
    if bar:
        bar.close()
    states = np.array(states)
    summary.update({"walk_steps": n_walk, "walk_dy1_mm_per_step": np.round(np.diff(states[:, 0]) / MM, 3).tolist(),
                    "series": str(series.index_path)})
    for m in MODES:
        summary[f"{m}: dy1 at (10, 10) mm"] = float(next(r[3] for r in rows if r[0] == m and r[1:3] == (10.0, 10.0)))
    return summary


if __name__ == "__main__":
    from softsim.commands.run import script_main
    script_main(run, "out/inchworm_floor", __doc__)
