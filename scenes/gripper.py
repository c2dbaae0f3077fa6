"""A three-finger soft gripper (SoftRobots' cable-driven finger, three times) closes on a soft
cylinder resting on the floor and lifts it against gravity by friction, dynamically.

Each finger is its own body (the shipped ``finger.vtk``, 389 tets, E = 600 kPa), hung tip down
from a base at 120° steps around the object, its cable side facing the object. The object is a
soft cylinder (its own body, E = 200 kPa) on a floor. Three phases of implicit Euler:

1. ``settle``: the object settles on the floor under gravity;
2. ``close``: the cables' tensions ramp up, the fingers curl onto the object;
3. ``lift``: the base (each finger's top 20 mm, a :class:`~softsim.constraints.PrescribedMotion`)
   rises along a path; the object goes up with it, held by friction alone.

Contact (IPC) keeps every body off every other and off the floor, with friction (μ = 0.8 between
the bodies, 0.5 on the floor). After every step a brute-force check (every vertex against every
element of the other bodies) confirms that nothing interpenetrates. Prints, per phase, the grasp
force of each finger (the contact force on it), the friction that carries the object, and the
object's lift; writes a VTU series per body, a CSV of every step and ``gripper.png``.

``softsim run scenes/gripper.py`` runs a short version (10 ms steps, ~1 min); ``--steps N`` sets
the steps of the lift (the close phase scales with it); ``python scenes/gripper.py --full`` runs
the full one (5 ms steps, 20 mm lift).
"""
import json
from pathlib import Path

import numpy as np

from softsim.actuators import Cable
from softsim.assets import softrobots_asset
from softsim.body import SoftBody
from softsim.constraints import PrescribedMotion, RigidPath
from softsim.contact import Contact, Friction, Plane
from softsim.io import VTUSeries, write_csv_table
from softsim.material import Material
from softsim.mesh import TetMesh, box_mesh, load_mesh
from softsim.multibody import BodySet, interpenetrations
from softsim.scene import Scene
from softsim.solver import ImplicitEuler
from softsim.units import MM

FINGER_E, FINGER_NU, FINGER_RHO = 600e3, 0.45, 1070.0      # Pa, -, kg/m^3 (SoftRobots' finger)
OBJECT_E, OBJECT_NU, OBJECT_RHO = 200e3, 0.45, 500.0       # a soft foam cylinder
OBJECT_RADIUS, OBJECT_HEIGHT = 15 * MM, 30 * MM
FINGER_GAP = 3 * MM             # from the finger's inner face to the cylinder at rest
TIP_HEIGHT = 8 * MM             # of the fingertip above the floor at rest
BASE_LENGTH = 20 * MM           # the finger's top, held by the base
MU_BODIES, MU_FLOOR = 0.8, 0.5
DHAT = 0.2 * MM                 # contact activation distance
MAX_TENSION = 1.5               # N per cable


def cylinder_mesh(radius, height, cells=4, layers=4) -> TetMesh:
    """A solid cylinder on z = 0: a box mesh of the square [-1, 1]² mapped onto the disc (the
    elliptical grid map (u, v) → (u √(1 − v²/2), v √(1 − u²/2)), smooth and orientation
    preserving), m."""
    box = box_mesh((-1, -1, 0), (1, 1, height), (cells, cells, layers))
    u, v = box.vertices[:, 0], box.vertices[:, 1]
    X = box.vertices.copy()
    X[:, 0] = radius * u * np.sqrt(1 - v * v / 2)
    X[:, 1] = radius * v * np.sqrt(1 - u * u / 2)
    return TetMesh(X, box.tets)


def finger_frame(angle):
    """(R, O): the rigid placement world = O + R local of a finger at ``angle`` (rad) around z.
    The finger's local −x (its length) points down, its local +y (the cable side, which the
    cable bends inward) towards the axis, local z tangential."""
    e_r = np.array([np.cos(angle), np.sin(angle), 0.0])
    e_t = np.array([-np.sin(angle), np.cos(angle), 0.0])
    e_z = np.array([0.0, 0.0, 1.0])
    R = np.column_stack([e_z, -e_r, -e_t])                    # det +1
    width = 15 * MM                                           # the finger's y and z extent
    length = 103.366 * MM
    O = (OBJECT_RADIUS + FINGER_GAP + width) * e_r + 0.5 * width * e_t + (TIP_HEIGHT + length) * e_z
    return R, O


def build_scene(n_fingers=3, slip_displacement=1e-5):
    """The gripper scene. Returns a dict: scene, bodies (fingers then object), cables, bases
    (the PrescribedMotion of each finger's top), contact, friction."""
    local = load_mesh(softrobots_asset("finger.vtk"), units="mm")
    cable_points = np.array(json.loads(softrobots_asset("finger_cable.json").read_text()), float) * MM
    pull_point = np.array([0.0, 12.5, 2.5]) * MM
    top = local.select_box(np.array([-BASE_LENGTH, -1, -1]) + [-1e-9, 0, 0], [1, 1, 1])
    fingers, placements = [], []
    for k in range(n_fingers):
        R, O = finger_frame(2 * np.pi * k / n_fingers)
        mesh = TetMesh(local.vertices @ R.T + O, local.tets, local.regions, dict(local.region_names))
        fingers.append(SoftBody(mesh, Material(FINGER_E, FINGER_NU, FINGER_RHO)))
        placements.append((R, O))
    cyl = cylinder_mesh(OBJECT_RADIUS, OBJECT_HEIGHT)
    cyl = TetMesh(cyl.vertices + [0.0, 0.0, 0.5 * DHAT], cyl.tets)
    target = SoftBody(cyl, Material(OBJECT_E, OBJECT_NU, OBJECT_RHO))
    names = [f"finger-{k + 1}" for k in range(n_fingers)] + ["object"]
    scene = Scene(BodySet(fingers + [target], names=names), gravity=(0.0, 0.0, -9.81))
    cables, bases = [], []
    for k, (finger, (R, O)) in enumerate(zip(fingers, placements)):
        bases.append(scene.add(PrescribedMotion(RigidPath([0.0, 1.0]), vertices=top, name=f"base-{k + 1}"),
                               body=finger))
        cable = scene.add(Cable(cable_points @ R.T + O, pull_point=R @ pull_point + O,
                                name=f"cable-{k + 1}"), body=finger)
        cable.set_tension(0.0)
        cables.append(cable)
    contact = scene.add(Contact([Plane(name="floor")], activation_distance=DHAT))
    friction = scene.add(Friction(contact, mu=MU_BODIES, pairs={("*", "floor"): MU_FLOOR},
                                  slip_displacement=slip_displacement))
    return dict(scene=scene, fingers=fingers, object=target, cables=cables, bases=bases, contact=contact,
                friction=friction)


def grasp_forces(setup):
    """What the fingers do to the object (they touch nothing else): per finger the contact
    (normal) force on it from the object, N (3,); the fingers' total contact + friction force on
    the object (minus the sum of the forces on the fingers), N (3,); and their friction on the
    object alone, N (3,)."""
    scene, contact, friction = setup["scene"], setup["contact"], setup["friction"]
    x = scene.body.positions
    f = contact.contact_forces(x)
    dofs, g = friction.gradient(x)
    fr = np.zeros(scene.body.n_dofs)
    np.add.at(fr, dofs, -g)
    fr = fr.reshape(-1, 3)
    n = len(setup["fingers"])
    fingers = slice(0, int(scene.body.offsets[n]))
    per_finger = [f[scene.body.vertex_slice(k)].sum(axis=0) for k in range(n)]
    return per_finger, -(f + fr)[fingers].sum(axis=0), -fr[fingers].sum(axis=0)


def simulate(setup, dt, plan, lift_height, callback=None):
    """Step ``setup`` through ``plan`` ([(phase, steps), ...] of "settle", "close", "hold",
    "lift") with implicit Euler steps of ``dt`` s: the cables' tensions ramp to
    :data:`MAX_TENSION` over "close", the base rises by ``lift_height`` m over "lift". After every
    step the brute-force overlap check runs (a RuntimeError names the bodies) and
    ``callback(phase, step, setup, result)`` if given. Returns (rows of the per-step table,
    {phase: its figures at its end})."""
    scene, obj, contact = setup["scene"], setup["object"], setup["contact"]
    integrator = ImplicitEuler(scene, dt, rayleigh_mass=2.0, newton_iterations=12, tolerance=1e-5)
    z0 = obj.positions[:, 2].mean()
    base0 = setup["bases"][0].reference[:, 2].mean()
    rows, phases, step = [], {}, 0
    lift_start = None
    for phase, n in plan:
        if phase == "lift":
            t0 = scene.time
            lift_start = obj.positions[:, 2].mean() - z0
            for b in setup["bases"]:
                b.path = RigidPath([t0, t0 + n * dt], [[0, 0, 0], [0, 0, lift_height]])
        for i in range(1, n + 1):
            step += 1
            if phase == "close":
                for c in setup["cables"]:
                    c.set_tension(MAX_TENSION * i / n)
            if phase == "lift":
                for b in setup["bases"]:
                    b.move_to(scene.time + dt)
            result = integrator.step()
            overlaps = interpenetrations(scene.body)
            if overlaps:
                raise RuntimeError(f"gripper step {step} ({phase}): bodies interpenetrate: {overlaps}")
            per_finger, on_object, friction_on_object = grasp_forces(setup)
            lift = obj.positions[:, 2].mean() - z0
            base = setup["bases"][0].targets[:, 2].mean() - base0
            normal = [float(np.linalg.norm(f[:2])) for f in per_finger]
            rows.append([step, scene.time, base / MM, lift / MM, *normal, friction_on_object[2], on_object[2],
                         contact.minimum_distance(scene.body.positions) / MM, result.iterations])
            phases[phase] = dict(time_s=round(scene.time, 4), base_rise_mm=round(float(base / MM), 3),
                                 object_lift_mm=round(float(lift / MM), 3),
                                 grasp_force_N=[round(v, 4) for v in normal],
                                 friction_up_on_object_N=round(float(friction_on_object[2]), 4) + 0.0,
                                 fingers_up_on_object_N=round(float(on_object[2]), 4) + 0.0,
                                 cable_tension_N=round(float(setup["cables"][0].tension), 3))
            if phase == "lift":
                phases[phase]["object_rise_in_lift_mm"] = round(float((lift - lift_start) / MM), 3)
            if callback is not None:
                callback(phase, step, setup, result)
    return rows, phases


def run(out_dir: Path, steps: int | None = None, progress=None, full: bool = False) -> dict:
    """Settle, close, hold and lift; returns the summary (per-phase figures, files)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    dt = 0.005 if full else 0.01
    lift_height = (20 if full else 8) * MM
    n_lift = steps or (80 if full else 24)
    plan = [("settle", 5), ("close", max(8, n_lift // 2)), ("hold", 4), ("lift", n_lift)]
    setup = build_scene(slip_displacement=1e-3 * dt)        # ε = ε_v h, ε_v = 1 mm/s
    scene, obj = setup["scene"], setup["object"]
    series = [VTUSeries(out_dir, name) for name in scene.body.names]
    for s, b in zip(series, scene.bodies):
        s.write(b, 0.0)
    total = sum(n for _, n in plan)
    bar = progress(total=total, desc="gripper") if progress else None

    def after_step(phase, step, setup, result):
        if bar:
            bar.update(1)
            bar.set_postfix(phase=phase)
        if step % 2 == 0 or step == total:
            for s, b in zip(series, scene.bodies):
                s.write(b, round(scene.time, 6))

    rows, phases = simulate(setup, dt, plan, lift_height, after_step)
    if bar:
        bar.close()
    n_fingers = len(setup["fingers"])
    write_csv_table(out_dir / "gripper.csv", np.array(rows),
                    "step,time_s,base_rise_mm,object_lift_mm," +
                    ",".join(f"grasp_{k + 1}_N" for k in range(n_fingers)) +
                    ",friction_up_N,fingers_up_N,min_distance_mm,newton_iterations")
    lift = phases["lift"]
    summary = {"bodies": scene.body.names, "tets": [b.n_tets for b in scene.bodies], "dt_s": dt,
               "object_weight_N": round(float(obj.masses.sum() * 9.81), 5), "phases": phases,
               "object_rise_over_base_rise": round(lift["object_rise_in_lift_mm"] / lift["base_rise_mm"], 4),
               "interpenetrating_vertices": 0, "steps": len(rows), "table": str(out_dir / "gripper.csv")}
    try:
        summary["picture"] = str(render(setup, out_dir / "gripper.png"))
    except ImportError:
        pass
    return summary


def render(setup, path):
    """The gripper and the object at their current positions (matplotlib 3-D), coloured by body."""
    from softsim.viz import render_surface

    scene = setup["scene"]
    values = scene.body.vertex_body().astype(float)
    render_surface(scene.body.mesh, scene.body.positions, values=values, path=path, cmap="tab10", vmin=0, vmax=9,
                   label="body", elev=18, azim=-50, title="three soft fingers lifting a soft cylinder",
                   figsize=(6.4, 6.4))
    return path


if __name__ == "__main__":
    from softsim.commands.run import script_main
    script_main(run, "out/gripper", __doc__,
                extra_arguments=lambda p: p.add_argument("--full", action="store_true", help="the full run (5 ms steps, 20 mm lift)"))
