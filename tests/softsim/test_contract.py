"""The contract between the terms of the potential and the solvers, checked for every registered
scene component, every integrator term, and a scene mixing them all.

For each entry of :data:`REGISTRY`:

1. **Gradient** — the central finite difference of the *reported* energy (what
   ``Scene.potential_energy`` / the integrator report, and each part's own ``energy``) equals the
   force the solver uses, i.e. the gradient Newton evaluates (its residual without constraints):
   ‖g_FD − g‖ ≤ 1e-6 ‖g‖. For a constraint: FD of c(x) equals its Jacobian.
2. **Hessian** — the central finite difference of the solver's gradient equals the matrix Newton
   assembles (exact Hessian, fixed sparsity pattern, multiplier × ∂²c for constraints, the
   diagonal and damping matrices of the integrator): max |H_FD − H| ≤ 1e-6 max |H| on a
   4 × 1 × 1-cell bar (24 tets, 60 dofs).
3. **Sum** — the energies of the parts (elastic + every ``Scene.energy_terms()`` + the
   integrator's terms) add up to the objective Newton minimises, to 1e-12 relative.
4. **Load fraction** — loads (gravity, point loads, cable tension) give s × the full energy and
   force at fraction s (they start from zero); prescribed quantities (cable shortening, fixed-region
   targets) ramp linearly from the committed to the requested value.

5. **Term protocol** (every :class:`softsim.terms.Term` in effect: elasticity, gravity, point
   loads, force-controlled cables, inertia, Rayleigh damping) — the FD Jacobian of each term's own
   gradient lies inside its ``pattern()`` and equals the matrix assembled from its ``hessian``
   alone; the terms' energies sum to ``Problem.energy``; ``max_step`` is 1 and ``is_valid`` holds
   at a regular state (the elastic term refuses an inverted element only for models that cannot
   represent it); ``begin_solve`` / ``end_solve`` run once per solve, converged or failed; a term
   with a dynamic pattern gets its stiffness pattern rebuilt between solves.
6. **Operator** — every term that offers its Hessian as an operator (``hessian_operator``: the
   matrix-free form a Krylov solve applies) gives ``operator @ v`` equal to the matrix assembled
   from its ``hessian`` alone times v (1e-11 relative, over every dof); every term class that
   overrides ``hessian_operator`` is checked so in at least one entry.

A new component class, ``Term`` subclass (found through ``Term.__subclasses__()``) or material
model must be added to the registry: the coverage tests fail otherwise. The checks use the terms'
own methods and the solver's :class:`~softsim.solver.problem.Problem` (adapters at the top).
"""
import importlib
import pkgutil
import warnings
from dataclasses import dataclass, field

import numpy as np
import pytest

import softsim
from softsim.actuators import Cable, CavitySurface, PressureCavity
from softsim.body import SoftBody
from softsim.constraints import (Component, Constraint, Dirichlet, FixedBox, PotentialForce, RestShapeSprings,
                                 SymmetryPlane)
from softsim.forces import Gravity, PointLoad
from softsim.material import MODELS, Material
from softsim.mesh import beam_mesh
from softsim.scene import Scene
from softsim.errors import InvertedElementError, SolverDivergedError
from softsim.solver import ImplicitEuler
from softsim.terms import Term

GRADIENT_RTOL = 1e-6   # ‖g_FD − g‖ / ‖g‖
HESSIAN_RTOL = 1e-6    # max |H_FD − H| / max |H|
SUM_RTOL = 1e-12
LENGTH = 0.1           # m, the bar


# ---------------------------------------------------------------------------- solver adapters
def solver_objective(newton, x):
    """Energy (J) and gradient (N, all dofs) exactly as Newton's problem evaluates them."""
    problem = newton.problem
    problem.setup()
    energy, g, _, _, _ = problem.evaluate(np.asarray(x, float) - newton.body.rest_positions)
    return energy, g


def solver_terms(newton):
    """The terms (elasticity first) and constraints of Newton's problem in effect now."""
    terms, constraints, _ = newton.problem.setup()
    return terms, constraints


def solver_matrix(newton, x, multipliers=None, terms=None):
    """The full symmetric matrix (all dofs) Newton's problem assembles at x, with the constraints'
    Hessians weighted by ``multipliers`` (default: the constraints' current multipliers);
    ``terms``: only those terms' Hessians (no constraint)."""
    problem = newton.problem
    _, constraints, _ = problem.setup()
    newton.body.positions = x
    x = newton.body.positions
    T = np.array([c.multiplier for c in constraints] if multipliers is None else multipliers, float)
    data = problem.assemble(x, T, np.ones(len(constraints), bool), terms=terms)
    return problem.full_matrix(data).toarray()


def parts_energies(newton, x):
    """Energy of each term the solver sums: elastic, every scene energy term, integrator terms."""
    terms, _ = solver_terms(newton)
    return [t.energy(x) for t in terms]


def dense_gradient(term, x):
    dofs, v = term.gradient(x)
    g = np.zeros(x.size)
    np.add.at(g, dofs, v)
    return g


def fd_gradient(f, x, h):
    g = np.zeros(x.size)
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = h
        g[i] = (f(x + e.reshape(x.shape)) - f(x - e.reshape(x.shape))) / (2 * h)
    return g


def fd_jacobian(grad, x, h):
    H = np.zeros((x.size, x.size))
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = h
        H[:, i] = (grad(x + e.reshape(x.shape)) - grad(x - e.reshape(x.shape))) / (2 * h)
    return H


def assert_close_vector(approx, exact, rtol, what):
    err = np.linalg.norm(approx - exact) / max(np.linalg.norm(exact), 1e-300)
    assert err <= rtol, f"{what}: relative error {err:.2e} > {rtol:g}"


def assert_close_matrix(approx, exact, rtol, what):
    err = np.abs(approx - exact).max() / max(np.abs(exact).max(), 1e-300)
    assert err <= rtol, f"{what}: relative error {err:.2e} > {rtol:g}"


# ---------------------------------------------------------------------------- registry
@dataclass
class Setup:
    scene: Scene
    newton: object
    x: np.ndarray                     # where the derivatives are checked, (n, 3) m
    integrator: object = None
    reported: object = None           # () -> the energy the code reports at the current positions
    extra_terms: list = field(default_factory=list)


def _bar(model="stable_neo_hookean", **scene_kw):
    mesh = beam_mesh(LENGTH, 0.02, 0.02, 4, 1)
    return Scene(SoftBody(mesh, Material(1e5, 0.4, 1070.0, model=model)), **scene_kw)


def _cable_points():
    return np.column_stack([np.linspace(0.09, 0.01, 4), np.full(4, 0.004), np.full(4, -0.004)])


def _perturbed(scene, seed=0, amplitude=2e-3):
    rng = np.random.default_rng(seed)
    x = scene.body.rest_positions + amplitude * rng.standard_normal(scene.body.rest_positions.shape)
    x[:, 0] *= 0.97          # some compression along the bar too
    return x


def scene_elastic_snh():
    return _bar("stable_neo_hookean")


def scene_elastic_corotational():
    return _bar("corotational")


def scene_gravity():
    return _bar(gravity=(0.0, -9.81, -3.0))


def scene_point_load():
    scene = _bar()
    scene.add(PointLoad([3, 7, 8], [[0.0, 0.0, -0.4], [0.1, 0.2, 0.0], [0.0, -0.3, 0.2]]))
    return scene


def scene_cable_force():
    scene = _bar()
    scene.add(Cable(_cable_points(), name="c")).set_tension(1.5)
    return scene


def scene_cable_constraint():
    scene = _bar()
    cable = scene.add(Cable(_cable_points(), name="c"))
    cable.set_shortening(0.004)
    cable._constraint.multiplier = 0.8   # N: weights ∂²c in the assembled matrix
    return scene


def scene_fixed_box():
    scene = _bar()
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    return scene


def scene_partial_fixed():
    """A roller (z fixed) at the clamped end and a symmetry plane y = 0 (only y fixed)."""
    scene = _bar(gravity=(0.0, -2.0, -9.81))
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1), axes="z"))
    scene.add(SymmetryPlane("y", 0.0, tolerance=0.011))   # the bar's y = ±0.01 faces: rollers in y
    return scene


def scene_rest_shape_springs():
    scene = _bar(gravity=(0.0, 0.0, -9.81))
    springs = scene.add(RestShapeSprings(box=((-1e-9, -1, -1), (0.03, 1, 1)), stiffness=200.0))
    springs.set_targets(springs.targets + [0.001, -0.002, 0.0005])
    return scene


def scene_clamped_under_gravity():
    scene = _bar(gravity=(0.0, 0.0, -9.81))
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    return scene


def scene_mixed():
    scene = _bar(gravity=(0.0, -9.81, 0.0))
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    scene.add(PointLoad([5], (0.0, 0.0, -0.2)))
    scene.add(Cable(_cable_points(), name="force")).set_tension(1.0)
    held = scene.add(Cable(_cable_points() * [1.0, -1.0, -1.0], name="held"))
    held.set_shortening(0.002)
    held._constraint.multiplier = 0.5
    return scene


# --- pneumatic actuation (issue 13): a block with a sealed cubic void under pressure / volume control
def _hollow_block():
    """A 45 × 30 × 30 mm block of 3 × 3 × 3 cells whose centre cell is a sealed void."""
    from softsim.mesh import TetMesh, box_mesh
    cube = box_mesh((0.0, -0.015, -0.015), (0.045, 0.015, 0.015), (3, 3, 3))
    centre = cube.vertices[cube.tets].mean(axis=1)
    keep = np.any(np.abs(centre - [0.0225, 0.0, 0.0]) > [0.0075, 0.005, 0.005], axis=1)
    mesh = TetMesh.from_arrays(cube.vertices, cube.tets[keep])
    scene = Scene(SoftBody(mesh, Material(1e5, 0.4, 1070.0)))
    surface = CavitySurface.from_box(mesh, (0.0149, -0.0051, -0.0051), (0.0301, 0.0051, 0.0051), name="void")
    return scene, scene.add(PressureCavity(surface))


def scene_cavity_pressure():
    scene, cavity = _hollow_block()
    cavity.set_pressure(4e3)
    return scene


def scene_cavity_volume():
    scene, cavity = _hollow_block()
    cavity.set_volume_growth(1e-7)
    cavity._constraint.multiplier = 3e3   # Pa: weights ∂²c in the assembled matrix
    return scene


def scene_cable_and_cavity():
    scene, cavity = _hollow_block()
    cavity.set_pressure(2e3)
    points = np.column_stack([np.linspace(0.04, 0.005, 4), np.full(4, 0.01), np.full(4, -0.01)])
    scene.add(Cable(points, name="c")).set_shortening(0.001)
    scene.components[-1]._constraint.multiplier = 0.4
    return scene


def static_setup(scene):
    """The static solver's Newton on the scene, derivatives checked at a perturbed state."""
    return Setup(scene, scene.static_solver.newton, _perturbed(scene), reported=scene.potential_energy)


def dynamic_setup(scene, rayleigh_mass=2.0, rayleigh_stiffness=0.02):
    """Implicit Euler's Newton (inertia, Rayleigh mass and stiffness damping) after one step
    from a moving state, so x_n, x̃ and Kₙ of the next step's terms are set."""
    integrator = ImplicitEuler(scene, 2e-3, rayleigh_mass=rayleigh_mass, rayleigh_stiffness=rayleigh_stiffness,
                               newton_iterations=4, tolerance=1e-10)
    integrator.set_velocities(np.tile([0.0, 0.05, -0.1], (scene.body.n_vertices, 1)))
    integrator.step()
    return Setup(scene, integrator.newton, _perturbed(scene, seed=1, amplitude=1e-3), integrator,
                 reported=integrator._incremental_potential, extra_terms=list(integrator.newton.extra_terms))


@dataclass(frozen=True)
class Entry:
    name: str
    scene: object          # () -> Scene, before any solve
    setup: object          # Scene -> Setup
    covers: tuple          # class names (components, integrator terms) or "model:<name>"
    constrained: bool = False   # has Lagrange-multiplier constraints (checked below)


REGISTRY = [
    Entry("elastic_stable_neo_hookean", scene_elastic_snh, static_setup, ("model:stable_neo_hookean", "ElasticTerm")),
    Entry("elastic_corotational", scene_elastic_corotational, static_setup, ("model:corotational",)),
    Entry("gravity", scene_gravity, static_setup, ("Gravity",)),
    Entry("point_load", scene_point_load, static_setup, ("PointLoad",)),
    Entry("cable_force", scene_cable_force, static_setup, ("Cable", "CableForceTerm", "ScalarActuator", "ActuatorForceTerm")),
    Entry("cable_constraint", scene_cable_constraint, static_setup, ("Cable", "_LengthConstraint", "ActuatorConstraint"), True),
    Entry("fixed_box", scene_fixed_box, static_setup, ("FixedRegion",)),
    Entry("fixed_partial", scene_partial_fixed, static_setup, ()),
    Entry("rest_shape_springs", scene_rest_shape_springs, static_setup, ("RestShapeSprings",)),
    Entry("elastic_linear_elastic", lambda: _bar("linear_elastic"), static_setup, ("model:linear_elastic",)),
    Entry("inertia_rayleigh", scene_clamped_under_gravity, dynamic_setup, ("InertiaTerm", "RayleighDampingTerm")),
    Entry("mixed_static", scene_mixed, static_setup, (), True),
    # pneumatic actuation (issue 13)
    Entry("cavity_pressure", scene_cavity_pressure, static_setup, ("PressureCavity", "CavityPressureTerm")),
    Entry("cavity_volume", scene_cavity_volume, static_setup, ("PressureCavity", "_VolumeConstraint"), True),
    Entry("cable_and_cavity_dynamic", scene_cable_and_cavity, lambda s: dynamic_setup(s, 1.0, 0.01), (), True),
    Entry("mixed_dynamic", scene_mixed, lambda s: dynamic_setup(s, 1.0, 0.01), (), True),
]

# ---- quadratic (10-node) tetrahedra (issue 11, the element): both models, gravity on the
# consistent body-force weights, inertia with HRZ masses and Rayleigh damping on 30×30 blocks


def _bar_p2(model="stable_neo_hookean", **scene_kw):
    from softsim.mesh import to_quadratic
    mesh = to_quadratic(beam_mesh(LENGTH, 0.02, 0.02, 4, 1))       # 24 tets, 95 nodes
    return Scene(SoftBody(mesh, Material(1e5, 0.4, 1070.0, model=model)), **scene_kw)


def scene_clamped_under_gravity_p2():
    scene = _bar_p2(gravity=(0.0, -3.0, -9.81))
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    return scene


def static_setup_p2_mild(scene):
    """As :func:`static_setup`, at a milder perturbation (0.5 mm): F varies inside a quadratic
    element, and 2 mm of noise inverts some at a quadrature point (the corotational model refuses)."""
    return Setup(scene, scene.static_solver.newton, _perturbed(scene, amplitude=5e-4), reported=scene.potential_energy)


REGISTRY += [
    Entry("elastic_snh_p2", _bar_p2, static_setup, ()),
    Entry("elastic_corotational_p2", lambda: _bar_p2("corotational"), static_setup_p2_mild, ()),
    Entry("inertia_rayleigh_p2", scene_clamped_under_gravity_p2, dynamic_setup, ()),
]

# ---- contact and friction (issue 12): the IPC barrier against a floor, a box and itself, lagged friction
from softsim.contact import Contact, Friction, MeshObstacle, Plane  # noqa: E402

CONTACT_DHAT = 2e-3   # m: every bottom vertex of the bar lies within d̂ of the obstacle at the checked state


def _contact_x(scene, seed=5):
    rng = np.random.default_rng(seed)
    return scene.body.rest_positions + 2e-4 * rng.standard_normal(scene.body.rest_positions.shape)


def _contact_scene(obstacle, friction=False):
    scene = _bar(gravity=(0.0, 0.0, -9.81))
    z0 = _contact_x(scene)[:, 2].min() - 0.3 * CONTACT_DHAT
    ob = Plane((0.0, 0.0, z0)) if obstacle == "floor" else MeshObstacle.box((0.01, -0.02, z0 - 0.01),
                                                                            (0.08, 0.02, z0), name="box")
    contact = scene.add(Contact([ob], activation_distance=CONTACT_DHAT, stiffness=5.0))
    if friction:
        scene.add(Friction(contact, mu=0.3, pairs={(0, ob.name): 0.7}, slip_displacement=1e-4))
    return scene


def _self_contact_scene(friction=False):
    from softsim.mesh import TetMesh, box_mesh
    a, b = box_mesh((0, 0, 0), (0.02, 0.02, 0.01), (2, 2, 1)), box_mesh((0.002, 0.003, 0.0112), (0.018, 0.017, 0.02), (2, 2, 1))
    mesh = TetMesh.from_arrays(np.vstack([a.vertices, b.vertices]), np.vstack([a.tets, b.tets + a.n_vertices]),
                               np.r_[np.zeros(a.n_tets, int), np.ones(b.n_tets, int)])
    scene = Scene(SoftBody(mesh, Material(1e5, 0.4, 1070.0)))
    contact = scene.add(Contact(self_contact=True, activation_distance=CONTACT_DHAT, stiffness=5.0))
    if friction:
        scene.add(Friction(contact, mu=0.4, pairs={(1, "self"): 0.6}, slip_displacement=1e-4))
    return scene


def contact_setup(scene):
    """Derivatives at a state with pairs within d̂; friction lagged at a state shifted sideways
    (slips below and above ε)."""
    x = _contact_x(scene)
    rng = np.random.default_rng(9)
    for t in scene.energy_terms():
        if isinstance(t, Friction):
            shift = np.zeros_like(x)
            shift[:, :2] = 1.5e-4 * rng.standard_normal((len(x), 2))
            scene.body.positions = x - shift
            t.lag(scene.body.positions)
    scene.body.positions = x
    return Setup(scene, scene.static_solver.newton, x, reported=scene.potential_energy)


REGISTRY += [
    Entry("contact_floor", lambda: _contact_scene("floor"), contact_setup, ("Contact",)),
    Entry("contact_box", lambda: _contact_scene("box"), contact_setup, ("Contact",)),
    Entry("self_contact", _self_contact_scene, contact_setup, ("Contact",)),
    Entry("friction_floor", lambda: _contact_scene("floor", True), contact_setup, ("Friction",)),
    Entry("friction_box", lambda: _contact_scene("box", True), contact_setup, ("Friction",)),
    Entry("friction_self", lambda: _self_contact_scene(True), contact_setup, ("Friction",)),
]
# ---- prescribed motion of a region and a kinematic (moving) obstacle (issue 29)
from softsim.constraints import PrescribedMotion, RigidPath  # noqa: E402


def scene_prescribed_motion():
    scene = _bar(gravity=(0.0, 0.0, -9.81))
    path = RigidPath([0.0, 1.0], translations=[[0, 0, 0], [0.0, 0.002, 0.001]], rotations=[[0, 0, 0], [0.2, 0, 0]])
    scene.add(PrescribedMotion(path, box=((-1e-9, -1, -1), (1e-9, 1, 1)))).move_to(0.7)
    return scene


def _moving_box_scene():
    scene = _contact_scene("box", friction=True)
    contact = next(c for c in scene.components if isinstance(c, Contact))
    contact.move_obstacle("box", translation=(0.002, 0.001, 0.0))   # slides under the bar, out of reach of it
    return scene


REGISTRY += [
    Entry("prescribed_motion", scene_prescribed_motion, static_setup, ("PrescribedMotion",)),
    Entry("friction_moving_box", _moving_box_scene, contact_setup, ()),
]


# ---- several bodies in one scene (issue 29): a linear and a quadratic bar side by side, each with its
# own components (adapters into the set's dofs), elasticity and damping stacked per body, contact between them
from softsim.multibody import BodySet  # noqa: E402


def _two_bars(**scene_kw):
    from softsim.mesh import to_quadratic
    a = SoftBody(beam_mesh(LENGTH, 0.02, 0.02, 4, 1), Material(1e5, 0.4, 1070.0))
    quad = to_quadratic(beam_mesh(LENGTH, 0.02, 0.02, 4, 1))
    quad.vertices[:, 1] += 0.05
    b = SoftBody(quad, Material(2e5, 0.45, 900.0))
    return Scene(BodySet([a, b], names=["linear", "quadratic"]), **scene_kw), a, b


def scene_two_bodies():
    scene, a, b = _two_bars(gravity=(0.0, -3.0, -9.81))
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)), body=a)
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1), name="clamp_b"), body=b)
    scene.add(PointLoad([5], (0.0, 0.0, -0.2)), body=b)
    scene.add(Cable(_cable_points() + [0.0, 0.05, 0.0], name="force"), body=b).set_tension(1.0)
    held = scene.add(Cable(_cable_points(), name="held"), body=a)
    held.set_shortening(0.002)
    held._constraint.multiplier = 0.5
    return scene


def _two_blocks_in_contact(friction=False):
    from softsim.mesh import box_mesh
    a = SoftBody(box_mesh((0, 0, 0), (0.02, 0.02, 0.01), (2, 2, 1)), Material(1e5, 0.4, 1070.0))
    b = SoftBody(box_mesh((0.002, 0.003, 0.0112), (0.018, 0.017, 0.02), (2, 2, 1)), Material(5e4, 0.45, 1070.0))
    scene = Scene([a, b], gravity=(0.0, 0.0, -9.81))
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)), body=a)
    scene.add(FixedBox((-1, -1, 0.02 - 1e-9), (1, 1, 1), name="top"), body=b)   # b's top held: one equilibrium
    contact = scene.add(Contact(activation_distance=CONTACT_DHAT, stiffness=5.0))
    if friction:
        scene.add(Friction(contact, mu=0.4, pairs={("*", "self"): 0.6}, slip_displacement=1e-4))
    return scene


REGISTRY += [
    Entry("two_bodies_static", scene_two_bodies, static_setup_p2_mild,
          ("BodySetTerm", "OnBodyTerm", "OnBodyForce", "OnBodyConstraint", "OnBodyDirichlet"), True),
    Entry("two_bodies_dynamic", scene_two_bodies, lambda s: dynamic_setup(s, 1.0, 0.01), (), True),
    Entry("two_bodies_contact", _two_blocks_in_contact, contact_setup, ()),
    Entry("two_bodies_friction", lambda: _two_blocks_in_contact(True), contact_setup, ()),
]


IDS = [e.name for e in REGISTRY]


_SETUPS = {}


def _setup_of(entry):
    if entry.name not in _SETUPS:
        _SETUPS[entry.name] = entry.setup(entry.scene())
    return _SETUPS[entry.name]


@pytest.fixture(params=REGISTRY, ids=IDS)
def setup(request):
    return _setup_of(request.param)


# ---------------------------------------------------------------------------- coverage
def _softsim_classes(base):
    """Every subclass of ``base`` defined in softsim (all its modules imported but the
    experiment pipeline, the commands and the viewers)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for info in pkgutil.walk_packages(softsim.__path__, "softsim."):
            if info.name.startswith(("softsim.apps.experiment", "softsim.apps.commands",
                                     "softsim.commands", "softsim.viz")):
                continue
            try:
                importlib.import_module(info.name)
            except ImportError:
                continue
    found, todo = set(), [base]
    while todo:
        cls = todo.pop()
        for sub in cls.__subclasses__():
            todo.append(sub)
            if sub.__module__.startswith("softsim.") and sub not in (PotentialForce, Constraint, Dirichlet):
                found.add(sub.__name__)
    return found


def test_every_component_term_and_material_model_is_registered():
    covered = {c for e in REGISTRY for c in e.covers}
    missing = _softsim_classes(Component) - covered
    assert not missing, f"components without a contract entry: {sorted(missing)}"
    missing_models = {f"model:{m}" for m in MODELS} - covered
    assert not missing_models, f"material models without a contract entry: {sorted(missing_models)}"
    probe = dynamic_setup(_bar())
    terms = {type(t).__name__ for t in probe.newton.extra_terms}
    assert terms <= covered, f"integrator terms without a contract entry: {sorted(terms - covered)}"


def test_every_term_class_is_registered():
    """Every :class:`~softsim.terms.Term` subclass of the core (``Term.__subclasses__()``, walked
    recursively) has a contract entry: a new term that is not in the contract fails here."""
    covered = {c for e in REGISTRY for c in e.covers}
    found = _softsim_classes(Term)
    assert {"ElasticTerm", "InertiaTerm", "RayleighDampingTerm", "Gravity", "PointLoad", "CableForceTerm"} <= found
    missing = found - covered
    assert not missing, f"terms without a contract entry: {sorted(missing)}"


# ---------------------------------------------------------------------------- the checks
def test_reported_energy_gradient_is_the_force_the_solver_uses(setup):
    x, newton = setup.x, setup.newton
    energy, g = solver_objective(newton, x)
    h = 1e-7 * LENGTH

    def reported(y):
        newton.body.positions = y
        return setup.reported()

    assert reported(x) == pytest.approx(energy, rel=SUM_RTOL), "the reported energy is not the solver's objective"
    assert_close_vector(fd_gradient(reported, x, h), g, GRADIENT_RTOL, "FD of the reported energy vs solver gradient")
    terms, _ = solver_terms(newton)
    for t in terms:        # and every part on its own
        g_t = dense_gradient(t, x)
        if np.any(g_t):
            assert_close_vector(fd_gradient(t.energy, x, h), g_t, GRADIENT_RTOL, f"{type(t).__name__} gradient")


def test_assembled_matrix_is_the_derivative_of_the_solver_gradient(setup):
    x, newton = setup.x, setup.newton
    K = solver_matrix(newton, x)
    K_fd = fd_jacobian(lambda y: solver_objective(newton, y)[1], x, 1e-7 * LENGTH)
    _, constraints = solver_terms(newton)
    for c in constraints:     # multiplier × ∂²c: the derivative of the constraint force T ∇c
        K_fd += c.multiplier * fd_jacobian(lambda y: dense_gradient_of_jacobian(c, y), x, 1e-7 * LENGTH)
    assert_close_matrix(0.5 * (K_fd + K_fd.T), K, HESSIAN_RTOL, "FD Hessian vs assembled matrix")


def dense_gradient_of_jacobian(c, x):
    dofs, v = c.jacobian(x)
    g = np.zeros(x.size)
    np.add.at(g, dofs, v)
    return g


@pytest.mark.parametrize("entry", [e for e in REGISTRY if e.constrained], ids=[e.name for e in REGISTRY if e.constrained])
def test_constraint_jacobian_and_hessian_match_finite_differences(entry):
    setup = _setup_of(entry)
    x, newton = setup.x, setup.newton
    _, constraints = solver_terms(newton)
    assert constraints, "entry marked constrained has no constraint in effect"
    h = 1e-7 * LENGTH
    for c in constraints:
        J = dense_gradient_of_jacobian(c, x)
        assert_close_vector(fd_gradient(c.value, x, h), J, GRADIENT_RTOL, f"{c.name} Jacobian")
        K_with = solver_matrix(newton, x)
        K_without = solver_matrix(newton, x, multipliers=[0.0] * len(constraints))
        H_fd = fd_jacobian(lambda y: dense_gradient_of_jacobian(c, y), x, h)
        assert_close_matrix(K_with - K_without, c.multiplier * 0.5 * (H_fd + H_fd.T), HESSIAN_RTOL,
                            f"{c.name}: multiplier × ∂²c in the assembled matrix")


def test_part_energies_sum_to_the_solver_objective(setup):
    x, newton = setup.x, setup.newton
    energy, _ = solver_objective(newton, x)
    parts = parts_energies(newton, x)
    assert sum(parts) == pytest.approx(energy, rel=SUM_RTOL, abs=1e-15)
    scene = setup.scene
    scene.body.positions = x
    terms, _ = solver_terms(newton)
    assert sum(t.energy(x) for t in terms) == pytest.approx(newton.problem.energy(x), rel=SUM_RTOL, abs=1e-15)
    static_parts = scene.body.elastic_energy() + sum(t.energy(x) for t in scene.energy_terms())
    assert scene.potential_energy() == pytest.approx(static_parts, rel=SUM_RTOL, abs=1e-15)
    if setup.integrator is not None:
        integ = setup.integrator
        assert integ.potential_energy() == pytest.approx(static_parts, rel=SUM_RTOL, abs=1e-15)
        extra = sum(t.energy(x) for t in setup.extra_terms)
        assert integ._incremental_potential() == pytest.approx(static_parts + extra, rel=SUM_RTOL)


@pytest.mark.parametrize("entry", REGISTRY, ids=IDS)
def test_every_component_honours_the_load_fraction(entry):
    """On a scene before its first solve (loads start from zero, prescribed values from their
    committed ones)."""
    scene = entry.scene()
    x = _perturbed(scene)
    scene.body.positions = x
    for comp in scene.components:
        if (isinstance(comp, (Gravity, PointLoad)) or (isinstance(comp, Cable) and comp.mode == "force")
                or (isinstance(comp, PressureCavity) and comp.mode == "pressure")):
            part = comp.parts()[0]
            comp.set_load_fraction(1.0)
            e1, g1 = part.energy(x), dense_gradient(part, x)
            assert e1 != 0.0 and np.any(g1)
            for s in (1.0 / 128, 0.3):
                comp.set_load_fraction(s)
                assert part.energy(x) == pytest.approx(s * e1, rel=1e-13), type(comp).__name__
                assert_close_vector(dense_gradient(part, x), s * g1, 1e-13, type(comp).__name__)
        elif isinstance(comp, Cable):                       # displacement control: the target ramps
            full = comp.target_shortening
            c = comp.parts()[0]
            comp.set_load_fraction(1.0)
            v1 = c.value(x)
            for s in (1.0 / 128, 0.3):
                comp.set_load_fraction(s)
                assert comp.target_shortening == pytest.approx(s * full, rel=1e-14)
                assert c.value(x) == pytest.approx(v1 - (1 - s) * full, rel=1e-12)
        elif isinstance(comp, PressureCavity):              # volume control: the target growth ramps
            full = comp.target_volume_growth
            c = comp.parts()[0]
            comp.set_load_fraction(1.0)
            v1 = c.value(x)
            for s in (1.0 / 128, 0.3):
                comp.set_load_fraction(s)
                assert comp.target_volume_growth == pytest.approx(s * full, rel=1e-14)
                assert c.value(x) == pytest.approx(v1 - (1 - s) * full, rel=1e-12)
        elif isinstance(comp, Dirichlet):                     # fixed regions: the targets ramp
            here = comp.body.positions[comp.vertices]    # its body's (one of a body set, or the scene's)
            comp.set_targets(here + [0.0, 0.0, 0.01])
            for s in (1.0 / 128, 0.3):
                comp.set_load_fraction(s)
                assert np.allclose(comp.targets - here, [0.0, 0.0, 0.01 * s], rtol=0, atol=1e-15)
        elif isinstance(comp, RestShapeSprings):              # soft attachments: the targets ramp
            start, goal = comp.control_values("committed")["targets"], comp.control_values("requested")["targets"]
            for s in (1.0 / 128, 0.3):
                comp.set_load_fraction(s)
                assert np.allclose(comp.targets, start + s * (goal - start), rtol=0, atol=1e-15)
        elif isinstance(comp, (Contact, Friction)):   # no settings to ramp (issue 12)
            assert comp.control_values() is None
        else:
            raise AssertionError(f"no load-fraction rule for {type(comp).__name__}: add one here")
        comp.set_load_fraction(1.0)


@pytest.mark.parametrize("entry", [e for e in REGISTRY if e.setup is static_setup], ids=[e.name for e in REGISTRY
                                                                                         if e.setup is static_setup])
def test_the_static_solve_reports_the_energy_it_minimised(entry):
    """After a converged static solve (clamped so that it has a unique equilibrium), the energy
    in the result is the scene's potential energy at the solution (a force-controlled cable
    once went missing from one of the two)."""
    scene = entry.scene()
    if not any(isinstance(p, Dirichlet) for p in scene.parts()):
        scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    for c in scene.components:
        if isinstance(c, Cable) and c.mode == "displacement":
            c._constraint.multiplier = 0.0
    result = scene.solve_static()
    assert result.converged
    assert result.energy == pytest.approx(scene.potential_energy(), rel=1e-12, abs=1e-15)
    assert scene.potential_energy() != 0.0 or not scene.energy_terms()


# ---------------------------------------------------------------------------- the Term protocol
def _pattern_mask(pattern, n):
    inside = np.zeros((n, n), bool)
    inside[pattern.rows, pattern.cols] = inside[pattern.cols, pattern.rows] = True
    return inside


def test_each_term_hessian_is_the_fd_hessian_of_its_gradient_and_lies_in_its_pattern(setup):
    """Per term: the FD Jacobian of the term's own gradient has its non-zeros inside the term's
    ``pattern()`` (mirrored to the lower triangle) and equals the matrix the problem assembles
    from the term's ``hessian`` alone; a term without a pattern has a constant gradient."""
    x, newton = setup.x, setup.newton
    terms, _ = solver_terms(newton)
    h = 1e-7 * LENGTH
    for t in terms:
        name = type(t).__name__
        H_fd = fd_jacobian(lambda y: dense_gradient(t, y), x, h)
        H_fd = 0.5 * (H_fd + H_fd.T)
        pattern = t.pattern()
        if pattern is None:
            assert np.abs(H_fd).max() <= 1e-9 * max(np.abs(dense_gradient(t, x)).max(), 1e-300) / h, name
            continue
        outside = H_fd[~_pattern_mask(pattern, x.size)]
        assert np.abs(outside).max(initial=0.0) <= HESSIAN_RTOL * np.abs(H_fd).max(), f"{name}: non-zeros outside its pattern"
        K_t = solver_matrix(newton, x, terms=[t])
        if name == "RayleighDampingTerm" and not np.any(K_t):
            continue   # no stiffness damping in this entry
        assert_close_matrix(H_fd, K_t, HESSIAN_RTOL, f"{name}: FD Hessian vs its assembled Hessian")


OPERATOR_RTOL = 1e-11   # max |H v − K v| / max |K v|


def _term_operators(setup):
    """(term, operator, assembled matrix) of every term in effect that offers an operator at setup.x."""
    newton = setup.newton
    terms, _ = solver_terms(newton)
    found = []
    for t in terms:
        K_t = solver_matrix(newton, setup.x, terms=[t])     # leaves the body at setup.x
        op = t.hessian_operator(newton.body.positions)
        if op is not None:
            found.append((t, op, K_t))
    return found


def test_each_term_operator_equals_its_assembled_hessian(setup):
    """Per term offering ``hessian_operator``: (n_dofs, n_dofs), and ``operator @ v`` is the assembled
    Hessian of the term times v, for two vectors (the operator can be applied repeatedly)."""
    rng = np.random.default_rng(7)
    for t, op, K_t in _term_operators(setup):
        name = type(t).__name__
        assert op.shape == (setup.x.size, setup.x.size), name
        for _ in range(2):
            v = rng.standard_normal(setup.x.size)
            expected = K_t @ v
            err = np.abs(op @ v - expected).max() / max(np.abs(expected).max(), 1e-300)
            assert err <= OPERATOR_RTOL, f"{name}: operator vs assembled Hessian, relative error {err:.2e}"


def test_every_term_class_offering_an_operator_is_checked():
    _softsim_classes(Term)   # imports every module, so every Term subclass is known
    offering, todo = set(), [Term]
    while todo:
        cls = todo.pop()
        for sub in cls.__subclasses__():
            todo.append(sub)
            if sub.__module__.startswith("softsim.") and sub.hessian_operator is not Term.hessian_operator:
                offering.add(sub.__name__)
    checked = {type(t).__name__ for entry in REGISTRY for t, _, _ in _term_operators(_setup_of(entry))}
    assert {"ElasticTerm", "InertiaTerm", "RayleighDampingTerm"} <= offering
    assert offering <= checked, f"term classes offering an operator no entry checks: {sorted(offering - checked)}"


def test_max_step_and_validity_defaults(setup):
    """Every term admits the full step (no term restricts it yet: contact will) and is valid at a
    non-inverted state."""
    x, newton = setup.x, setup.newton
    terms, _ = solver_terms(newton)
    dx = np.random.default_rng(3).standard_normal(x.shape) * 1e-3
    for t in terms:
        if isinstance(t, (Contact, Friction)):   # CCD, Coulomb's kink limit the step (issue 12)
            assert 0.0 < t.max_step(x, dx) <= 1.0, type(t).__name__
        else:
            assert t.max_step(x, dx) == 1.0, type(t).__name__
        assert t.is_valid(x), type(t).__name__


@pytest.mark.parametrize("model, valid", [("corotational", False), ("stable_neo_hookean", True)])
def test_elastic_term_rejects_an_inverted_element_only_where_the_model_cannot_take_it(model, valid):
    scene = _bar(model)
    term = scene.elastic_term
    x = scene.body.rest_positions.copy()
    assert term.is_valid(x)
    tet = scene.body.mesh.tets[0]
    x[tet[0]] = 2 * x[tet[1:]].mean(axis=0) - x[tet[0]]   # mirror one vertex through the opposite face
    assert term.is_valid(x) is valid
    if not valid:
        with pytest.raises(InvertedElementError, match="inverted"):
            term.check_valid(x, "start: ")


@pytest.mark.parametrize("entry", REGISTRY, ids=IDS)
def test_begin_and_end_hooks_are_called_once_per_solve(entry):
    """One Newton solve calls every term's ``begin_solve`` and ``end_solve`` exactly once, also
    when the solve fails."""
    scene = entry.scene()
    if not any(isinstance(p, Dirichlet) for p in scene.parts()):
        scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    setup = entry.setup(scene)
    terms, _ = solver_terms(setup.newton)
    calls = {}
    for t in terms:
        for hook in ("begin_solve", "end_solve"):
            def counted(x, _f=getattr(t, hook), _k=(id(t), hook)):
                calls[_k] = calls.get(_k, 0) + 1
                return _f(x)
            setattr(t, hook, counted)
    for max_iterations in (30, 1):    # converged, then failed (one iteration is too few)
        calls.clear()
        setup.newton.max_iterations = max_iterations
        scene.body.positions = setup.x
        try:
            setup.newton.minimize()
        except (SolverDivergedError, InvertedElementError):
            assert max_iterations == 1
        for t in terms:
            for hook in ("begin_solve", "end_solve"):
                assert calls.get((id(t), hook)) == 1, f"{type(t).__name__}.{hook} called {calls.get((id(t), hook))} times"


class _MovingTether(PotentialForce):
    """½ k |x_v − p|² on one vertex v that may change between solves: a term with a *dynamic*
    pattern (as contact's close pairs will be)."""

    dynamic = True

    def __init__(self, vertex, point, k):
        self.vertex, self.point, self.k = vertex, np.asarray(point, float), float(k)

    def _dofs(self):
        return 3 * self.vertex + np.arange(3)

    def energy(self, x):
        d = x[self.vertex] - self.point
        return 0.5 * self.k * float(d @ d)

    def gradient(self, x):
        return self._dofs(), self.k * (x[self.vertex] - self.point)

    def pattern(self):
        from softsim.terms import DiagonalPattern
        return DiagonalPattern(self._dofs())

    def hessian(self, x, project=False):
        return np.full(3, self.k)


def test_a_dynamic_pattern_is_rebuilt_between_solves():
    scene = _bar()
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    tip = int(np.argmax(scene.body.rest_positions[:, 0]))
    tether = scene.add(_MovingTether(tip, scene.body.rest_positions[tip] + [0.0, 0.0, 0.002], 50.0))
    newton = scene.static_solver.newton
    assemblers = []
    for vertex in (tip, 7):
        tether.vertex = vertex
        tether.point = scene.body.rest_positions[vertex] + [0.0, 0.0, 0.002]
        assert scene.solve_static().converged
        assemblers.append(newton.problem.assembler)
        x = _perturbed(scene)
        K_fd = fd_jacobian(lambda y: solver_objective(newton, y)[1], x, 1e-7 * LENGTH)
        assert_close_matrix(0.5 * (K_fd + K_fd.T), solver_matrix(newton, x), HESSIAN_RTOL, f"vertex {vertex}")
    assert assemblers[0] is not assemblers[1]
    dynamic_keys = [k for k in newton.problem._assemblers if any(isinstance(i, tuple) for i in k)]
    assert len(dynamic_keys) == 1, "stale patterns of a dynamic term are kept"

