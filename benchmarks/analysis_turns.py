"""Analysis of the inchworm's turns: why the friction legs turn far less per step than the fixed
boxes (~18° at pull (18, 27) mm; no floor: 24.5°), measured phase by phase and foot by foot.

    python benchmarks/analysis_turns.py [--smoke | --quick] [--json PATH] [--figure PNG] [--tets N]

For every model of the robot (no floor; fixed boxes + floor; friction legs + floor, with several
μ_down and μ_up) and every input (l1, l2) it runs one gait step from rest and reports

* the step: stride Δy1, drift Δy2 (mm) and turn Δθ (deg), and its budget: a body that ends in
  its rest shape (``rest_shape_error_mm`` ≈ 0) has the turn equal to the rear sole's yaw = the
  front sole's yaw change while the front grips (fix_front, pull) + the bend (rear minus front
  sole yaw at the end of the pull) + the rear sole's yaw change while the rear grips (switch,
  release); a sole is the nodes of a foot's bottom face
  (:func:`~softsim.apps.inchworm.body.sole_vertices`, the vertices of its fixed box), its
  attitude the best rigid fit to its rest shape;
* per phase (fix_front, pull, switch, release): the body's Δθ; per foot its yaw, pitch and roll
  at the phase's end and its yaw change; the slip of its *standing* vertices (boundary vertices
  of the foot within the barrier's d̂ of the floor at the phase's start and end): the largest
  planar displacement and the planar rigid motion of the patch (translation of its centroid,
  rotation about z); the foot's normal force ΣN and friction force |ΣF_t| (N) and the friction's
  torque about z about the patch's centroid (N·mm); with the fixed boxes the box's reaction (the
  body's other external forces balanced: the cables are internal), elsewhere the same balance
  as a check (≈ 0).

The forces are read at each phase's end with the phase's own friction lag (the slip measured from
the phase's start), by a subclass of :class:`~softsim.apps.inchworm.floor.FloorInchworm` that
reads them after each phase's solve; everything else comes from the positions before and after
each phase (``step(record=True)``).

``--figure PNG``: the floor gaits (fixed boxes, friction legs, corners pinned) from above over 10
steps of (18, 27) mm: the body's outline after each step, the front foot red, the rear foot blue;
the JSON's ``walks`` holds the turn, distance and rest-shape error of every step.

Measuring does not change the gait: a friction-leg robot stepped twice with and without the
force readings lands on bit-identical states (checked on the 2,076-tet mesh at (18, 27) mm, where
the pull drops a re-lagged solve).

The two models with each other's sliding friction separate the sliding foot's friction from the
grip: the friction legs with a frictionless sliding foot and lattice (``mu_up = mu_grid = 0``, the
fixed boxes' default) and the fixed boxes with the friction legs' ``mu_up = mu_grid = 0.05``.
A step the robot cannot take (:class:`~softsim.errors.ActuationError`) is reported in the
JSON's ``failures`` and left out of the tables.

Sizes: full run: the shipped 2,000-tet mesh (2,228 tets), 4 inputs × 4 models (the three and
:class:`HingedGripInchworm`), μ_down 0.5/2/5, μ_up 0.01/0.2 and the two swapped-sliding-friction
models on (18, 27) mm, and the fixed boxes, the friction legs and the friction legs with a
frictionless sliding foot at (18, 27) mm on the other shipped meshes (2,076, 3,344, 4,300,
5,718 tets): about 3 min with the figure on the loaded 2-core machine; ``--quick``: the shipped
600-tet mesh (2,076 tets), (18, 27) mm, the four models, μ_down 5 and the swapped sliding
friction (under a minute); ``--smoke``: the same mesh, (18, 27) mm, the two floor models.
Results and their reading: ``docs/turns.md``.
"""
import argparse
import time

import numpy as np

from _common import add_mode_arguments, machine, mode_of, write_json
from softsim.apps.inchworm import Inchworm, InchwormParams
from softsim.apps.inchworm.floor import FRONT, REAR, FloorInchworm, FloorParams
from softsim.apps.inchworm.pose import rigid_fit
from softsim.constraints import FixedRegion
from softsim.errors import ActuationError
from softsim.units import MM

INPUTS_MM = ((18.0, 27.0), (27.0, 18.0), (10.0, 10.0), (25.0, 5.0))
FIGURE_INPUT_MM = (18.0, 27.0)
FIGURE_STEPS = 10
FEET = {"front": FRONT, "rear": REAR}
HINGED = "friction legs, corners pinned"
BASE_MODELS = ("no floor", "fixed boxes + floor", "friction legs + floor", HINGED)


class MeasuredFloorInchworm(FloorInchworm):
    """A :class:`FloorInchworm` that reads the contact and friction forces at the end of every
    phase's solve (``info["forces"][phase]``: (contact, friction) forces, (n, 3) N each), while
    the friction is still lagged at that phase (its slip measured from the phase's start). A
    re-lagged solve that the floor robot dropped (``lag_failed``) leaves the friction lagged where
    that solve started, not where the kept equilibrium was solved: the forces are then read with
    the lag before it (kept here, as each solve's start replaces it)."""

    def __init__(self, *args, **kwargs):
        self._lags = [None]
        super().__init__(*args, **kwargs)
        lag = self.friction.lag

        def keeping_the_last(x, reference=None):
            self._lags = [self.friction._lag]
            lag(x, reference)
        self.friction.lag = keeping_the_last

    def _solve(self, phase, info, options=None):
        result = super()._solve(phase, info, options)
        if info["phases"][phase].get("lag_failed"):
            self.friction._lag = self._lags[0]    # the lag of the equilibrium the phase kept
        x = self.body.positions
        info.setdefault("forces", {})[phase] = (self.contact.contact_forces(x), self.friction.friction_forces(x))
        return result


class HingedGripInchworm(MeasuredFloorInchworm):
    """A diagnostic between the two models: the friction legs, but the gripping foot is pinned at
    the two bottom corners of its outer edge (the front foot's front edge in fix_front and pull,
    the rear foot's rear edge in switch and release, pinned where they stand when the foot goes
    down). The foot can pitch about that edge as with the friction legs, but it cannot slide or
    yaw: legs at the foot's two corners that grip perfectly (the pins hold all three
    directions, so they also hold the edge down, as the fixed box does). It separates the fixed
    box's grip against yaw from its grip against pitch."""

    hinged = True

    def __init__(self, params=None, floor=None, **overrides):
        self._hinges = None
        super().__init__(params, floor, **overrides)
        rest = self.mesh.vertices
        lo, hi = rest.min(axis=0), rest.max(axis=0)
        hinges = {}
        for name, x_edge in (("front", hi[0]), ("rear", lo[0])):
            corners = [np.argmin(np.linalg.norm(rest - [x_edge, y, lo[2]], axis=1)) for y in (lo[1], hi[1])]
            hinges[name] = self.scene.add(FixedRegion(vertices=corners, enabled=False, name=f"{name}_hinge"))
        self._hinges = hinges
        self.reset()

    def _legs(self, front_down: bool, grip: bool = None):
        super()._legs(front_down, grip)
        if self._hinges is None:
            return
        down, up = ("front", "rear") if front_down else ("rear", "front")
        self._hinges[up].disable()
        self._hinges[down].enable()       # pinned where its corners stand now


FRICTIONLESS_SLIDE = "friction legs, sliding foot frictionless"
SLIDING_FRICTION_BOXES = "fixed boxes, sliding foot mu 0.05"


def models(tets, mu_down=(), mu_up=(), hinged=False, sliding=False):
    """``{name: factory}``: the robots compared (the friction-leg variants on their own μ).
    ``sliding``: the two models with each other's sliding friction: the friction legs with a
    frictionless sliding foot and lattice (``mu_up = mu_grid = 0``, the fixed boxes' default), and
    the fixed boxes with the friction legs' ``mu_up = mu_grid = 0.05``."""
    params = InchwormParams(target_tets=tets)
    out = {"no floor": lambda: Inchworm(params.replace(warm_start=False)),
           "fixed boxes + floor": lambda: MeasuredFloorInchworm(params, FloorParams(contact_mode="fixed-box")),
           "friction legs + floor": lambda: MeasuredFloorInchworm(params, FloorParams(contact_mode="friction"))}
    if hinged:
        out[HINGED] = lambda: HingedGripInchworm(params, FloorParams(contact_mode="friction"))
    for mu in mu_down:
        out[f"friction legs, mu_down {mu:g}"] = (
            lambda mu=mu: MeasuredFloorInchworm(params, FloorParams(contact_mode="friction", mu_down=mu)))
    for mu in mu_up:
        out[f"friction legs, mu_up {mu:g}"] = (
            lambda mu=mu: MeasuredFloorInchworm(params, FloorParams(contact_mode="friction", mu_up=mu)))
    if sliding:
        out[FRICTIONLESS_SLIDE] = lambda: MeasuredFloorInchworm(
            params, FloorParams(contact_mode="friction", mu_up=0.0, mu_grid=0.0))
        out[SLIDING_FRICTION_BOXES] = lambda: MeasuredFloorInchworm(
            params, FloorParams(contact_mode="fixed-box", mu_up=0.05, mu_grid=0.05))
    return out


# ------------------------------------------------------------------ geometry
def region_vertices(mesh, label) -> np.ndarray:
    """Every node of the tets of region ``label``."""
    return np.unique(mesh.tets[mesh.regions == label])


def attitude_deg(rest, x):
    """(yaw, pitch, roll) in degrees of the best rigid fit of ``rest`` onto ``x`` (R = Rz Ry Rx;
    pitch > 0 is nose-down for a foot pointing along +x, roll > 0 lifts its +y (left) side)."""
    R, _ = rigid_fit(rest, x)
    yaw = np.arctan2(R[1, 0], R[0, 0])
    pitch = np.arcsin(np.clip(-R[2, 0], -1.0, 1.0))
    roll = np.arctan2(R[2, 1], R[2, 2])
    return np.degrees([yaw, pitch, roll])


def planar_motion(a, b):
    """Planar rigid motion of the points ``a`` → ``b`` ((k, ≥2) m): (translation of the centroid
    (2,) m, rotation about z in rad; nan with fewer than two points)."""
    a, b = np.asarray(a, float)[:, :2], np.asarray(b, float)[:, :2]
    if len(a) == 0:
        return np.full(2, np.nan), np.nan
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    if len(a) < 2:
        return cb - ca, np.nan
    p, q = a - ca, b - cb
    cross = np.sum(p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0])
    return cb - ca, float(np.arctan2(cross, np.sum(p * q)))


def torque_z(r, f, about):
    """z component of Σ (r − about) × f (N·m)."""
    d = r[:, :2] - about[:2]
    return float(np.sum(d[:, 0] * f[:, 1] - d[:, 1] * f[:, 0]))


# ------------------------------------------------------------------ one step, measured
def measure_step(robot, l1_mm, l2_mm):
    """One gait step from rest at (l1, l2) mm: the step's motion and the per-phase, per-foot record."""
    robot.reset()
    start = robot.body.positions.copy()
    s0 = robot.state()
    result = robot.step(l1_mm * MM, l2_mm * MM, record=True)
    s1 = result.state
    info = result.info
    rest = robot.mesh.vertices
    feet = {"front": robot.front.vertices, "rear": robot.rear.vertices}    # the soles: each foot's bottom 2 mm
    floor = isinstance(robot, FloorInchworm)
    if floor:
        surface = robot.contact.surface
        dhat = robot.contact.activation_distance
        columns = {name: int(np.searchsorted(surface.region_labels, label)) for name, label in FEET.items()}
        soles = {name: surface.vertices[surface.vertex_regions[:, col]] for name, col in columns.items()}
        weight = float(robot.body.masses.sum() * 9.81)
    phases = []
    before, theta_before = start, s0[2]
    for phase, x in info["frames"].items():
        theta = _theta(robot, x)
        record = info["phases"].get(phase, {})
        row = {"phase": phase, "d_theta_deg": float(np.degrees(_wrap(theta - theta_before))),
               "newton_iterations": int(record.get("iterations", 0)),
               "lagged_iterations": int(record.get("lagged_iterations", 0)),
               "lag_failed": bool(record.get("lag_failed", False))}
        for name, verts in feet.items():
            yaw0 = attitude_deg(rest[verts], before[verts])[0]
            yaw, pitch, roll = attitude_deg(rest[verts], x[verts])
            moved = x[verts, :2].mean(axis=0) - before[verts, :2].mean(axis=0)
            row[name] = {"yaw_deg": float(yaw), "pitch_deg": float(pitch), "roll_deg": float(roll),
                         "d_yaw_deg": float(_wrap_deg(yaw - yaw0)), "moved_mm": float(np.linalg.norm(moved) / MM)}
        if floor:
            contact, friction = info.get("forces", {}).get(phase, (None, None))
            if contact is None:         # no solve in this phase (the fixed box's fix_front)
                contact = robot.contact.contact_forces(x)
                friction = np.zeros_like(contact)
            total = contact + friction
            residual = total.sum(axis=0) + [0.0, 0.0, -weight]   # + the box's reaction = 0
            held = _held_foot(robot, phase)
            for name, sole in soles.items():
                standing = sole[(before[sole, 2] < dhat) & (x[sole, 2] < dhat)]
                touching = sole[x[sole, 2] < dhat]
                shift, rotation = planar_motion(before[standing], x[standing])
                slip = np.linalg.norm(x[standing, :2] - before[standing, :2], axis=1)
                centre = x[touching].mean(axis=0) if len(touching) else x[sole].mean(axis=0)
                row[name].update({
                    "standing_vertices": int(len(standing)), "touching_vertices": int(len(touching)),
                    "max_slip_mm": float(slip.max() / MM) if len(slip) else float("nan"),
                    "patch_shift_mm": float(np.linalg.norm(shift) / MM),
                    "patch_rotation_deg": float(np.degrees(rotation)),
                    "normal_N": float(contact[sole, 2].sum()),
                    "friction_N": float(np.linalg.norm(friction[sole, :2].sum(axis=0))),
                    "friction_torque_Nmm": torque_z(x[sole], friction[sole], centre) / MM})
                if held == name:         # the box's reaction: minus the sum of every other external force
                    row[name]["box_force_N"] = [float(v) for v in -residual]
                    row[name]["box_torque_Nmm"] = -torque_z(x, total, centre) / MM
            row["unbalanced_N"] = None if held else float(np.linalg.norm(residual))
            row["grid_normal_N"] = float(contact[:, 2].sum() - sum(row[n]["normal_N"] for n in soles))
        phases.append(row)
        before, theta_before = x, theta
    pull = next(p for p in phases if p["phase"] == "pull")
    first, second = ("fix_front", "pull"), ("switch", "release")
    return {"l1_mm": l1_mm, "l2_mm": l2_mm, "stride_mm": float((s1[0] - s0[0]) / MM),
            "drift_mm": float((s1[1] - s0[1]) / MM), "turn_deg": float(np.degrees(_wrap(s1[2] - s0[2]))),
            # the turn's budget: the body ends in its rest shape, so its heading is the rear foot's
            # yaw = the front foot's yaw change while it grips + the bend + the rear foot's yaw
            # change while it grips
            "front_yaw_while_gripping_deg": float(sum(p["front"]["d_yaw_deg"] for p in phases if p["phase"] in first)),
            "bend_at_pull_deg": float(_wrap_deg(pull["rear"]["yaw_deg"] - pull["front"]["yaw_deg"])),
            "rear_yaw_while_gripping_deg": float(sum(p["rear"]["d_yaw_deg"] for p in phases if p["phase"] in second)),
            "lowest_point_mm": float(min(x[:, 2].min() for x in info["frames"].values()) / MM),
            "rest_shape_error_mm": float(info["rest_shape_error"] / MM),
            "weight_N": float(robot.body.masses.sum() * 9.81), "step_s": float(info["time"]), "phases": phases}


def _held_foot(robot, phase):
    """Which foot a fixed box (or the pins of :class:`HingedGripInchworm`) holds at the end of
    ``phase`` (None with the friction legs)."""
    if robot.floor_params.contact_mode != "fixed-box" and not getattr(robot, "hinged", False):
        return None
    return "front" if phase in ("fix_front", "pull") else "rear"


def _theta(robot, x):
    """The heading θ (rad) the robot's state would read at positions x (``Inchworm.state``)."""
    w = robot._weights
    f, r = robot.front.vertices, robot.rear.vertices
    axis = w[f] @ x[f] / w[f].sum() - w[r] @ x[r] / w[r].sum()
    rest_axis = robot._front_rest - robot._rear_rest
    return float(np.arctan2(axis[1], axis[0]) - np.arctan2(rest_axis[1], rest_axis[0]))


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _wrap_deg(a):
    return (a + 180.0) % 360.0 - 180.0


# ------------------------------------------------------------------ tables
def print_summary(rows):
    print("\nturn = front foot's yaw while it grips (fix_front, pull) + bend (rear − front yaw at the pull's end)"
          " + rear foot's yaw while it grips (switch, release); dθ: the body's heading change per phase; "
          "rest: the body's distance from its rest shape after the step (largest vertex, rigid motion removed)")
    print(f"{'model':30s} {'l1':>4s} {'l2':>4s} {'stride':>7s} {'drift':>7s} {'turn':>7s} {'front':>7s} {'bend':>7s} "
          f"{'rear':>7s} {'dθ pull':>8s} {'dθ sw':>7s} {'dθ rel':>7s} {'low z':>6s} {'rest':>6s} {'step':>6s}")
    print(f"{'':30s} {'mm':>4s} {'mm':>4s} {'mm':>7s} {'mm':>7s} {'deg':>7s} {'deg':>7s} {'deg':>7s} {'deg':>7s} "
          f"{'deg':>8s} {'deg':>7s} {'deg':>7s} {'mm':>6s} {'mm':>6s} {'s':>6s}")
    for r in rows:
        d = {p["phase"]: p["d_theta_deg"] for p in r["phases"]}
        print(f"{r['model'][:30]:30s} {r['l1_mm']:4.0f} {r['l2_mm']:4.0f} {r['stride_mm']:7.2f} {r['drift_mm']:7.2f} "
              f"{r['turn_deg']:7.2f} {r['front_yaw_while_gripping_deg']:7.2f} {r['bend_at_pull_deg']:7.2f} "
              f"{r['rear_yaw_while_gripping_deg']:7.2f} {d.get('pull', 0):8.2f} {d.get('switch', 0):7.2f} "
              f"{d.get('release', 0):7.2f} {r['lowest_point_mm']:6.2f} {r['rest_shape_error_mm']:6.2f} {r['step_s']:6.1f}")


def print_phases(rows):
    print(f"\nper phase and foot (yaw, pitch: attitude at the phase's end; d_yaw: over the phase; slip: largest "
          f"planar move of a standing contact vertex; rot: the standing patch's rotation; N, F: normal and "
          f"friction force; τ: friction torque about z; box: the fixed box's reaction)")
    print(f"{'model':24s} {'l1,l2':>6s} {'phase':9s} {'foot':5s} {'yaw':>7s} {'pitch':>6s} {'roll':>6s} "
          f"{'d_yaw':>7s} {'moved':>6s} {'n':>3s} {'slip':>7s} {'rot':>7s} {'N':>6s} {'F':>6s} {'τ':>7s} {'box F,τ':>14s}")
    for r in rows:
        for p in r["phases"]:
            for foot in FEET:
                f = p[foot]
                line = (f"{r['model'][:24]:24s} {r['l1_mm']:3.0f},{r['l2_mm']:<2.0f} "
                        f"{p['phase'] + ('*' if p['lag_failed'] else ''):9s} {foot:5s} "
                        f"{f['yaw_deg']:7.2f} {f['pitch_deg']:6.2f} {f['roll_deg']:6.2f} {f['d_yaw_deg']:7.2f} "
                        f"{f['moved_mm']:6.2f}")
                if "normal_N" in f:
                    box = f"{np.linalg.norm(f['box_force_N'][:2]):6.3f},{f['box_torque_Nmm']:7.2f}" \
                        if "box_force_N" in f else ""
                    line += (f" {f['standing_vertices']:3d} {f['max_slip_mm']:7.3f} {f['patch_rotation_deg']:7.2f} "
                             f"{f['normal_N']:6.3f} {f['friction_N']:6.3f} {f['friction_torque_Nmm']:7.2f} {box:>14s}")
                print(line)
    print("* a re-lagged solve of this phase was dropped (lag_failed): the phase kept the previous lag's equilibrium")


# ------------------------------------------------------------------ the picture
def walk(robot, l1_mm, l2_mm, steps):
    """Positions after each of ``steps`` steps from rest (the start first), the states, and the
    body's rest-shape error after each step (mm)."""
    robot.reset()
    frames, states, errors = [robot.body.positions.copy()], [robot.state()], []
    for _ in range(steps):
        result = robot.step(l1_mm * MM, l2_mm * MM)
        states.append(result.state)
        errors.append(float(result.info["rest_shape_error"] / MM))
        frames.append(robot.body.positions.copy())
    return np.array(frames), np.array(states), errors


def draw_gaits(walks, path, l1_mm, l2_mm):
    """One panel per model: the body's outline (convex hull from above) after each step, the
    front foot red, the rear foot blue, the mass centre's path black."""
    from matplotlib.patches import Polygon
    from scipy.spatial import ConvexHull

    from softsim.viz.surface import new_figure, save_figure

    fig = new_figure((4.2 * len(walks), 4.6), 110)
    axes = fig.subplots(1, len(walks))
    axes = np.atleast_1d(axes)
    for ax, (name, (mesh, frames, states)) in zip(axes, walks.items()):
        feet = {name_: region_vertices(mesh, label) for name_, label in FEET.items()}
        n = len(frames)
        for k, x in enumerate(frames):
            xy = x[:, :2] / MM
            shade = 0.25 + 0.6 * k / max(n - 1, 1)
            hull = ConvexHull(xy)
            ax.add_patch(Polygon(xy[hull.vertices], closed=True, fill=False, lw=0.8,
                                 edgecolor=(0.2, 0.2, 0.2, shade)))
            for foot, colour in (("front", (0.85, 0.1, 0.1)), ("rear", (0.1, 0.3, 0.85))):
                fxy = xy[feet[foot]]
                fh = ConvexHull(fxy)
                ax.add_patch(Polygon(fxy[fh.vertices], closed=True, lw=0.5, facecolor=colour + (0.15 + 0.5 * shade,),
                                     edgecolor=colour, label=f"{foot} foot" if k == n - 1 else None))
        c = states[:, :2] / MM
        ax.plot(c[:, 0], c[:, 1], "k.-", ms=3, lw=0.8, label="mass centre")
        turn = np.degrees(np.diff(np.unwrap(states[:, 2])))
        ax.set_title(f"{name}\nturn {turn.mean():.1f}°/step, stride {np.linalg.norm(np.diff(c, axis=0), axis=1).mean():.1f} mm",
                     fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.autoscale_view()
        ax.set_xlabel("x [mm]")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("y [mm]")
    axes[0].legend(loc="best", fontsize=7)
    fig.suptitle(f"{len(frames) - 1} gait steps of (l1, l2) = ({l1_mm:g}, {l2_mm:g}) mm from above "
                 f"(outline after each step, darker = later)", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
    return path


# ------------------------------------------------------------------ main
def main(argv=None):
    parser = add_mode_arguments(argparse.ArgumentParser(description=__doc__.split("\n")[0]),
                                quick_help="600 tets, (18, 27) mm, three models and mu_down 5: < 1 min",
                                smoke_help="600 tets, (18, 27) mm, the two floor models")
    parser.add_argument("--figure", metavar="PNG", help="draw both gaits from above over 10 steps of (18, 27) mm")
    parser.add_argument("--tets", type=int, help="mesh size (default: 2000 full, 600 quick/smoke)")
    args = parser.parse_args(argv)
    mode = mode_of(args)
    tets = args.tets or (2000 if mode == "full" else 600)
    where = machine()
    print(f"{where['machine']}, {where['date']}, load average {where['load_average']:.2f}")
    if mode == "full":
        configs = models(tets, mu_down=(0.5, 2.0, 5.0), mu_up=(0.01, 0.2), hinged=True, sliding=True)
        inputs = INPUTS_MM
        variant_inputs = ((18.0, 27.0),)
    elif mode == "quick":
        configs = models(tets, mu_down=(5.0,), hinged=True, sliding=True)
        inputs, variant_inputs = ((18.0, 27.0),), ((18.0, 27.0),)
    else:
        configs = {k: v for k, v in models(tets).items() if k != "no floor"}
        inputs, variant_inputs = ((18.0, 27.0),), ()
    mesh_sweep = (600, 3000, 4000, 6000) if mode == "full" else ()
    rows, robots = [], {}
    failures = []                    # steps the robot could not take (ActuationError), named
    t0 = time.perf_counter()
    for name, make in configs.items():
        robot = robots[name] = make()
        base = name in BASE_MODELS
        for l1, l2 in inputs if base else variant_inputs:
            try:
                r = measure_step(robot, l1, l2)
            except ActuationError as error:
                failures.append({"model": name, "tets": int(robot.mesh.n_tets), "l1_mm": l1, "l2_mm": l2,
                                 "error": str(error)})
                print(f"  {name}, ({l1:g}, {l2:g}) mm: FAILED: {error}", flush=True)
                continue
            r["model"] = name
            r["tets"] = int(robot.mesh.n_tets)
            rows.append(r)
            print(f"  {name}, ({l1:g}, {l2:g}) mm: turn {r['turn_deg']:.2f}°, stride {r['stride_mm']:.2f} mm "
                  f"({r['step_s']:.1f} s)", flush=True)
    failed_models = {f["model"] for f in failures}     # the main runs' (not the mesh sweep's)
    for size in mesh_sweep:          # is the turn a property of the model or of the mesh?
        for name in ("fixed boxes + floor", "friction legs + floor", FRICTIONLESS_SLIDE):
            robot = models(size, sliding=True)[name]()
            try:
                r = measure_step(robot, *FIGURE_INPUT_MM)
            except ActuationError as error:
                failures.append({"model": name, "tets": int(robot.mesh.n_tets), "l1_mm": FIGURE_INPUT_MM[0],
                                 "l2_mm": FIGURE_INPUT_MM[1], "error": str(error)})
                print(f"  {name} ({robot.mesh.n_tets} tets), {FIGURE_INPUT_MM} mm: FAILED: {error}", flush=True)
                continue
            r["model"], r["tets"] = f"{name} ({robot.mesh.n_tets} tets)", int(robot.mesh.n_tets)
            rows.append(r)
            print(f"  {r['model']}, {FIGURE_INPUT_MM} mm: turn {r['turn_deg']:.2f}°, stride {r['stride_mm']:.2f} mm "
                  f"({r['step_s']:.1f} s)", flush=True)
    print_summary(rows)
    print_phases(rows)
    figure, walked = None, []
    if args.figure:
        walks = {}
        for name in ("fixed boxes + floor", "friction legs + floor", FRICTIONLESS_SLIDE, HINGED):
            if name not in configs or name in failed_models:
                continue
            robot = robots.get(name) or configs[name]()
            try:
                frames, states, rest_errors = walk(robot, *FIGURE_INPUT_MM, FIGURE_STEPS)
            except ActuationError as error:
                failures.append({"model": name, "tets": int(robot.mesh.n_tets), "walk_steps": FIGURE_STEPS,
                                 "l1_mm": FIGURE_INPUT_MM[0], "l2_mm": FIGURE_INPUT_MM[1], "error": str(error)})
                print(f"  {name}, {FIGURE_STEPS} steps: FAILED: {error}", flush=True)
                continue
            walks[name] = (robot.mesh, frames, states)
            turns = np.degrees(np.diff(np.unwrap(states[:, 2])))
            strides = np.linalg.norm(np.diff(states[:, :2], axis=0), axis=1) / MM
            walked.append({"model": name, "l1_mm": FIGURE_INPUT_MM[0], "l2_mm": FIGURE_INPUT_MM[1],
                           "turn_per_step_deg": turns.tolist(), "distance_per_step_mm": strides.tolist(),
                           "rest_shape_error_mm": rest_errors})
            print(f"  {name}, {FIGURE_STEPS} steps: turn per step {np.array2string(turns, precision=1)} deg, "
                  f"rest-shape error {np.array2string(np.array(rest_errors), precision=1)} mm", flush=True)
        figure = str(draw_gaits(walks, args.figure, *FIGURE_INPUT_MM))
        print(f"figure: {figure}")
    wall = time.perf_counter() - t0
    print(f"wall time {wall:.0f} s")
    write_json(args.json, "analysis_turns", mode, rows, tets=int(next(iter(robots.values())).mesh.n_tets),
               figure=figure, walks=walked, failures=failures, wall_s=wall, **where)


if __name__ == "__main__":
    main()
