"""The inchworm soft robot of the reference paper walking: N gait steps.

Each step runs the paper's four phases — fix the front box, shorten the left and right cables by
l1 and l2, move the fix to the rear, release the cables — and the state (y1, y2, θ) is read at
the start of each step.

``softsim run scenes/inchworm_walk.py --steps 20 --out runs/walk`` writes

- ``states.csv`` (+ ``states.json``): the trajectory in the learning module's CSV format
  (``step,l1_mm,l2_mm,y1_mm,y2_mm,theta_deg``; the last row holds the final state);
- ``walk.pvd`` + ``walk_*.vtu``: the body and its cables (with their tension) at the end of every
  phase of every step (ParaView; timestep = gait step + phase / 4);
- ``path.png`` (planar path with headings), ``states.png`` (states and inputs per step),
  ``walk.gif`` (the gait from above beside a 3-D close-up that follows the body), ``pulled.png`` (the body with its cables pulled, in red).

The default inputs walk straight, turn left, walk, turn right (a fixed schedule); call
``run(out_dir, steps, inputs="random", seed=S)`` or pass an (N, 2) array of inputs in mm.
"""
from pathlib import Path

import numpy as np

from softsim.io import VTUSeries
from softsim.apps.inchworm import PHASES, Inchworm, InchwormParams
from softsim.apps.inchworm.pose import rigid_fit
from softsim.units import MM, m_to_mm, rad_to_deg

SCHEDULE_MM = [(20.0, 20.0)] * 4 + [(8.0, 24.0)] * 3 + [(20.0, 20.0)] * 3 + [(24.0, 8.0)] * 3


def default_inputs(steps: int, kind="schedule", seed: int = 0) -> np.ndarray:
    """(steps, 2) inputs in mm: the walking/turning schedule repeated, or uniform random in [0, 30]."""
    if isinstance(kind, str) and kind == "random":
        return np.random.default_rng(seed).uniform(0.0, 30.0, size=(steps, 2))
    if isinstance(kind, str):
        return np.array([SCHEDULE_MM[k % len(SCHEDULE_MM)] for k in range(steps)])
    inputs = np.asarray(kind, float).reshape(-1, 2)
    return inputs[:steps]


def run(out_dir: Path, steps: int | None = None, progress=None, inputs="schedule", seed: int = 0,
        params: InchwormParams | None = None) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    steps = steps or 20
    u_mm = default_inputs(steps, inputs, seed)
    robot = Inchworm(params or InchwormParams())
    series = VTUSeries(out_dir, "walk", kind="static")    # timestep: gait step + phase / 4 (quasi-static)
    series.write(robot.scene, 0.0)
    states = [robot.state()]
    frames = []
    pulled = pulled_parts = None
    bar = progress(total=len(u_mm), desc="inchworm gait") if progress else None
    times = []
    for k, (l1, l2) in enumerate(u_mm):
        result = robot.step(l1 * MM, l2 * MM, record=True)
        times.append(result.info["time"])
        for j, phase in enumerate(PHASES):
            x = result.info["frames"][phase]
            robot_positions = robot.body.positions
            robot.body.positions = x
            series.write(robot.scene, k + (j + 1) / len(PHASES), pieces=result.info["parts"][phase])
            robot.body.positions = robot_positions
            frames.append(x)
        if pulled is None and l1 + l2 > 0:
            pulled, pulled_parts = result.info["frames"]["pull"], result.info["parts"]["pull"]
        states.append(result.state)
        if bar:
            bar.update(1)
            s = result.state
            bar.set_postfix(y1_mm=f"{m_to_mm(s[0]):.1f}", y2_mm=f"{m_to_mm(s[1]):.1f}",
                            theta_deg=f"{rad_to_deg(s[2]):.1f}")
    if bar:
        bar.close()
    states = np.array(states)
    states_mm_deg = np.column_stack([m_to_mm(states[:, 0]), m_to_mm(states[:, 1]), rad_to_deg(states[:, 2])])

    from learning.data import Trajectory, write_trajectory
    traj = Trajectory(inputs=u_mm, states=states_mm_deg,
                      metadata={"source": "softsim scenes/inchworm_walk.py", "policy": str(inputs) if isinstance(inputs, str) else "given",
                                "seed": seed, "units": {"l": "mm", "y": "mm", "theta": "deg"},
                                "target_tets": robot.mesh.n_tets})
    write_trajectory(traj, out_dir / "states.csv")

    from softsim.viz import plot_path, plot_states, render_gait_animation, render_scene
    plot_path(states, path=out_dir / "path.png", title=f"inchworm path, {steps} steps")
    plot_states(states, u_mm * MM, path=out_dir / "states.png")
    # colour by deformation (distance from the best rigid placement of the rest shape), not by
    # the displacement, which is mostly the walk itself
    rest = robot.mesh.vertices
    deformation = []
    for x in frames:
        R, t = rigid_fit(rest, x)
        deformation.append(np.linalg.norm(x - (rest @ R.T + t), axis=1) / MM)
    titles = [f"step {k // len(PHASES) + 1}: {PHASES[k % len(PHASES)].replace('_', ' ')}" for k in range(len(frames))]
    render_gait_animation(robot.mesh, frames, out_dir / "walk.gif", view="top+3d", fps=8,
                          values=np.array(deformation), titles=titles, label="deformation [mm]", figsize=(10.0, 4.4),
                          dpi=80)
    if pulled is not None:
        render_scene(robot.scene, pulled, pieces=pulled_parts, path=out_dir / "pulled.png",
                     title="inchworm, cables pulled (red)")
    final = states_mm_deg[-1]
    return {"steps": steps, "tets": robot.mesh.n_tets,
            "final_y1_mm": round(float(final[0]), 3), "final_y2_mm": round(float(final[1]), 3),
            "final_theta_deg": round(float(final[2]), 3),
            "median_step_ms": round(1e3 * float(np.median(times)), 1),
            "states": str(out_dir / "states.csv"), "series": str(series.index_path),
            "path_plot": str(out_dir / "path.png"), "animation": str(out_dir / "walk.gif")}


def _arguments(parser):
    parser.add_argument("--inputs", choices=("schedule", "random"), default="schedule",
                        help="the walking/turning schedule or uniform random inputs in [0, 30] mm")
    parser.add_argument("--seed", type=int, default=0)


if __name__ == "__main__":
    from softsim.commands.run import script_main
    script_main(run, "out/inchworm_walk", __doc__, _arguments)
