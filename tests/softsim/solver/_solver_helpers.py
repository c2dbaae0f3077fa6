"""Scenes shared by the solver tests."""
import numpy as np

import softsim
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.material import Material
from softsim.scene import Scene

L, B, H = 0.1, 0.01, 0.01  # m


def cantilever(cells, youngs_modulus=1e8, poisson_ratio=0.0, density=1000.0, gravity=9.81, **solver_options):
    """A beam along x clamped at x = 0 under gravity −z; returns the scene."""
    mesh = softsim.box_mesh((0, -B / 2, -H / 2), (L, B / 2, H / 2), cells)
    body = SoftBody(mesh, Material(youngs_modulus, poisson_ratio, density))
    scene = Scene(body, gravity=(0.0, 0.0, -gravity), **solver_options)
    scene.clamp = scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1), name="clamp"))
    return scene


def tip_deflection(scene):
    """Mean downward displacement of the end face x = L, m."""
    tip = np.isclose(scene.body.rest_positions[:, 0], L)
    return float(-scene.displacements[tip, 2].mean())


def timoshenko_tip_deflection(youngs_modulus=1e8, poisson_ratio=0.0, density=1000.0, gravity=9.81):
    """Clamped rectangular beam under its own weight: bending w L⁴/(8 E I) + shear w L²/(2 κ G A)."""
    w = density * gravity * B * H
    bending = w * L ** 4 / (8 * youngs_modulus * B * H ** 3 / 12)
    kappa = 10 * (1 + poisson_ratio) / (12 + 11 * poisson_ratio)
    shear = w * L ** 2 / (2 * kappa * youngs_modulus / (2 * (1 + poisson_ratio)) * B * H)
    return bending + shear


def driven_beam(linear_solver, steps, newton_iterations, tolerance, kick_at=None):
    """A damped beam under gravity, tip pushed up by a load that switches at ``kick_at``.

    ``linear_solver="exact"``: the direct solver (PARDISO, else SuperLU), a fresh factorisation
    per iteration. Returns the tip path (m), the step results and the integrator."""
    from softsim.forces import PointLoad
    from softsim.solver import ImplicitEuler
    from softsim.solver.linear import make_linear_solver
    if linear_solver == "exact":
        linear_solver = make_linear_solver("auto")
    scene = cantilever((10, 2, 2), youngs_modulus=1e6, poisson_ratio=0.3)
    integrator = ImplicitEuler(scene, 0.01, rayleigh_mass=0.1, rayleigh_stiffness=0.01,
                               newton_iterations=newton_iterations, tolerance=tolerance,
                               linear_solver=linear_solver)
    tip = np.flatnonzero(np.isclose(scene.body.rest_positions[:, 0], 0.1))
    load = scene.add(PointLoad(tip, (0.0, 0.0, 0.0)))
    path, results = [], []
    for k in range(steps):
        if k == kick_at:
            load.force[:, 2] = 2.0 / len(tip)                 # N: a sudden large push
        results.append(integrator.step())
        path.append(tip_deflection(scene))
    return np.array(path), results, integrator
