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

A new component class, integrator term or material model must be added to the registry: the
coverage test fails otherwise. The checks only use a term's energy/gradient, the solver's own
evaluation and assembly, so they carry over to a ``Term`` protocol by changing the adapters at the
top of this file.
"""
import importlib
import pkgutil
import warnings
from dataclasses import dataclass, field

import numpy as np
import pytest

import softsim
from softsim.actuators import Cable
from softsim.body import SoftBody
from softsim.constraints import Component, Constraint, Dirichlet, FixedBox, PotentialForce
from softsim.forces import Gravity, PointLoad
from softsim.material import MODELS, Material
from softsim.mesh import beam_mesh
from softsim.scene import Scene
from softsim.solver import ImplicitEuler

GRADIENT_RTOL = 1e-6   # ‖g_FD − g‖ / ‖g‖
HESSIAN_RTOL = 1e-6    # max |H_FD − H| / max |H|
SUM_RTOL = 1e-12
LENGTH = 0.1           # m, the bar


# ---------------------------------------------------------------------------- solver adapters
def solver_objective(newton, x):
    """Energy (J) and gradient (N, all dofs) exactly as Newton evaluates them."""
    terms, _, _ = newton._components()
    energy, g, _, _ = newton._energy_gradient(x, terms)
    return energy, g


def solver_matrix(newton, x, multipliers=None):
    """The full symmetric matrix (all dofs) Newton assembles at x, with the constraints' Hessians
    weighted by ``multipliers`` (default: the constraints' current multipliers)."""
    terms, constraints, _ = newton._components()
    assembler = newton._assembler_for(terms, constraints)
    newton.body.positions = x
    newton.body.compute_element_hessians()
    data = assembler.element_data()
    T = np.array([c.multiplier for c in constraints] if multipliers is None else multipliers, float)
    newton._add_blocks(assembler, data, x, terms, constraints, T, np.ones(len(constraints), bool))
    U = assembler.reduced(np.ones(newton.body.n_dofs, bool)).matrix(data).toarray()
    return U + U.T - np.diag(np.diag(U))


def parts_energies(newton, x):
    """Energy of each part the solver sums: elastic, every scene energy term, integrator terms."""
    body = newton.body
    body.positions = x
    terms, _, _ = newton._components()
    return [body.elastic_energy()] + [t.energy(x) for t in terms]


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
    Entry("elastic_stable_neo_hookean", scene_elastic_snh, static_setup, ("model:stable_neo_hookean",)),
    Entry("elastic_corotational", scene_elastic_corotational, static_setup, ("model:corotational",)),
    Entry("gravity", scene_gravity, static_setup, ("Gravity",)),
    Entry("point_load", scene_point_load, static_setup, ("PointLoad",)),
    Entry("cable_force", scene_cable_force, static_setup, ("Cable", "_TensionForce")),
    Entry("cable_constraint", scene_cable_constraint, static_setup, ("Cable", "_LengthConstraint"), True),
    Entry("fixed_box", scene_fixed_box, static_setup, ("FixedRegion",)),
    Entry("inertia_rayleigh", scene_clamped_under_gravity, dynamic_setup, ("_InertiaTerm", "_StiffnessDampingTerm")),
    Entry("mixed_static", scene_mixed, static_setup, (), True),
    Entry("mixed_dynamic", scene_mixed, lambda s: dynamic_setup(s, 1.0, 0.01), (), True),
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
    experiment pipeline, the commands and the viewers; the deprecated aliases of moved modules
    are skipped)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for info in pkgutil.walk_packages(softsim.__path__, "softsim."):
            if info.name.startswith(("softsim.apps.experiment", "softsim.apps.commands", "softsim.experiment",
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
    terms, _, _ = newton._components()
    for t in terms:        # and every part on its own
        g_t = dense_gradient(t, x)
        if np.any(g_t):
            assert_close_vector(fd_gradient(t.energy, x, h), g_t, GRADIENT_RTOL, f"{type(t).__name__} gradient")


def test_assembled_matrix_is_the_derivative_of_the_solver_gradient(setup):
    x, newton = setup.x, setup.newton
    K = solver_matrix(newton, x)
    K_fd = fd_jacobian(lambda y: solver_objective(newton, y)[1], x, 1e-7 * LENGTH)
    _, constraints, _ = newton._components()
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
    _, constraints, _ = newton._components()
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
        if isinstance(comp, (Gravity, PointLoad)) or (isinstance(comp, Cable) and comp.mode == "force"):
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
        elif isinstance(comp, Dirichlet):                     # fixed regions: the targets ramp
            here = x[comp.vertices]
            comp.set_targets(here + [0.0, 0.0, 0.01])
            for s in (1.0 / 128, 0.3):
                comp.set_load_fraction(s)
                assert np.allclose(comp.targets - here, [0.0, 0.0, 0.01 * s], rtol=0, atol=1e-15)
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
