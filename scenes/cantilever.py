"""Cantilever beam under gravity — the softsim version of SOFA's classic beam scene.

SOFA scene graph                          softsim
----------------------------------------  ------------------------------------------------
RegularGridTopology / MeshVTKLoader       beam_mesh(...) or load_mesh("beam.vtu")
MechanicalObject + UniformMass            SoftBody(mesh, Material(..., density=...))
TetrahedronFEMForceField(method="large")  Material(model="corotational")  (default here:
                                          stable neo-Hookean, which survives inversion)
BoxROI + FixedConstraint                  scene.add(FixedBox(lo, hi))
gravity="0 0 -9.81"                       Scene(body, gravity=(0, 0, -9.81))
StaticSolver                              scene.solve_static()
EulerImplicitSolver(rayleigh...)          ImplicitEuler(scene, dt, rayleigh_mass, rayleigh_stiffness)
VTKExporter                               write_vtu / VTUSeries (+ .pvd for ParaView)

Run it with ``softsim run scenes/cantilever.py [--steps 100] [--out DIR]`` or
``python scenes/cantilever.py [--steps 100] [--out DIR]``. It solves the static deflection, writes
``cantilever_static.vtu`` (also as the one-frame series ``cantilever_static.pvd``, load fraction 1)
and ``cantilever.png`` (the bent beam beside its rest outline) and prints
the tip deflection next to Euler–Bernoulli and Timoshenko theory. With ``--steps N`` it first simulates N implicit-Euler steps from rest (gravity switched on
at t = 0) and writes the series ``cantilever_dynamic_*.vtu`` + ``cantilever_dynamic.pvd``.

The default is 10×1×1 cells of quadratic (10-node) tetrahedra (60 tets, 189 nodes, 567 dofs; a
static solve takes about 0.1 s once the kernels are compiled), and the scene prints about −0.3 %
against Timoshenko. Linear tetrahedra are stiff in bending (shear locking): on the same beam they
are 5.2 % short on 80×8×8 cells (19,683 dofs), and quadratic ones on that dof budget are within
0.1 % (``python benchmarks/bench_cantilever_convergence.py`` prints the study; ``ORDER = 1`` and
``CELLS`` select the linear scene).

The Poisson ratio is 0: beam theory assumes a uniaxial stress, and a fully clamped face (SOFA's
BoxROI + FixedConstraint) stops the Poisson contraction of the root section, which a ν > 0 solid
feels and a beam does not. At ν = 0.3 that clamp stiffens the converged 3-D solid by 0.95 % against
Timoshenko (Richardson extrapolation of quadratic 30×3×3, 40×4×4 and 60×6×6 meshes: −1.22, −1.12,
−1.04 %), so no mesh gets within 1 % there; at ν = 0 beam theory is the limit the solid converges to.
"""
import time
from pathlib import Path

import numpy as np

import softsim
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.io import VTUSeries, write_vtu
from softsim.material import Material
from softsim.mesh import to_quadratic
from softsim.scene import Scene
from softsim.solver import ImplicitEuler

# ---- scene parameters (SI units)
LENGTH, WIDTH, HEIGHT = 0.10, 0.01, 0.01    # m
CELLS = (10, 1, 1)                          # hexahedral cells along x, y, z (6 tets each)
ORDER = 2                                   # 1: linear tets, 2: quadratic (10-node) tets
YOUNGS_MODULUS = 5e6                        # Pa (stiff rubber: small deflection)
POISSON_RATIO = 0.0                         # see the module docstring
DENSITY = 1100.0                            # kg/m^3
GRAVITY = (0.0, 0.0, -9.81)                 # m/s^2
DT = 0.01                                   # s
RAYLEIGH_MASS, RAYLEIGH_STIFFNESS = 1.0, 0.01


def beam_theory_tip_deflection(length, width, height, youngs_modulus, poisson_ratio, density, g):
    """Tip deflection (m, positive down) of a clamped beam under its own weight.

    Returns (Euler–Bernoulli, Timoshenko) with the rectangular-section shear factor
    κ = 10 (1 + ν) / (12 + 11 ν).
    """
    w = density * g * width * height                     # N/m
    inertia = width * height ** 3 / 12.0                 # m^4
    eb = w * length ** 4 / (8.0 * youngs_modulus * inertia)
    shear_modulus = youngs_modulus / (2.0 * (1.0 + poisson_ratio))
    kappa = 10.0 * (1.0 + poisson_ratio) / (12.0 + 11.0 * poisson_ratio)
    return eb, eb + w * length ** 2 / (2.0 * kappa * shear_modulus * width * height)


def build_scene(cells=CELLS, model="stable_neo_hookean", order=ORDER, poisson_ratio=None):
    """The clamped beam on a box mesh of ``cells`` hexahedral cells (6 tets each), with linear
    (``order=1``) or quadratic (``order=2``, mid-edge nodes added) tetrahedra; ``poisson_ratio``
    defaults to :data:`POISSON_RATIO`."""
    nu = POISSON_RATIO if poisson_ratio is None else poisson_ratio
    mesh = softsim.box_mesh((0.0, -WIDTH / 2, -HEIGHT / 2), (LENGTH, WIDTH / 2, HEIGHT / 2), cells)
    if order == 2:
        mesh = to_quadratic(mesh)
    body = SoftBody(mesh, Material(YOUNGS_MODULUS, nu, DENSITY, model=model), order=order)
    scene = Scene(body, gravity=GRAVITY)
    eps = 1e-6 * LENGTH
    scene.add(FixedBox((-eps, -WIDTH, -HEIGHT), (eps, WIDTH, HEIGHT), name="clamp"))
    return scene


def tip_deflection(scene) -> float:
    """Mean downward displacement of the free end face, m."""
    mesh = scene.body.mesh
    tip = np.isclose(mesh.vertices[:, 0], LENGTH)
    return float(-scene.displacements[tip, 2].mean())


def run(out_dir: Path, steps: int | None = None, progress=None) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = build_scene()
    summary = {"element_order": scene.body.order, "tets": scene.body.n_tets, "vertices": scene.body.n_vertices,
               "dofs": scene.body.n_dofs}
    if steps:
        integrator = ImplicitEuler(scene, DT, rayleigh_mass=RAYLEIGH_MASS, rayleigh_stiffness=RAYLEIGH_STIFFNESS,
                                   newton_iterations=1)
        series = VTUSeries(out_dir, "cantilever_dynamic", kind="dynamic")
        series.write(scene, 0.0, velocities=integrator.velocities)
        bar = progress(total=steps, desc="implicit Euler") if progress else None
        t0 = time.perf_counter()
        for _ in range(steps):
            integrator.step()
            series.write(scene, integrator.time, velocities=integrator.velocities)
            if bar:
                bar.update(1)
                bar.set_postfix(tip_mm=f"{tip_deflection(scene) * 1e3:.4f}")
        if bar:
            bar.close()
        summary.update(dynamic_steps=steps, dynamic_time_s=integrator.time,
                       dynamic_wall_s=time.perf_counter() - t0,
                       dynamic_tip_deflection_mm=tip_deflection(scene) * 1e3, series=str(series.index_path))
    result = scene.solve_static()
    vtu = write_vtu(scene.body, out_dir / "cantilever_static.vtu")
    VTUSeries(out_dir, "cantilever_static", kind="static").write(scene, 1.0)   # the same, as a run-folder series
    eb, timo = beam_theory_tip_deflection(LENGTH, WIDTH, HEIGHT, YOUNGS_MODULUS, POISSON_RATIO, DENSITY,
                                          -GRAVITY[2])
    tip = tip_deflection(scene)
    summary.update(static_newton_iterations=result.iterations, static_residual=result.residual,
                   static_solve_s=result.time, tip_deflection_mm=tip * 1e3,
                   euler_bernoulli_mm=eb * 1e3, timoshenko_mm=timo * 1e3,
                   error_vs_timoshenko_percent=100.0 * (tip / timo - 1.0), static_vtu=str(vtu))
    draw(scene, out_dir / "cantilever.png", tip, timo)
    return summary


def draw(scene, path, tip, timoshenko) -> Path:
    """Side view (from −y, true scale) of the bent beam coloured by displacement, with the rest
    beam's outline and the clamped wall at x = 0."""
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.patches import Rectangle

    mesh, x = scene.body.mesh, scene.body.positions
    faces = mesh.boundary_faces()
    tri = x[faces] * 1e3                                                       # mm
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    front = normal[:, 1] < -1e-12 * np.abs(normal).max()                       # the faces seen from −y
    u = np.linalg.norm(x - mesh.vertices, axis=1)[faces].mean(axis=1) * 1e3
    norm, cmap = Normalize(0.0, float(u.max())), colormaps["viridis"]
    fig = Figure(figsize=(8.0, 2.6), dpi=100, layout="constrained")
    ax = fig.add_subplot()
    rest = mesh.vertices[faces[front]] * 1e3
    ax.add_collection(PolyCollection(rest[:, :, [0, 2]], facecolors="none", edgecolors=(0.5, 0.5, 0.5, 0.6),
                                     linewidths=0.5, linestyles="--"))
    ax.add_collection(PolyCollection(tri[front][:, :, [0, 2]], facecolors=cmap(norm(u[front])),
                                     edgecolors=(0, 0, 0, 0.25), linewidths=0.4))
    ax.add_patch(Rectangle((-6.0, -HEIGHT * 1e3), 6.0, 2 * HEIGHT * 1e3, facecolor="0.75", hatch="///",
                           edgecolor="0.4"))
    ax.set_xlim(-8.0, LENGTH * 1e3 + 4.0)
    ax.set_ylim(-HEIGHT * 1e3 - 1.0, HEIGHT * 1e3)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    ax.set_title(f"cantilever under gravity (true scale, rest outline dashed): tip {tip * 1e3:.3f} mm down, "
                 f"Timoshenko {timoshenko * 1e3:.3f} mm", fontsize=9)
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, label="displacement [mm]", shrink=0.9)
    fig.savefig(path)
    return Path(path)


if __name__ == "__main__":
    from softsim.commands.run import script_main
    script_main(run, "out/cantilever", __doc__)
