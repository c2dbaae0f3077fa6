"""Pressurised cavities against closed forms: a thick-walled sphere (inner radius a = 10 mm, outer
b = 20 mm) under internal pressure.

The sphere is meshed as one octant (manifold3d boolean of two spheres and a cube, TetGen) with
frictionless symmetry planes (stiff normal springs, :class:`SymmetryPlanes`); the cavity is the
inner spherical wall closed by three lids through the centre (``hole_centres`` at the origin:
the lids lie in the symmetry planes, so they add no force in the planes).

1. **Lamé** (small p, linear elasticity): u_r(r) = p a³ / (E (b³ − a³)) [(1 − 2ν) r + (1 + ν) b³ / (2 r²)].
   Linear tets (softsim's quadratic elements exist, but a cavity wall on a quadratic body needs
   6-node faces, which PressureCavity refuses for now), so the comparison is a refinement study:
   three meshes (about 1.7k, 5k and 14k tets), the error falls as h² (N^(-2/3)), and the
   Richardson extrapolation of the two finest is compared with Lamé to 1 %.
2. **Large inflation** (neo-Hookean): for an incompressible neo-Hookean solid (W = μ/2 (I₁ − 3))
   the pressure at inner stretch λ_a = r_a / a is the closed-form integral

       p(λ_a) = ∫_{λ_b}^{λ_a} Ŵ'(λ) / (λ³ − 1) dλ = 2μ [(1/λ_b + 1/(4 λ_b⁴)) − (1/λ_a + 1/(4 λ_a⁴))],
       Ŵ(λ) = μ/2 (2 λ² + λ⁻⁴ − 3),   λ_b³ = 1 + (λ_a³ − 1) a³ / b³   (volume conserved).

   softsim's stable neo-Hookean adds the volumetric energy λ'/2 (J − α)² (λ' = λ + μ, α = 1 + μ/λ'):
   compressibility enters through J ≠ 1 (and through λ_b, which the closed form takes from
   volume conservation). The exact radial solution of the *compressible* model is the 1-D
   boundary-value problem d/dR (R² ∂Ψ/∂λ_r) = R (∂Ψ/∂λ_θ + ∂Ψ/∂λ_φ), r(a) = λ_a a, ∂Ψ/∂λ_r(b) = 0
   (:func:`compressible_pressure`, SciPy ``solve_bvp`` to 1e-10); it tends to the closed form as
   ν → 0.5 (0.3 % at ν = 0.49, 0.003 % at ν = 0.4999: tested here). The FE solution (volume
   control, whose multiplier is the pressure; linear tets at ν = 0.45, where they do not lock)
   is compared with it by the same refinement study.
"""
import numpy as np
import pytest
import trimesh
from scipy.integrate import solve_bvp

from softsim.actuators import CavitySurface, PressureCavity
from softsim.body import SoftBody
from softsim.constraints import PotentialForce
from softsim.material import Material
from softsim.mesh import tetrahedralize
from softsim.scene import Scene
from softsim.terms import DiagonalPattern

A_MM, B_MM = 10.0, 20.0
A, B = A_MM * 1e-3, B_MM * 1e-3
LEVELS = [(32, 2000), (48, 6000), (64, 16000)]      # (sphere segments, target tets) of the octant


# ---------------------------------------------------------------------------- references
def lame_radial_displacement(r, p, youngs_modulus, poisson_ratio, a=A, b=B):
    """Lamé's radial displacement (m) of a thick sphere under internal pressure p (Pa) at radius r."""
    E, nu = youngs_modulus, poisson_ratio
    return p * a ** 3 / (E * (b ** 3 - a ** 3)) * ((1 - 2 * nu) * r + (1 + nu) * b ** 3 / (2 * r ** 2))


def incompressible_pressure(stretch, mu, a=A, b=B):
    """Closed-form pressure (Pa) of an incompressible neo-Hookean thick sphere at inner stretch λ_a."""
    lb = (1 + (stretch ** 3 - 1) * (a / b) ** 3) ** (1 / 3)
    return 2 * mu * ((1 / lb + 1 / (4 * lb ** 4)) - (1 / stretch + 1 / (4 * stretch ** 4)))


def compressible_pressure(stretch, mu, lam, a=A, b=B):
    """Pressure (Pa) of softsim's stable neo-Hookean thick sphere at inner stretch λ_a, from the exact
    radial boundary-value problem (module docstring)."""
    lp = lam + mu
    alpha = 1 + mu / lp

    def rhs(R, y):
        r, s = y                                   # s = R² ∂Ψ/∂λ_r
        lt = r / R
        lr = (s / R ** 2 + lp * alpha * lt ** 2) / (mu + lp * lt ** 4)
        J = lr * lt ** 2
        return np.vstack([lr, R * (2 * mu * lt + 2 * lp * (J - alpha) * lr * lt)])

    R = np.linspace(a, b, 200)
    guess = (R ** 3 + (stretch ** 3 - 1) * a ** 3) ** (1 / 3)
    sol = solve_bvp(rhs, lambda ya, yb: np.array([ya[0] - stretch * a, yb[1]]), R,
                    np.vstack([guess, np.zeros_like(R)]), tol=1e-10, max_nodes=100000)
    assert sol.success, sol.message
    return float(-sol.sol(a)[1] / (a ** 2 * stretch ** 2))   # σ_rr(a) = P_rr / λ_θ² = −p


def richardson(values, tets):
    """Extrapolation of the two finest values to h → 0 for an error ∝ h² ∝ N^(-2/3)."""
    (u1, u2), (n1, n2) = values[-2:], tets[-2:]
    w1, w2 = n1 ** (2 / 3), n2 ** (2 / 3)
    return (u2 * w2 - u1 * w1) / (w2 - w1)


# ---------------------------------------------------------------------------- the octant
class SymmetryPlanes(PotentialForce):
    """Frictionless symmetry planes x = 0, y = 0, z = 0: ½ k (x_v,axis)² on the vertices that lie on
    them at rest (a stiff penalty; k ≫ E h, so the normal displacement it allows is negligible)."""

    def __init__(self, mesh, stiffness):
        self.dofs = np.concatenate([3 * np.flatnonzero(np.abs(mesh.vertices[:, axis]) < 1e-12) + axis
                                    for axis in range(3)])
        self.k = float(stiffness)

    def attach(self, body):
        super().attach(body)
        self._pattern = DiagonalPattern(self.dofs)

    def energy(self, x):
        u = x.ravel()[self.dofs]
        return 0.5 * self.k * float(u @ u)

    def gradient(self, x):
        return self.dofs, self.k * x.ravel()[self.dofs]

    def pattern(self):
        return self._pattern

    def hessian(self, x, project=False):
        return np.full(len(self.dofs), self.k)


_MESHES = {}


def octant_mesh(segments, target_tets):
    if (segments, target_tets) not in _MESHES:
        from manifold3d import Manifold
        shell = (Manifold.sphere(B_MM, segments) - Manifold.sphere(A_MM, segments)) ^ Manifold.cube((B_MM + 1,) * 3)
        m = shell.to_mesh()
        surface = trimesh.Trimesh(np.asarray(m.vert_properties)[:, :3], np.asarray(m.tri_verts))
        _MESHES[segments, target_tets] = tetrahedralize(surface, target_tets=target_tets, units="mm")
    return _MESHES[segments, target_tets]


def octant_scene(segments, target_tets, youngs_modulus, poisson_ratio):
    """(scene, cavity, inner wall vertices) of the octant, clamped by its symmetry planes."""
    mesh = octant_mesh(segments, target_tets)
    X = mesh.vertices
    faces = mesh.boundary_faces()
    on_inner = np.abs(np.linalg.norm(X, axis=1) - A) < 0.02 * A
    wall = faces[on_inner[faces].all(axis=1)]
    normal = np.cross(X[wall[:, 1]] - X[wall[:, 0]], X[wall[:, 2]] - X[wall[:, 0]])
    wall = wall[np.einsum("ij,ij->i", normal, X[wall].mean(axis=1)) < 0]     # pointing to the centre
    surface = CavitySurface.from_faces(mesh, wall, hole_centres=[(0.0, 0.0, 0.0)], name="inner")
    scene = Scene(SoftBody(mesh, Material(youngs_modulus, poisson_ratio)), tolerance=1e-9)
    scene.add(SymmetryPlanes(mesh, 1e4 * youngs_modulus * B))
    cavity = scene.add(PressureCavity(surface))
    return scene, cavity, np.unique(wall)


def test_the_octant_cavity_is_the_inner_sphere_closed_by_three_lids():
    scene, cavity, inner = octant_scene(*LEVELS[0], 1e5, 0.3)
    assert len(cavity.surface.holes) == 1            # one rim: the three quarter circles
    assert cavity.rest_volume == pytest.approx(np.pi / 6 * A ** 3, rel=0.03)   # the faceted sphere, 32 segments


def test_the_compressible_reference_tends_to_the_incompressible_closed_form():
    mu = 1e4
    for stretch in (1.25, 1.5, 2.0):
        closed = incompressible_pressure(stretch, mu)
        gaps = [abs(compressible_pressure(stretch, mu, 2 * mu * nu / (1 - 2 * nu)) / closed - 1)
                for nu in (0.45, 0.49, 0.4999)]
        assert gaps[0] > gaps[1] > gaps[2] and gaps[1] < 5e-3 and gaps[2] < 1e-4, gaps
    # small strain: Lamé's incompressible sphere, p = 3.5 μ ε for b = 2a
    assert incompressible_pressure(1.0001, mu) == pytest.approx(3.5 * mu * 1e-4, rel=1e-3)
    lam = 2 * mu * 0.3 / 0.4
    assert compressible_pressure(1.0001, mu, lam) == pytest.approx(
        1e-4 * A / lame_radial_displacement(A, 1.0, 2 * mu * 1.3, 0.3), rel=1e-3)


@pytest.mark.slow
def test_lame_thick_sphere_under_internal_pressure():
    """Small p (u/a ≈ 1e-4): the inner and outer radial displacement converge to Lamé's as h² and
    the extrapolation is within 1 %; the cavity's volume growth too (4π a² u_r(a) / 8)."""
    E, nu, p = 1e5, 0.3, 10.0
    rows = []
    for level in LEVELS:
        scene, cavity, inner = octant_scene(*level, E, nu)
        cavity.set_pressure(p)
        assert scene.solve_static().converged
        X, u = scene.body.rest_positions, scene.displacements
        r = np.linalg.norm(X, axis=1)
        outer = np.flatnonzero(np.abs(r - B) < 1e-9 * B)
        ratios = [float(np.mean(np.einsum("ij,ij->i", u[v], X[v] / r[v, None]) / lame_radial_displacement(r[v], p, E, nu)))
                  for v in (inner, outer)]
        rows.append((scene.body.n_tets, *ratios, cavity.volume_growth / (np.pi / 2 * A ** 2 * lame_radial_displacement(A, p, E, nu))))
    rows = np.array(rows)
    print("\ntets  u_r(a)/Lamé  u_r(b)/Lamé  ΔV/Lamé")
    for row in rows:
        print(f"{row[0]:6.0f}  {row[1]:.4f}  {row[2]:.4f}  {row[3]:.4f}")
    for column in (1, 2):
        err = np.abs(rows[:, column] - 1)
        assert err[0] > err[1] > err[2], "no convergence"
        order = np.log(err[1] / err[2]) / np.log((rows[2, 0] / rows[1, 0]) ** (1 / 3))
        assert 1.4 < order < 2.8, f"observed order {order:.2f} in h"
        extrapolated = richardson(rows[:, column], rows[:, 0])
        print(f"column {column}: observed order {order:.2f}, extrapolated {extrapolated:.4f}")
        assert abs(extrapolated - 1) < 0.01
    assert abs(richardson(rows[:, 3], rows[:, 0]) - 1) < 0.02   # the faceted wall's volume converges as h² too


@pytest.mark.slow
def test_large_inflation_of_a_neo_hookean_thick_sphere():
    """Volume control up to λ_a = 1.75 (p within 2 % of the peak at λ_a ≈ 1.83): the multiplier
    (the pressure) against the compressible model's exact radial solution, refinement study,
    extrapolation within 1 %; and the closed form within compressibility's 2 % at ν = 0.45."""
    mu, nu = 1e4, 0.45
    lam = 2 * mu * nu / (1 - 2 * nu)
    stretches = (1.25, 1.5, 1.75)
    table, tets = [], []
    for level in LEVELS:
        scene, cavity, _ = octant_scene(*level, 2 * mu * (1 + nu), nu)
        row = []
        for stretch in stretches:
            cavity.set_volume_growth(cavity.rest_volume * (stretch ** 3 - 1))
            assert scene.solve_static().converged
            assert cavity.volume == pytest.approx(cavity.rest_volume * stretch ** 3, rel=1e-9)
            row.append(cavity.pressure)
        table.append(row)
        tets.append(scene.body.n_tets)
    table = np.array(table)
    reference = np.array([compressible_pressure(s, mu, lam) for s in stretches])
    closed = np.array([incompressible_pressure(s, mu) for s in stretches])
    extrapolated = richardson(table, tets)
    print("\nλ_a   p/μ: " + "  ".join(f"{n} tets" for n in tets) + "  extrapolated  exact (ν=0.45)  incompressible")
    for k, s in enumerate(stretches):
        print(f"{s:.2f}  " + "  ".join(f"{v / mu:.4f}" for v in table[:, k])
              + f"  {extrapolated[k] / mu:.4f}  {reference[k] / mu:.4f}  {closed[k] / mu:.4f}")
    err = np.abs(table / reference - 1)
    assert np.all(err[0] > err[1]) and np.all(err[1] > err[2])
    assert np.all(np.abs(extrapolated / reference - 1) < 0.01)
    assert np.all(np.abs(reference / closed - 1) < 0.02)
