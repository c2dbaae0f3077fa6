"""Failures are reported, never silent: a solve that runs out of iterations raises
SolverDivergedError with its residual history, and an inverted element under a material that
cannot represent it raises InvertedElementError naming the element."""
import numpy as np
import pytest

import softsim
from _solver_helpers import cantilever
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.errors import InvertedElementError, SolverDivergedError
from softsim.material import Material
from softsim.scene import Scene
from softsim.solver import ImplicitEuler, StaticSolver


def test_diverged_error_carries_residual_history():
    scene = cantilever((10, 1, 1), youngs_modulus=1e5, poisson_ratio=0.3)  # large sag: Newton needs several iterations
    solver = StaticSolver(scene, max_iterations=1, max_load_halvings=0)
    with pytest.raises(SolverDivergedError) as info:
        solver.solve()
    history = info.value.residual_history
    assert len(history) >= 2 and all(np.isfinite(history))
    assert history[0] > 1e-8


def test_implicit_step_can_require_convergence():
    scene = cantilever((10, 1, 1), youngs_modulus=1e5, poisson_ratio=0.3)
    integrator = ImplicitEuler(scene, 0.05, newton_iterations=1, tolerance=1e-12, accuracy=1e-12,
                               require_convergence=True)
    with pytest.raises(SolverDivergedError, match="implicit Euler step 1") as info:
        integrator.step()
    assert len(info.value.residual_history) == 2


def test_corotational_raises_for_an_inverted_element():
    mesh = softsim.box_mesh((0, 0, 0), (0.01, 0.01, 0.01), (2, 2, 2))
    body = SoftBody(mesh, Material(1e5, 0.4, model="corotational"))
    x = body.positions
    top = np.isclose(x[:, 2], 0.01)
    x[top, 2] = -0.01            # push the top face through the bottom
    body.positions = x
    with pytest.raises(InvertedElementError, match=r"element \d+ inverted"):
        body.check_elements(where="test: ")


def test_corotational_static_solve_never_returns_inverted_elements():
    mesh = softsim.box_mesh((0, 0, 0), (0.01, 0.01, 0.01), (2, 2, 2))
    body = SoftBody(mesh, Material(1e5, 0.4, model="corotational"))
    scene = Scene(body)
    scene.add(FixedBox((-1, -1, -1e-9), (1, 1, 1e-9)))
    top = scene.add(FixedBox((-1, -1, 0.01 - 1e-9), (1, 1, 1)))
    target = body.positions[top.vertices]
    target[:, 2] = -0.005        # prescribe the top below the bottom: no valid state exists
    top.set_targets(target)
    with pytest.raises((InvertedElementError, SolverDivergedError), match=r"element \d+ inverted"):
        scene.solve_static()
