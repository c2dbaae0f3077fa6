"""The fused and matrix-free hot path of an implicit-Euler step (issue 15) gives the values of the
unfused one: the fused elastic energy + gradient kernel, the matrix-free corotated Rayleigh
damping, the two-source CSR gather, one fused pass per evaluated state; the node rotations turn a
rigidly rotated body's factorisation exactly, and the warped stale-Hessian Newton
(``"stale_warp"``) integrates the exact-Newton trajectory, refactorising when convergence slows."""
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.spatial.transform import Rotation

from _solver_helpers import cantilever, driven_beam
from softsim.solver import ImplicitEuler
from softsim.solver.linear import ScipySolver, StalePreconditionedCG, WarpedPreconditionedCG, make_linear_solver
from softsim.solver.strategy import PreconditionedCG, StaleNewton, WarpedFactorization, stale_warp
from softsim.solver.strategy.cg_solve import SymmetricOperator as _SymmetricOperator
from softsim.solver.strategy.cg_solve import SymmetricPattern as _SymmetricPattern


def _deformed(cells=(6, 2, 2), seed=0, amplitude=2e-4):
    """A clamped cantilever scene whose body is bent and randomly perturbed (m)."""
    scene = cantilever(cells, youngs_modulus=1e6, poisson_ratio=0.3)
    body = scene.body
    X = body.rest_positions
    rng = np.random.default_rng(seed)
    u = np.zeros_like(X)
    u[:, 2] = -0.02 * (X[:, 0] / 0.1) ** 2          # bent by 2 mm at the tip
    u += amplitude * rng.standard_normal(X.shape)
    body.displacements = u
    return scene


def _rotated(body, angles=(0.3, -0.5, 0.8)):
    R = Rotation.from_euler("xyz", angles).as_matrix()
    body.positions = body.rest_positions @ R.T
    return R


def test_the_fused_energy_gradient_kernel_gives_the_separate_kernels_values():
    body = _deformed().body
    energy, gradient = body.elastic_energy_and_gradient()
    scale = np.abs(gradient).max()
    assert energy == pytest.approx(body.elastic_energy(), rel=1e-14)
    assert np.abs(gradient - body.elastic_gradient()).max() <= 1e-13 * scale
    again = body.elastic_energy_and_gradient()                 # reproducible: the fixed-order gather
    assert again[0] == energy and np.array_equal(again[1], gradient)


def _damped_step(cells=(6, 2, 2), linear_solver="auto", **kw):
    scene = _deformed(cells)
    integrator = ImplicitEuler(scene, 0.01, rayleigh_mass=0.1, rayleigh_stiffness=0.02, linear_solver=linear_solver, **kw)
    return scene, integrator


def test_the_matrix_free_damping_equals_the_assembled_corotated_stiffness():
    """Energy ½ s dᵀKₙd and gradient s Kₙ d of the matrix-free kernel (rotations taken once at
    xₙ) against Kₙ assembled from the corotated rest blocks (the earlier path), d = x − xₙ."""
    scene, integrator = _damped_step()
    body, damping = scene.body, integrator._damping
    x_n = body.positions
    integrator._inertia.set_step(x_n, integrator.velocities, integrator.dt, integrator.rayleigh_mass)
    damping.set_step(x_n, integrator.rayleigh_stiffness / integrator.dt)
    integrator.newton.problem.begin()
    K = damping.stiffness_matrix()
    blocks = body.corotated_rest_hessians()                    # rotations at xₙ, the unfused kernel
    reference = integrator.newton.problem.assembler.full_matrix(integrator.newton.problem.assembler.element_data(blocks))
    assert abs(K - reference).max() <= 1e-12 * abs(reference).max()
    d = 1e-4 * np.random.default_rng(1).standard_normal(x_n.shape)
    x = x_n + d
    body.positions = x
    _, g = damping.gradient(x)
    expected = damping.scale * (K @ d.ravel())
    assert np.abs(g - expected).max() <= 1e-12 * np.abs(expected).max()
    assert damping.energy(x) == pytest.approx(0.5 * float(d.ravel() @ expected), rel=1e-12)
    # the matrix (Hessian) is s Kₙ, whether it joins the elastic gather or comes assembled
    p = integrator.newton.problem
    H = p.full_matrix(p.assemble(x, np.zeros(0), np.zeros(0, bool), terms=[damping]))
    assert abs(H - damping.scale * K).max() <= 1e-12 * abs(damping.scale * K).max()


def test_the_two_source_gather_equals_the_sum_of_two_gathers():
    scene, integrator = _damped_step()
    p = integrator.newton.problem
    p.begin()
    body = scene.body
    body.compute_element_hessians()
    rotated = body.compute_corotated_rest_hessians(body.compute_element_rotations())
    fused = p.assembler.element_data_sum(None, rotated, 0.7)
    separate = p.assembler.element_data() + 0.7 * p.assembler.element_data(source=rotated)
    assert np.abs(fused - separate).max() <= 1e-14 * np.abs(separate).max()
    assert np.array_equal(fused, p.assembler.element_data_sum(None, rotated, 0.7))


def test_a_step_evaluates_the_elastic_energy_and_gradient_in_one_fused_pass():
    """One fused kernel pass gives both the elastic energy and its gradient, once per state. A
    step starts from its positions (as a restored state does), and its line search's trial points
    lie on that grid of positions, so a one-iteration step's start is the last step's trial point,
    bit for bit: it evaluates once, at its own trial point. The cached values are the body's."""
    scene, integrator = _damped_step(newton_iterations=1)
    integrator.step()
    body = scene.body
    calls = []
    fused = body._kernels["energy_gradient"]
    body._kernels["energy_gradient"] = lambda *a: (calls.append(1), fused(*a))[1]
    try:
        for _ in range(3):
            integrator.step()
    finally:
        body._kernels["energy_gradient"] = fused
    assert len(calls) == 3
    X = body.rest_positions
    assert np.array_equal((X + body.displacements) - X, body.displacements), "a trial point on the position grid"
    elastic = integrator.newton.problem.terms[0]
    assert elastic.energy(body.positions) == pytest.approx(body.elastic_energy(), rel=1e-14)


def test_node_rotations_are_the_rigid_rotation_and_turn_a_factorisation_exactly():
    """For a rigidly rotated body every node rotation is R, and the rest stiffness turned by it,
    Q K⁰ Qᵀ, is the stiffness of the rotated body: the warped factorisation of K⁰ solves it."""
    scene = cantilever((4, 1, 1), youngs_modulus=1e6, poisson_ratio=0.3)
    body = scene.body
    p = ImplicitEuler(scene, 0.01).newton.problem
    p.begin()
    free = p.pattern.free
    K0 = p.matrix(p.assemble(body.positions, np.zeros(0), np.zeros(0, bool)))
    R = _rotated(body)
    assert np.abs(body.nodal_rotations() - R).max() <= 1e-12
    K = p.matrix(p.assemble(body.positions, np.zeros(0), np.zeros(0, bool)))
    Kfull = (K + sp.triu(K, 1).T).tocsc()
    fact = ScipySolver().factorize(K0)
    warped = WarpedFactorization(fact, np.repeat(R[None], body.n_vertices, axis=0), free)
    b = np.random.default_rng(2).standard_normal(len(free))
    x = warped.solve(b)
    exact = spla.spsolve(Kfull, b)
    assert np.linalg.norm(x - exact) <= 1e-9 * np.linalg.norm(exact)
    X = warped.solve(np.column_stack([b, 2 * b]))              # several right-hand sides
    assert np.allclose(X[:, 1], 2 * x, rtol=0, atol=1e-12 * np.abs(x).max())


def test_node_rotations_of_a_general_deformation_are_the_polar_rotation_of_the_mean_f():
    body = _deformed(amplitude=5e-4).body
    F = body.deformation_gradients()
    tets = body.mesh.tets
    Fv = np.zeros((body.n_vertices, 3, 3))
    weight = np.zeros(body.n_vertices)
    for a in range(4):
        np.add.at(Fv, tets[:, a], body.rest_volumes[:, None, None] * F)
        np.add.at(weight, tets[:, a], body.rest_volumes)
    U, _, Vt = np.linalg.svd(Fv / weight[:, None, None])
    expected = U @ Vt
    R = body.nodal_rotations()
    assert np.abs(R - expected).max() <= 1e-10
    assert np.abs(np.einsum("vji,vjk->vik", R, R) - np.eye(3)).max() <= 1e-12


def test_the_warped_stale_newton_integrates_the_exact_trajectory_and_refactorises_when_convergence_slows():
    exact, _, _ = driven_beam("exact", 30, 20, 1e-9, kick_at=15)
    warped, results, integrator = driven_beam("stale_warp", 30, 20, 1e-9, kick_at=15)
    assert np.abs(warped - exact).max() <= 1e-6 * np.abs(exact).max()
    linear = integrator.newton.linear
    assert isinstance(linear, StaleNewton) and linear.warp and linear.name == "stale_warp"
    reused = sum(r.reused_factorizations for r in results)
    fresh = sum(r.factorizations for r in results)
    assert reused > 2 * fresh and linear.rule.reasons["contraction"] >= 1
    assert results[15].factorizations >= 1                     # the kicked step refactorised


def test_the_warped_solver_is_registered_and_leaves_partly_fixed_nodes_unturned():
    registered = make_linear_solver("stale_warp")
    assert isinstance(registered, StaleNewton) and registered.warp     # a preset, not a class of its own
    solver = stale_warp(base=ScipySolver())
    K = sp.triu(sp.diags([np.full(5, -1.0), np.full(6, 4.0), np.full(5, -1.0)], [-1, 0, 1])).tocsr()
    solver.factorize(K, pattern_id="p")
    solver.record_rotations(np.repeat(np.eye(3)[None], 3, axis=0))
    turned = Rotation.from_euler("z", 0.4).as_matrix()
    rotations = np.repeat(turned[None], 3, axis=0)
    assert isinstance(solver.stale("p", rotations=rotations, free=np.arange(6)), WarpedFactorization)
    partial = solver.stale("p", rotations=rotations, free=np.array([0, 1, 2, 3, 4, 6]))   # node 1 half fixed
    assert partial is not None and not isinstance(partial, WarpedFactorization)


def test_a_one_iteration_step_reports_the_incremental_potential_without_evaluating_it_again():
    scene, integrator = _damped_step(newton_iterations=1)
    integrator.step()
    result = integrator.step()
    assert result.accuracy > integrator.newton.tolerance and result.iterations == 1   # accepted after 1
    assert result.energy == pytest.approx(integrator._incremental_potential(), rel=1e-12)


def test_the_full_symmetric_pattern_gives_the_matrix_of_its_upper_triangle():
    rng = np.random.default_rng(3)
    A = sp.random(40, 40, density=0.15, random_state=rng)
    K = (A + A.T + sp.eye(40) * 5).tocsr()
    upper = sp.triu(K).tocsr()
    pattern = _SymmetricPattern(upper)
    x = rng.standard_normal(40)
    assert np.abs(pattern.operator(upper) @ x - K @ x).max() <= 1e-12
    assert np.abs(pattern.operator(upper) @ x - _SymmetricOperator(upper) @ x).max() <= 1e-12
    upper2 = upper.copy()
    upper2.data = rng.standard_normal(upper.nnz)             # new values, same pattern: one gather
    K2 = (upper2 + sp.triu(upper2, 1).T).tocsr()
    assert pattern.matches(upper2) and np.abs(pattern.operator(upper2) @ x - K2 @ x).max() <= 1e-12
    assert not pattern.matches(sp.triu(sp.eye(40)).tocsr())


def test_warp_pcg_takes_the_exact_one_iteration_step_with_fewer_cg_iterations_than_the_unturned_factor():
    exact, _, _ = driven_beam("exact", 30, 1, 0.0, kick_at=15)
    paths, solvers = {}, {}
    for name in ("warp_pcg", "pardiso_pcg"):
        path, results, integrator = driven_beam(name, 30, 1, 0.0, kick_at=15)
        paths[name], solvers[name] = path, integrator.newton.linear
        assert all(r.iterations == 1 for r in results)
    warp, plain = solvers["warp_pcg"], solvers["pardiso_pcg"]
    assert isinstance(warp, PreconditionedCG) and warp.warp
    assert isinstance(plain, StalePreconditionedCG) and not plain.warp
    # every linear solve is the exact one to 1e-6: the one-iteration trajectory, not a cruder one
    assert np.abs(paths["warp_pcg"] - exact).max() <= 1e-5 * np.abs(exact).max()
    assert warp.rule.reuses >= 20                              # the turned factor served most steps
    # the turn keeps the stored factor a good preconditioner: fewer refactorisations (6 vs 17 here)
    assert 2 * warp.rule.factorizations < plain.rule.factorizations


def test_warp_pcg_refactorises_when_cg_is_too_slow_and_turns_from_the_new_factor():
    solver = WarpedPreconditionedCG(base=ScipySolver(), tolerance=1e-10, max_cg_iterations=2)
    K = sp.triu(sp.diags([np.full(5, -1.0), np.full(6, 4.0), np.full(5, -1.0)], [-1, 0, 1])).tocsr()
    eye = np.repeat(np.eye(3)[None], 2, axis=0)
    solver.turn_to(eye, np.arange(6))
    solver.factorize(K, pattern_id="p")                        # fresh: the reference rotations
    turned = np.repeat(Rotation.from_euler("z", 0.4).as_matrix()[None], 2, axis=0)
    solver.turn_to(turned, np.arange(6))
    K2 = K.copy()
    K2.data = K2.data * np.linspace(1.0, 3.0, K2.nnz)          # far from K: CG needs more than 2
    fact = solver.factorize(K2, pattern_id="p")
    assert isinstance(fact._M, WarpedFactorization)
    b = np.arange(1.0, 7.0)
    full = (K2 + sp.triu(K2, 1).T).toarray()
    assert np.abs(fact.solve(b) - np.linalg.solve(full, b)).max() <= 1e-9
    assert solver.rule.reasons["cg iterations"] == 1 and solver.rule.factorizations == 2
    assert np.allclose(solver.stored.reference, turned)        # turned from the new factor on
    registered = make_linear_solver("warp_pcg")
    assert isinstance(registered, PreconditionedCG) and registered.warp and registered.tolerance == 1e-6


def test_a_configured_solver_object_is_accepted_as_the_linear_solver():
    solver = WarpedPreconditionedCG(tolerance=1e-3)
    assert make_linear_solver(solver) is solver
    scene = cantilever((4, 1, 1), youngs_modulus=1e6, poisson_ratio=0.3)
    integrator = ImplicitEuler(scene, 0.01, linear_solver=solver)
    assert integrator.newton.linear is solver
    integrator.step()
    integrator.step()
    assert solver.rule.factorizations >= 1
    with pytest.raises(ValueError, match="unknown linear solver"):
        make_linear_solver("no-such-solver")


def test_auto_takes_the_fast_step_without_constraints_and_the_exact_one_with_a_cable():
    from softsim.actuators import Cable
    scene, integrator = _damped_step()
    integrator.step()
    assert integrator.step_strategy().name == "warp_pcg_fast"
    memory = integrator.memory()
    assert memory and "matrix_data" in memory
    pts = np.column_stack([np.linspace(0.095, 0.005, 5), np.zeros(5), np.full(5, -0.002)])
    cable = scene.add(Cable(pts))
    cable.set_shortening(1e-4)                                 # displacement control: a constraint
    integrator.step()
    # a KKT system (a cable) gets exact solves; the fast solver's memory is kept for later steps
    assert integrator.step_strategy().name in ("pardiso", "splu")
    assert dict(integrator.memory()).keys() == dict(memory).keys()
    several = ImplicitEuler(_deformed(), 0.01, newton_iterations=3, tolerance=1e-8)
    several.step()
    assert several.step_strategy().name in ("pardiso", "splu")   # a Newton solve to a tolerance: exact


def test_an_indefinite_matrix_met_by_cg_redoes_the_iteration_with_the_projected_hessian():
    from softsim.errors import IndefiniteMatrixError
    class Hidden(PreconditionedCG):
        """Reports the first matrix-free solve as indefinite (what a stale preconditioner hides)."""
        raised = 0

        def __init__(self):   # the settings of the "warp_pcg_fast" preset
            super().__init__(tolerance=1e-3, precision="single", warp=True, name="warp_pcg_fast")

        def factorize_operator(self, operator, assemble, pattern_id=None):
            fact = super().factorize_operator(operator, assemble, pattern_id)
            if self.raised:
                return fact
            self.raised += 1

            def indefinite(b):
                raise IndefiniteMatrixError("indefinite")
            fact.solve = indefinite
            return fact

    scene, integrator = _damped_step(linear_solver=Hidden())
    result = integrator.step()
    assert integrator.strategy.raised == 1 and result.projected_iterations == 1
    reference, exact = _damped_step(linear_solver="pardiso", hessian="projected")
    exact.step()
    step = np.abs(reference.displacements - _deformed().displacements).max()
    assert np.abs(scene.positions - reference.positions).max() <= 1e-2 * step


def test_cg_that_meets_an_indefinite_matrix_says_so():
    pytest.importorskip("pypardiso")
    from softsim.errors import IndefiniteMatrixError
    solver = StalePreconditionedCG(tolerance=1e-10, max_cg_iterations=3)
    K = sp.triu(sp.diags([np.full(5, -1.0), np.full(6, 4.0), np.full(5, -1.0)], [-1, 0, 1])).tocsr()
    solver.factorize(K, pattern_id="p")
    indefinite = K.copy()
    indefinite.data = indefinite.data.copy()
    indefinite.data[indefinite.indices == indefinite.indptr[:-1].repeat(np.diff(indefinite.indptr))] = 0.0
    indefinite.setdiag(np.array([4.0, -3.0, 4.0, 4.0, 4.0, 4.0]))
    fact = solver.factorize(indefinite, pattern_id="p")           # the stored SPD factor hides it
    with pytest.raises(IndefiniteMatrixError, match="not positive definite"):
        fact.solve(np.arange(1.0, 7.0))


def test_a_strategy_set_on_the_integrator_after_construction_is_used_and_remembered():
    scene, integrator = _damped_step()
    mine = WarpedPreconditionedCG(tolerance=1e-4)
    integrator.strategy = mine                                 # ends the "auto" choice
    integrator.step()
    integrator.step()
    assert integrator.strategy is mine and integrator.step_strategy() is mine and mine.rule.factorizations >= 1
    assert integrator.memory()["solver"] == "warp_pcg" and "matrix_data" in integrator.memory()
