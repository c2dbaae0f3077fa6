"""Small scenes and a central-difference reference shared by the sensitivity and inverse tests."""
import numpy as np

from softsim import Cable, FixedBox, Material, PressureCavity, Scene, SoftBody, box_mesh
from softsim.actuators import CavitySurface
from softsim.contact import Contact, Friction, Plane
from softsim.embedding import EmbeddedPoints
from softsim.mesh import TetMesh

LENGTH, WIDTH = 0.04, 0.02        # m


def hollow_beam(contact=False, friction=False, divisions=(8, 4, 4), tolerance=1e-11):
    """A 40 × 20 × 20 mm beam (E = 100 kPa, two regions split at x = 20 mm) clamped at x = 0, with a
    sealed 20 × 10 × 10 mm cavity and a cable along its top; optionally resting its free end on a
    floor 0.3 mm below (gravity 20 g presses it there), with friction. Returns
    (scene, cable, cavity, tip points, contact or None)."""
    box = box_mesh(hi=(LENGTH, WIDTH, WIDTH), divisions=divisions)
    centroids = box.vertices[box.tets].mean(1)
    keep = ~np.all((centroids > [0.01, 0.005, 0.005]) & (centroids < [0.03, 0.015, 0.015]), axis=1)
    tets = box.tets[keep]
    used, inverse = np.unique(tets, return_inverse=True)
    regions = (box.vertices[used][inverse.reshape(tets.shape)].mean(1)[:, 0] > 0.02).astype(int)
    mesh = TetMesh.from_arrays(box.vertices[used], inverse.reshape(tets.shape), regions=regions)
    materials = {0: Material(1e5, 0.45, 1000.0), 1: Material(2e5, 0.40, 1000.0)}
    scene = Scene(SoftBody(mesh, materials), gravity=(0, 0, -9.81 * 20) if contact else None, tolerance=tolerance)
    scene.add(FixedBox((-1e-3, -1e-3, -1e-3), (1e-3, WIDTH + 1e-3, WIDTH + 1e-3), name="clamp"))
    cavity = scene.add(PressureCavity(CavitySurface.from_box(mesh, (0.0099, 0.0049, 0.0049), (0.0301, 0.0151, 0.0151)),
                                      name="cavity"))
    cable = scene.add(Cable([[0.039, 0.017, 0.01], [0.002, 0.017, 0.01]], name="cable"))
    tip = EmbeddedPoints(mesh, [[0.039, 0.01, 0.01], [0.039, 0.003, 0.017]], what="tip")
    floor = None
    if contact:
        floor = scene.add(Contact([Plane(point=(0, 0, -3e-4))], activation_distance=5e-4))
        if friction:
            scene.add(Friction(floor, mu=0.5))
    return scene, cable, cavity, tip, floor


def set_region_material(body, region, youngs_modulus=None, poisson_ratio=None, scene=None):
    """Change one region's E or ν in place (for finite differences of material derivatives), and
    drop what is cached on the old values."""
    from softsim.material import Material
    old = body.materials[region]
    new = Material(old.youngs_modulus if youngs_modulus is None else youngs_modulus,
                   old.poisson_ratio if poisson_ratio is None else poisson_ratio, old.density, old.model)
    body.materials[region] = new
    element = body.element
    mine = body.mesh.regions == region
    element.shear_moduli = np.where(mine, new.shear_modulus, element.shear_moduli)
    element.lame_lambdas = np.where(mine, new.lame_lambda, element.lame_lambdas)
    element.mu.from_numpy(element.shear_moduli.astype(element.dtype))
    element.lam.from_numpy(element.lame_lambdas.astype(element.dtype))
    # what the elastic quantities are cached on (main has no SoftBody.set_materials to do this)
    element.version = getattr(element, "version", 0) + 1
    element._rest_hess = None
    body._positions = body._positions.copy()
    if scene is not None:
        scene.elastic_term._evaluated = None


def output_values(scene, outputs):
    """The outputs (points, (actuator, kind)) at the scene's current state, flattened."""
    x = scene.body.positions
    vals = []
    for o in outputs:
        if isinstance(o, EmbeddedPoints):
            vals.append(o.positions(x).ravel())
        else:
            a, kind = o
            vals.append([a.force if kind == "force" else a.stroke])
    return np.concatenate([np.atleast_1d(v) for v in vals])


class Resolver:
    """Re-solves of one scene from one start state, for central differences.

    The equilibrium under test is reached from ``start`` (a solved state, its controls committed)
    by one solve to new settings; every finite-difference re-solve starts from ``start`` again,
    with the same settings but one input moved. A friction lag (taken at a solve's start) is then
    the same in every re-solve, as the sensitivity assumes.
    """

    def __init__(self, scene, actuators):
        self.scene, self.actuators = scene, list(actuators)
        self.start, self.control = scene.state(), scene.control("committed")
        self.values = None

    def solve(self, settings):
        """From ``start``: apply ``settings`` {actuator: ("force" | "stroke", value)}, solve."""
        scene = self.scene
        scene.set_state(self.start)
        scene.set_control(self.control)
        scene.commit()
        for a, (kind, value) in settings.items():
            (a.set_force if kind == "force" else a.set_stroke)(value)
        scene.solve_static(options={"load_stepping": False})

    def settle(self, settings):
        """Solve to ``settings`` and remember each actuator's force and stroke there."""
        self.solve(settings)
        self.values = {a: {"force": a.force, "stroke": a.stroke} for a in self.actuators}

    def at(self, modes, moved=None, value=None):
        """Re-solve with each actuator of ``modes`` {actuator: kind} held in that mode at its
        settled value (``moved``: that actuator at ``value`` instead)."""
        settings = {a: (kind, value if a is moved else self.values[a][kind]) for a, kind in modes.items()}
        self.solve(settings)


def central_difference(resolver, modes, outputs, moved=None, value=None, h=None, set_parameter=None):
    """(outputs(+h) − outputs(−h)) / 2h by re-solves from the resolver's start: an actuator input
    (``moved`` at ``value`` ± h, the other actuators in ``modes``) or a parameter
    (``set_parameter(value ± h)``); the settled equilibrium is restored afterwards."""
    res = []
    for v in (value + h, value - h):
        if set_parameter is not None:
            set_parameter(v)
            resolver.at(modes)
        else:
            resolver.at(modes, moved, v)
        res.append(output_values(resolver.scene, outputs))
    if set_parameter is not None:
        set_parameter(value)
    resolver.at(modes)
    return (res[0] - res[1]) / (2 * h)
