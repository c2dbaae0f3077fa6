"""Hertz contact (softsim.contact.Contact on a Plane): a soft hemisphere pressed onto the rigid,
frictionless floor by an approach δ carries F = (4/3) E* √R δ^{3/2}, E* = E / (1 − ν²), over a
contact patch of radius a = √(R δ).

Set-up: a hemisphere of radius R = 10 mm (E = 100 kPa, ν = 0.4, stable neo-Hookean), dome down,
its pole d̂ above the floor; the flat top is a fixed region moved down by d̂ + δ (quasi-static,
one static solve per δ, warm-started from the last). The floor's force on the body is the
barrier's (``Contact.total_force``). The surface mesh is graded: spacing h_pole at the pole
growing linearly to h_equator at the equator, so the contact patch is resolved by several
elements across its radius; TetGen fills the inside (its radius-edge bound grades the tets from
the fine patch to the coarse top).

What bounds the accuracy, and the tolerances:

- **The barrier gap.** d̂ = 1 µm = 1e-4 R, 1/200 of the smallest δ: the patch stops between 0 and
  d̂ above the floor (the approach is δ to within 0.5 %), and the barrier already pushes on the
  ring within d̂ outside it: F is 1.3 % higher than with d̂/4 at δ/R = 2 % (slow test: < 2 %).
- **The discretised patch.** a = √(R δ) = 1.4–2 mm is 7–10 pole spacings on the default mesh
  (h_pole = 0.2 mm): the measured patch (the vertices within d̂ of the floor) lies within one
  spacing of a.
- **The linear tets' stiffness.** Displacement-based linear tets are too stiff (energy upper
  bound; ν = 0.4 adds some volumetric locking), and this dominates.
- **The finite body.** Hertz's δ is the approach of points far away in a half-space; here the
  clamp is R from the patch, which stiffens the response by a term growing with a/R, so over
  δ/R = 2–4 % the force grows a little faster than δ^{3/2} (fine mesh: F/F_Hertz ≈ 1.12 + 0.53 a/R,
  a local exponent ≈ 1.5 + 0.04).

Measured F / F_Hertz (`press(**DEFAULT_MESH)` and `press(**FINE_MESH)`; loaded 2-core machine):

  | mesh (h_pole, h_equator, ∛(max tet volume)) | tets | δ/R = 2 % | 3 % | 4 % | exponent | time |
  |---|---|---|---|---|---|---|
  | default: 0.02 R, 0.2 R, 0.15 R | 4,169 | 1.300 | 1.297 | 1.314 | 1.514 | 34–54 s loaded (21 s wall at light load) |
  | slow: 0.01 R, 0.1 R, 0.08 R | 19,700 | 1.193 | 1.211 | 1.224 | 1.538 | 94 s loaded |

  Patch radius (default mesh): 1.25 / 1.59 / 1.97 mm against a = 1.41 / 1.73 / 2.00 mm; the pole
  stops 0.12–0.24 µm above the floor. Tolerances: the default mesh's force within [1.0, 1.4]
  F_Hertz; with refinement at least 0.05 closer and below 1.27 (slow test); the fitted exponent
  within 1.5 ± 0.06 (a penalty-like barrier whose gap were comparable to δ, or a patch that did
  not grow, gives an exponent far from 1.5: a fixed patch gives 1); d̂ four times smaller lowers
  F by less than 2 % (slow test).
"""
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from softsim import Material, Scene, SoftBody
from softsim.constraints.fixed import FixedRegion
from softsim.contact import Contact, Plane
from softsim.mesh.tetrahedralize import tetrahedralize

RADIUS = 0.01                     # m
YOUNGS_MODULUS, POISSON_RATIO = 1e5, 0.4
EFFECTIVE_MODULUS = YOUNGS_MODULUS / (1 - POISSON_RATIO ** 2)   # E* against a rigid floor, Pa
ACTIVATION_DISTANCE = 1e-6        # d̂, m (1e-4 R)
RELATIVE_APPROACHES = (0.02, 0.03, 0.04)    # δ / R
DEFAULT_MESH = dict(pole_spacing=0.02 * RADIUS, equator_spacing=0.2 * RADIUS, max_volume=(0.15 * RADIUS) ** 3)
FINE_MESH = dict(pole_spacing=0.01 * RADIUS, equator_spacing=0.1 * RADIUS, max_volume=(0.08 * RADIUS) ** 3)


def hertz_force(approach, radius=RADIUS, effective_modulus=EFFECTIVE_MODULUS):
    """F = (4/3) E* √R δ^{3/2}, N (sphere of radius R on a rigid flat, approach δ in m)."""
    return 4.0 / 3.0 * effective_modulus * np.sqrt(radius) * approach ** 1.5


def hemisphere_surface(radius, pole_spacing, equator_spacing, seed=0):
    """Closed surface of a hemisphere, dome down with its pole at the origin and its flat face at
    z = radius: rings of points every h(s) of arc length s from the pole, h growing linearly from
    ``pole_spacing`` to ``equator_spacing``; the convex hull triangulates them (the flat face's
    triangles span the equator ring). Returns (vertices (n, 3) m, faces (f, 3), outward)."""
    rng = np.random.default_rng(seed)
    quarter = 0.5 * np.pi * radius
    points, s = [np.zeros((1, 3))], 0.0
    while s < quarter:
        h = pole_spacing + (equator_spacing - pole_spacing) * s / quarter
        s = quarter if s + 1.5 * h > quarter else s + h
        theta = s / radius
        ring = radius * np.sin(theta)
        n = max(6, int(round(2 * np.pi * ring / h)))
        phi = 2 * np.pi * (np.arange(n) + rng.random()) / n
        points.append(np.c_[ring * np.cos(phi), ring * np.sin(phi), np.full(n, radius * (1 - np.cos(theta)))])
    vertices = np.vstack(points)
    vertices[np.isclose(vertices[:, 2], radius), 2] = radius         # the equator exactly in the top plane
    faces = ConvexHull(vertices).simplices.copy()
    normals = np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]], vertices[faces[:, 2]] - vertices[faces[:, 0]])
    inward = np.sum(normals * (vertices[faces].mean(axis=1) - vertices.mean(axis=0)), axis=1) < 0
    faces[inward] = faces[inward][:, ::-1]
    return vertices, faces


def press(pole_spacing, equator_spacing, max_volume, relative_approaches=RELATIVE_APPROACHES,
          activation_distance=ACTIVATION_DISTANCE):
    """Press the hemisphere (pole d̂ above the floor) by each δ = (δ/R)·R in turn; per δ: the floor's
    force F_z (N), the lowest vertex's height (m) and the patch radius (m, the farthest boundary
    vertex from the axis within d̂ of the floor). Also returns the mesh."""
    vertices, faces = hemisphere_surface(RADIUS, pole_spacing, equator_spacing)
    gap = activation_distance
    mesh = tetrahedralize((vertices + [0, 0, gap], faces), max_volume=max_volume)
    body = SoftBody(mesh, Material(YOUNGS_MODULUS, POISSON_RATIO, 1000.0))
    scene = Scene(body)
    top = RADIUS + gap
    clamp = scene.add(FixedRegion(box=((-1, -1, top - 1e-9), (1, 1, 1)), name="flat top"))
    contact = scene.add(Contact([Plane(name="floor")], activation_distance=activation_distance))
    rest = body.rest_positions[clamp.vertices]
    rows = []
    for relative in relative_approaches:
        approach = relative * RADIUS
        clamp.set_targets(rest - [0.0, 0.0, gap + approach])
        assert scene.solve_static().converged
        x = body.positions
        surface = x[contact.surface.vertices]
        touching = surface[:, 2] < activation_distance
        rows.append({"approach": approach, "force": float(contact.total_force(x)[2]), "lowest": float(x[:, 2].min()),
                     "patch_radius": float(np.hypot(surface[touching, 0], surface[touching, 1]).max())})
    return mesh, rows


@pytest.fixture(scope="module")
def pressed():
    return press(**DEFAULT_MESH)


def test_the_hemisphere_mesh_is_closed_and_graded_towards_the_pole():
    vertices, faces = hemisphere_surface(RADIUS, **{k: DEFAULT_MESH[k] for k in ("pole_spacing", "equator_spacing")})
    import trimesh
    surface = trimesh.Trimesh(vertices, faces)
    assert surface.is_watertight and surface.volume == pytest.approx(2 / 3 * np.pi * RADIUS ** 3, rel=0.01)
    edges = surface.edges_unique_length
    z = vertices[surface.edges_unique][:, :, 2]
    near_pole = np.all(z < 0.005 * RADIUS, axis=1)
    near_equator = np.all(z > 0.7 * RADIUS, axis=1) & np.any(z < RADIUS, axis=1)   # on the dome, not the top
    assert edges[near_pole].max() < 2 * DEFAULT_MESH["pole_spacing"]
    assert edges[near_equator].mean() > 0.5 * DEFAULT_MESH["equator_spacing"]


def test_the_floor_force_is_hertz_within_the_linear_tets_stiffness(pressed):
    _, rows = pressed
    for r in rows:
        ratio = r["force"] / hertz_force(r["approach"])
        assert 1.0 < ratio < 1.4, f"δ/R = {r['approach'] / RADIUS:.2f}: F / F_Hertz = {ratio:.3f}"


def test_the_force_grows_as_the_approach_to_the_three_halves(pressed):
    _, rows = pressed
    approach = np.array([r["approach"] for r in rows])
    force = np.array([r["force"] for r in rows])
    exponent = np.polyfit(np.log(approach), np.log(force), 1)[0]
    assert exponent == pytest.approx(1.5, abs=0.06)


def test_the_contact_patch_has_the_hertz_radius(pressed):
    """a = √(R δ), to within one surface spacing at the patch's edge."""
    _, rows = pressed
    p = DEFAULT_MESH
    for r in rows:
        a = np.sqrt(RADIUS * r["approach"])
        spacing = p["pole_spacing"] + (p["equator_spacing"] - p["pole_spacing"]) * a / (0.5 * np.pi * RADIUS)
        assert abs(r["patch_radius"] - a) < spacing, f"patch {r['patch_radius'] * 1e3:.3f} mm vs a {a * 1e3:.3f} mm"


def test_the_barrier_gap_is_small_against_the_approach(pressed):
    """Nothing below the floor, and the pole stops within d̂ (≤ 1/200 of δ) of it: the approach is
    the prescribed one to 0.5 %."""
    _, rows = pressed
    for r in rows:
        assert 0.0 < r["lowest"] < ACTIVATION_DISTANCE < 0.006 * r["approach"]     # d̂ = δ/200 at the smallest δ


@pytest.mark.slow
def test_refinement_brings_the_force_closer_to_hertz(pressed):
    """The linear tets' excess stiffness shrinks with the mesh: ~20k tets are within 27 % of Hertz and
    at least 0.05 closer than the default ~4k (measured 1.30 → 1.19 at δ/R = 2 %, 1.31 → 1.22 at
    4 %); the exponent stays 1.5 (measured 1.538)."""
    _, coarse = pressed
    _, fine = press(**FINE_MESH)
    for c, f in zip(coarse, fine):
        ratio_coarse, ratio_fine = (r["force"] / hertz_force(r["approach"]) for r in (c, f))
        assert 1.0 < ratio_fine < 1.27 and ratio_fine < ratio_coarse - 0.05
    exponent = np.polyfit(np.log([r["approach"] for r in fine]), np.log([r["force"] for r in fine]), 1)[0]
    assert exponent == pytest.approx(1.5, abs=0.06)


@pytest.mark.slow
def test_the_force_does_not_depend_on_the_barrier_once_its_gap_is_small(pressed):
    """d̂ four times smaller (0.25 µm) lowers F slightly (the barrier acts a little before contact:
    the patch's gaps, up to d̂, and the ring within d̂ outside it), by less than 2 % (measured 1.3 %
    at δ/R = 2 %): the force is the elastic body's, not the barrier's."""
    _, rows = pressed
    _, tight = press(**DEFAULT_MESH, relative_approaches=RELATIVE_APPROACHES[:1],
                     activation_distance=0.25 * ACTIVATION_DISTANCE)
    assert 0.0 < 1.0 - tight[0]["force"] / rows[0]["force"] < 0.02
    assert 0.0 < tight[0]["lowest"] < 0.25 * ACTIVATION_DISTANCE
