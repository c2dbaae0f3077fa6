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
