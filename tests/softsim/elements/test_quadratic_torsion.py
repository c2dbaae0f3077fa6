"""A twisted square bar against Saint-Venant's torsion: T = β G a⁴ φ′ with β = 0.1406 for a
square section (Timoshenko & Goodier, §109), the rate of twist φ′ measured between two sections
in the middle of the bar (away from the ends, whose warping the clamps restrain), the torque as the
reaction moment at the twisted end. Quadratic tets reach it on a coarse mesh; linear ones on the
same mesh are far too stiff."""
import numpy as np
import pytest

import softsim
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.material import Material
from softsim.mesh import to_quadratic
from softsim.scene import Scene

SIDE, LENGTH = 0.01, 0.06          # m
E, NU = 1e6, 0.3                   # Pa
BETA_SQUARE = 0.1406               # Saint-Venant's torsion constant of a square, J = β a⁴
TWIST = 0.01                       # rad at the free end: small, the linear regime


def torsion_constant(order, cells=(12, 3, 3)):
    """β = T / (G a⁴ φ′) from a static solve of the bar twisted by :data:`TWIST`."""
    mesh = softsim.box_mesh((0, -SIDE / 2, -SIDE / 2), (LENGTH, SIDE / 2, SIDE / 2), cells)
    body = SoftBody(to_quadratic(mesh) if order == 2 else mesh, Material(E, NU))
    scene = Scene(body)
    eps = 1e-9
    scene.add(FixedBox((-eps, -1, -1), (eps, 1, 1), name="clamp"))
    end = scene.add(FixedBox((LENGTH - eps, -1, -1), (LENGTH + eps, 1, 1), name="twist"))
    X = body.rest_positions
    c, s = np.cos(TWIST), np.sin(TWIST)
    R = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    end.set_targets(X[end.vertices] @ R.T)
    assert scene.solve_static().converged
    u = scene.displacements
    g = body.elastic_gradient()                                   # the clamp's reaction, N
    y, z = X[end.vertices, 1], X[end.vertices, 2]
    torque = float(np.sum(y * g[end.vertices, 2] - z * g[end.vertices, 1]))

    def rotation(x):
        on = np.isclose(X[:, 0], x)
        yy, zz = X[on, 1], X[on, 2]
        return np.sum(yy * u[on, 2] - zz * u[on, 1]) / np.sum(yy ** 2 + zz ** 2)

    x1, x2 = LENGTH / 3, 2 * LENGTH / 3
    rate = (rotation(x2) - rotation(x1)) / (x2 - x1)
    G = E / (2 * (1 + NU))
    return torque / (G * SIDE ** 4 * rate)


@pytest.mark.slow   # ~15 s unloaded (two solves, one of 3,675 dofs with a prescribed twist)
def test_quadratic_tets_reach_saint_venant_torsion_on_a_coarse_mesh():
    """Measured: quadratic +3.7 % (12×2×2 cells), +0.96 % (12×3×3), +0.35 % (24×4×4); linear
    +133 %, +36 % (24×4×4)."""
    beta = torsion_constant(order=2)
    assert beta == pytest.approx(BETA_SQUARE, rel=0.015), beta
    assert abs(torsion_constant(order=1) / BETA_SQUARE - 1) > 3 * abs(beta / BETA_SQUARE - 1)
