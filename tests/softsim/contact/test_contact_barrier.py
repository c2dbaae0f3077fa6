"""The IPC contact barrier (softsim.contact.Contact): intersection-free by construction (checked
after every accepted step with an independent brute-force distance), resting contact carries the
weight, CCD caps steps, clear errors, documented defaults."""
import numpy as np
import pytest

from softsim import Material, PointLoad, Scene, SoftBody, box_mesh
from softsim.contact import (Contact, Friction, IntersectionError, MeshObstacle, Plane,
                             default_activation_distance, default_stiffness)
from softsim.mesh import TetMesh
from softsim.solver import ImplicitEuler

G = 9.81


# ---------------------------------------------------------------------------- brute force, numpy only
def _segment_distances(P0, P1, Q0, Q1):
    """Distances between every segment P0P1 (k) and every segment Q0Q1 (l): (k, l) (Ericson 5.1.9,
    with the parallel case handled by clamping)."""
    d1 = (P1 - P0)[:, None]
    d2 = (Q1 - Q0)[None]
    r = P0[:, None] - Q0[None]
    a = np.sum(d1 * d1, -1)
    e = np.sum(d2 * d2, -1)
    f = np.sum(d2 * r, -1)
    c = np.sum(d1 * r, -1)
    b = np.sum(d1 * d2, -1)
    den = a * e - b * b
    s = np.where(den > 1e-30 * a * e, np.clip((b * f - c * e) / np.where(den > 0, den, 1), 0, 1), 0.0)
    t = (b * s + f) / e
    s = np.where(t < 0, np.clip(-c / a, 0, 1), np.where(t > 1, np.clip((b - c) / a, 0, 1), s))
    t = np.clip(t, 0, 1)
    diff = P0[:, None] + s[..., None] * d1 - Q0[None] - t[..., None] * d2
    return np.linalg.norm(diff, axis=-1)


def _point_triangle_distances(P, A, B, C):
    """Distances from every point (k) to every triangle (t): (k, t)."""
    n = np.cross(B - A, C - A)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    w = P[:, None] - A[None]
    h = np.sum(w * n[None], -1)
    proj = P[:, None] - h[..., None] * n[None]
    inside = np.ones(h.shape, bool)
    for U, V in ((A, B), (B, C), (C, A)):
        inside &= np.sum(np.cross(V - U, proj - U[None]) * n[None], -1) >= 0
    edge = np.full(h.shape, np.inf)
    for U, V in ((A, B), (B, C), (C, A)):
        e = V - U
        t = np.clip(np.sum((P[:, None] - U[None]) * e[None], -1) / np.sum(e * e, -1)[None], 0, 1)
        edge = np.minimum(edge, np.linalg.norm(P[:, None] - U[None] - t[..., None] * e[None], axis=-1))
    return np.where(inside, np.abs(h), edge)


def _segments_cross_triangles(P0, P1, A, B, C):
    """Whether any segment (k) passes through any triangle (t) (Möller–Trumbore)."""
    d = (P1 - P0)[:, None]
    e1, e2 = (B - A)[None], (C - A)[None]
    p = np.cross(d, e2)
    det = np.sum(e1 * p, -1)
    ok = np.abs(det) > 1e-30
    inv = np.where(ok, 1.0 / np.where(ok, det, 1), 0)
    s = P0[:, None] - A[None]
    u = np.sum(s * p, -1) * inv
    q = np.cross(s, e1)
    v = np.sum(d * q, -1) * inv
    t = np.sum(e2 * q, -1) * inv
    return bool(np.any(ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= 1)))


def _edges(faces):
    return np.unique(np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)


def separation(xa, fa, xb, fb):
    """Smallest distance between two triangle surfaces (vertices, faces), 0 if they intersect."""
    ea, eb = _edges(fa), _edges(fb)
    if (_segments_cross_triangles(xa[ea[:, 0]], xa[ea[:, 1]], *(xb[fb[:, i]] for i in range(3))) or
            _segments_cross_triangles(xb[eb[:, 0]], xb[eb[:, 1]], *(xa[fa[:, i]] for i in range(3)))):
        return 0.0
    va, vb = np.unique(fa), np.unique(fb)
    return float(min(_point_triangle_distances(xa[va], *(xb[fb[:, i]] for i in range(3))).min(),
                     _point_triangle_distances(xb[vb], *(xa[fa[:, i]] for i in range(3))).min(),
                     _segment_distances(xa[ea[:, 0]], xa[ea[:, 1]], xb[eb[:, 0]], xb[eb[:, 1]]).min()))


def test_the_brute_force_distance_is_right_on_known_configurations():
    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    f = np.array([[0, 1, 2]])
    assert separation(tri, f, tri + [0.2, 0.2, 0.3], f) == pytest.approx(0.3)           # face over face
    assert separation(tri, f, tri + [2.0, 0, 0], f) == pytest.approx(1.0)               # vertex to vertex
    crossing = np.array([[0.2, 0.2, -1], [0.3, 0.2, 1], [0.25, 0.9, 1.0]])
    assert separation(tri, f, crossing, f) == 0.0                                        # pierced
    skew = np.array([[0.5, -1, 0.4], [0.5, 2, 0.4], [0.5, 2, 3.0]])
    assert separation(tri, f, skew, f) == pytest.approx(0.4)                              # edge over face


# ---------------------------------------------------------------------------- scenes
def _cube(lo, edge, cells=2, E=1e5, rho=1000.0):
    mesh = box_mesh(lo, np.asarray(lo) + edge, (cells,) * 3)
    return SoftBody(mesh, Material(E, 0.45, rho))


def _ridge(height, name="ridge"):
    """A 20 mm long box turned 45° about x so that one edge points up at z = height, y = 0."""
    box = MeshObstacle.box((-0.01, -0.004, -0.004), (0.01, 0.004, 0.004))
    c, s = np.cos(np.pi / 4), np.sin(np.pi / 4)
    R = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    v = box.vertices @ R.T
    return MeshObstacle(v + [0, 0, height - v[:, 2].max()], box.faces, name)


def test_a_cube_dropped_on_a_ridge_and_the_floor_never_interpenetrates():
    """Every accepted implicit-Euler step: brute-force distance to the ridge > 0 and every vertex
    above the floor, while the cube lands on the ridge's edge (edge–edge and vertex–face pairs)."""
    ridge = _ridge(0.006)
    body = _cube((-0.004, -0.003, 0.0075), 0.008)
    scene = Scene(body, gravity=(0.0, 0.0, -G))
    contact = scene.add(Contact([Plane(name="floor"), ridge], activation_distance=1e-4))
    integrator = ImplicitEuler(scene, 2e-3, newton_iterations=20, tolerance=1e-6)
    faces = contact.surface.faces
    touched = False
    for _ in range(30):
        integrator.step()
        x = body.positions
        xs = x[contact.surface.vertices]
        d = separation(xs, faces, ridge.vertices, ridge.faces)
        assert d > 0, f"the cube intersects the ridge at t = {integrator.time:.3f} s"
        assert x[:, 2].min() > 0
        touched |= d < contact.activation_distance
    assert touched, "the cube never reached the ridge: the test checked nothing"
    assert contact.stats["ccd_calls"] > 0


def test_self_contact_keeps_two_parts_of_one_body_apart():
    """A block falls onto another block of the same body lying on the floor: the two shells never
    intersect (brute force after every step) and end up touching within d̂."""
    a = box_mesh((0, 0, 1e-4), (0.01, 0.01, 0.005), (2, 2, 1))
    b = box_mesh((0.002, 0.002, 0.007), (0.008, 0.008, 0.011), (1, 1, 1))
    mesh = TetMesh.from_arrays(np.vstack([a.vertices, b.vertices]), np.vstack([a.tets, b.tets + a.n_vertices]))
    body = SoftBody(mesh, Material(1e5, 0.45, 1000.0))
    scene = Scene(body, gravity=(0.0, 0.0, -G))
    contact = scene.add(Contact([Plane(name="floor")], self_contact=True, activation_distance=1e-4))
    integrator = ImplicitEuler(scene, 2e-3, newton_iterations=20, tolerance=1e-6)
    faces = mesh.boundary_faces()
    lower = np.all(faces < a.n_vertices, axis=1)
    gaps = []
    for _ in range(40):
        integrator.step()
        x = body.positions
        gaps.append(separation(x, faces[lower], x, faces[~lower]))
        assert gaps[-1] > 0, f"the blocks intersect at t = {integrator.time:.3f} s"
        assert x[:, 2].min() > 0
    assert min(gaps) < contact.activation_distance, "the upper block never landed"


def test_resting_contact_carries_the_weight_and_does_not_slide():
    """A block settled on the floor carries exactly its weight (1e-3); pushed sideways by 0.3 of
    μ m g it does not slide (moves less than the slip threshold ε), and the floor's friction
    balances the push."""
    body = _cube((0, 0, 5e-5), 0.01)
    scene = Scene(body, gravity=(0.0, 0.0, -G))
    contact = scene.add(Contact([Plane(name="floor")], activation_distance=1e-4))
    friction = scene.add(Friction(contact, mu=0.6))
    assert scene.solve_static().converged
    weight = float(body.masses.sum()) * G
    assert contact.total_force(body.positions) == pytest.approx([0, 0, weight], rel=1e-3, abs=1e-3 * weight)
    before = body.positions.copy()
    per_vertex = 0.3 * 0.6 * weight / body.n_vertices
    scene.add(PointLoad(np.arange(body.n_vertices), (per_vertex, 0.0, 0.0)))
    assert scene.solve_static().converged
    x = body.positions
    assert np.abs(x[:, :2] - before[:, :2]).max() < friction.slip_displacement
    assert friction.friction_forces(x).sum(axis=0)[0] == pytest.approx(-0.3 * 0.6 * weight, rel=1e-3)
    assert contact.total_force(x)[2] == pytest.approx(weight, rel=1e-3)


def test_ccd_caps_a_step_that_would_cross_the_floor():
    body = _cube((0, 0, 1e-3), 0.01)
    scene = Scene(body)
    contact = scene.add(Contact([Plane(name="floor")], activation_distance=1e-4))
    x = body.positions
    dx = np.zeros_like(x)
    dx[:, 2] = -2e-3                                     # would put the bottom 1 mm under the floor
    alpha = contact.max_step(x, dx)
    assert alpha == pytest.approx(0.8 * 0.5)             # 0.8 of the time of impact 0.5
    assert contact.is_valid(x + alpha * dx) and not contact.is_valid(x + dx)
    assert contact.max_step(x, -dx) == 1.0               # moving away is never capped


def test_a_body_that_starts_under_the_floor_is_refused_with_a_clear_error():
    body = _cube((0, 0, -1e-3), 0.01)
    scene = Scene(body, gravity=(0.0, 0.0, -G))
    scene.add(Contact([Plane(name="floor")]))
    with pytest.raises(IntersectionError, match="behind the plane 'floor'"):
        scene.static_solver.newton.minimize()


def test_defaults_follow_the_documented_rule():
    body = _cube((0, 0, 1e-3), 0.01, E=2e5)
    contact = Scene(body).add(Contact([Plane()]))
    diagonal = np.sqrt(3) * 0.01
    assert contact.activation_distance == pytest.approx(1e-3 * diagonal) == default_activation_distance(body.mesh)
    f = body.mesh.boundary_faces()
    X = body.mesh.vertices
    mean_edge = np.linalg.norm(X[f] - X[np.roll(f, 1, axis=1)], axis=2).mean()
    assert contact.stiffness == pytest.approx(2e5 * mean_edge * 1e-3 * diagonal)
    assert default_stiffness(body, contact.activation_distance) == contact.stiffness
    set_by_hand = Scene(_cube((0, 0, 1e-3), 0.01)).add(Contact([Plane()], activation_distance=2e-4, stiffness=3.0))
    assert (set_by_hand.activation_distance, set_by_hand.stiffness) == (2e-4, 3.0)


def test_contact_without_obstacles_is_refused_on_a_single_body():
    # (a scene of several bodies needs none: the bodies keep off each other, test_multibody_contact.py)
    with pytest.raises(ValueError, match="at least one obstacle"):
        Scene(_cube((0, 0, 1e-3), 0.01)).add(Contact())


@pytest.mark.parametrize("kwargs, message", [
    ({"obstacles": [Plane(), Plane()]}, "distinct names"),
    ({"obstacles": [Plane()], "activation_distance": -1.0}, "activation_distance must be a positive"),
    ({"obstacles": ["floor"]}, "must be softsim.contact.Plane or MeshObstacle"),
])
def test_bad_contact_settings_are_refused(kwargs, message):
    with pytest.raises((ValueError, TypeError), match=message):
        Contact(**kwargs)


def test_obstacles_from_a_box_and_from_an_stl_file(tmp_path):
    import trimesh
    box = MeshObstacle.box((0, 0, 0), (0.01, 0.02, 0.03))
    assert len(box.faces) == 12
    tm = trimesh.Trimesh(box.vertices * 1e3, box.faces)
    assert tm.is_watertight and tm.volume == pytest.approx(0.01 * 0.02 * 0.03 * 1e9)   # outward, closed
    path = tmp_path / "block.stl"
    tm.export(path)
    loaded = MeshObstacle.from_file(path)             # CAD millimetres → metres
    assert loaded.name == "block" and np.allclose(np.sort(loaded.vertices, axis=0), np.sort(box.vertices, axis=0))
    with pytest.raises(ValueError, match="normal must not be zero"):
        Plane(normal=(0, 0, 0))


def test_self_contact_solves_give_the_same_bits_every_time():
    """Two blocks of one body pressed into each other's activation distance: the same static solve,
    four times, has the same residual history to the last bit (ipctk's parallel collision
    build and sums differ from run to run with more than one thread)."""
    from softsim.constraints import FixedBox
    a = box_mesh((0, 0, 0), (0.02, 0.02, 0.01), (2, 2, 1))
    b = box_mesh((0.002, 0.003, 0.0112), (0.018, 0.017, 0.02), (2, 2, 1))
    mesh = TetMesh.from_arrays(np.vstack([a.vertices, b.vertices]), np.vstack([a.tets, b.tets + a.n_vertices]),
                               np.r_[np.zeros(a.n_tets, int), np.ones(b.n_tets, int)])
    histories = set()
    for _ in range(4):
        scene = Scene(SoftBody(mesh, Material(1e5, 0.4, 1070.0)))
        scene.add(Contact(self_contact=True, activation_distance=2e-3, stiffness=5.0))
        scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
        x = scene.body.rest_positions + 2e-4 * np.random.default_rng(5).standard_normal(mesh.vertices.shape)
        scene.body.positions = x
        newton = scene.static_solver.newton
        newton.max_iterations = 6
        try:
            history = newton.minimize().residual_history
        except Exception as exc:   # six iterations may not converge: the history is what is compared
            history = exc.residual_history
        histories.add(tuple(history))
    assert len(histories) == 1
