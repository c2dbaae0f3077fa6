"""The fixed-box gait on the floor is a function of the pull (l1, l2) alone, as the paper's model
is (issue 26): a box grips a fixed patch of the foot's surface, its sole, and sets it down flat
in the shape it has standing settled on the floor (``FloorInchworm._set_down``); the foot that is
not held slides without friction. So every step ends in the settled shape, moved rigidly in the
floor's plane, and ten identical steps walk identically, whatever came before them.

(Before: the rear box clamped the bottom 2 mm of the rear foot where it stood, pitched 17°
heel-down, so the body stayed bent and ten (18, 27) mm steps turned 16.9 ... 86.6°.)

The robot is the shipped 2,076-tet inchworm (``target_tets=600``) without warm start: a step
costs 0.6-1 s, the module ~20 s on the shared 2-core machine.
"""
import numpy as np
import pytest

from softsim.apps.inchworm.body import InchwormBodyParams, make_inchworm_mesh, quadratic_inchworm_mesh, sole_vertices
from softsim.apps.inchworm.floor import FloorInchworm, FloorParams
from softsim.apps.inchworm.pose import rigid_fit
from softsim.units import MM

#: How far (m, rad) two solutions of the same step may differ: the solver's tolerance (relative
#: residual 1e-6) lets two solves stop at different iterates; identical steps take identical
#: Newton paths in a rotated frame, so they agree far closer (measured on the 2,076-tet robot:
#: 2e-16 m and 2e-15 rad, round-off).
SAME_STEP = np.array([1e-6 * MM, 1e-6 * MM, np.radians(1e-6)])
#: How far the body may be from the settled shape after a step (measured: 3e-17 to 2e-16 m).
SETTLED_SHAPE_M = 1e-6 * MM


@pytest.fixture(scope="module")
def robot():
    return FloorInchworm(floor=FloorParams(contact_mode="fixed-box"), target_tets=600)


def _step(robot, l1_mm, l2_mm):
    """``(motion, shape error)``: the step's (Δy1, Δy2, Δθ) in the frame of the body at its start
    (m, m, rad), and the largest distance (m) of a vertex from the best rigid image of the
    settled body afterwards."""
    before = robot.state()
    after = robot.step(l1_mm * MM, l2_mm * MM).state
    c, s = np.cos(before[2]), np.sin(before[2])
    d = after[:2] - before[:2]
    turn = (after[2] - before[2] + np.pi) % (2 * np.pi) - np.pi
    x, settled = robot.body.positions, robot._settled
    R, t = rigid_fit(settled, x)
    error = float(np.linalg.norm(x - (settled @ R.T + t), axis=1).max())
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], turn]), error


def test_ten_identical_steps_walk_identically_and_end_in_the_settled_shape(robot):
    robot.reset()
    steps, errors = zip(*(_step(robot, 18.0, 27.0) for _ in range(10)))
    steps = np.array(steps)
    assert steps[0, 0] > 10 * MM and np.degrees(steps[0, 2]) > 10.0, steps[0]   # it walks and turns
    spread = np.abs(steps - steps[0]).max(axis=0)
    assert np.all(spread <= SAME_STEP), f"steps differ by {spread / [MM, MM, np.radians(1)]} (mm, mm, deg)"
    assert max(errors) < SETTLED_SHAPE_M, f"{max(errors) / MM:.3g} mm from the settled shape"


def test_a_step_does_not_remember_the_step_before(robot):
    """(18, 27) mm from rest and after a (25, 5) mm step walk the same; (10, 10) mm after an
    unequal step still walks straight (with friction on the sliding foot it turned 0.14°)."""
    robot.reset()
    first, _ = _step(robot, 18.0, 27.0)
    _step(robot, 25.0, 5.0)
    again, _ = _step(robot, 18.0, 27.0)
    assert np.all(np.abs(again - first) <= SAME_STEP), (first, again)
    straight, _ = _step(robot, 10.0, 10.0)
    assert abs(straight[1]) < SAME_STEP[0] and abs(straight[2]) < SAME_STEP[2], straight


def test_after_every_phase_the_held_sole_is_flat_in_its_settled_shape(robot):
    """Whatever the pull does to the rear foot (it pitches heel-down), at the switch the rear box
    holds the rear sole in its settled shape, moved rigidly in the floor's plane."""
    robot.reset()
    result = robot.step(18.0 * MM, 27.0 * MM, record=True)
    v = robot.rear.vertices
    settled = robot._settled[v]
    for phase in ("switch", "release"):
        x = result.info["frames"][phase][v]
        R, t = rigid_fit(settled, x)
        assert np.abs(x - (settled @ R.T + t)).max() < 1e-12, phase
        assert abs(R[2, 2] - 1.0) < 1e-12 and abs(t[2]) < 1e-12, (phase, R, t)   # a yaw and a slide


def _on_patch(mesh, foot, end_mm):
    """The nodes on the bottom face z = 0 beyond the block's end (x ≥ end for the front foot, x ≤
    end for the rear one)."""
    x = mesh.vertices / MM
    beyond = x[:, 0] >= end_mm if foot == "front" else x[:, 0] <= end_mm
    return np.flatnonzero((np.abs(x[:, 2]) < 1e-9) & beyond)


def test_a_box_grips_the_same_patch_of_surface_on_every_mesh():
    """The sole is the bottom face of the end block (18 × 36 mm): every node on that face and no
    other, on any mesh, linear or quadratic. The meshes do not follow the block's end (x = ±42
    mm) with their edges, so the triangles wholly inside the patch cover it but for the strip of
    triangles that cross that line (as the material regions, labelled by tet centroid, end there
    to within an element); the quadratic mesh's sole holds the linear one and the mid-edge nodes
    of its edges (and those of the crossing edges whose middle is on the patch)."""
    body = InchwormBodyParams()
    for target in (600, 3000):
        linear = make_inchworm_mesh(target_tets=target)
        quadratic = quadratic_inchworm_mesh(linear)
        faces = linear.boundary_faces()
        x = linear.vertices / MM
        for foot, end in (("front", body.front_start_x_mm), ("rear", body.rear_end_x_mm)):
            v = sole_vertices(linear, foot=foot)
            assert np.array_equal(v, _on_patch(linear, foot, end)), (target, foot)
            inside = faces[np.isin(faces, v).all(axis=1)]
            p = x[inside]
            area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
            bottom = faces[(np.abs(x[faces, 2]) < 1e-9).all(axis=1)]
            crossing = bottom[np.isin(bottom, v).any(axis=1) & ~np.isin(bottom, v).all(axis=1)]
            strip = np.ptp(x[crossing, 0], axis=1).max()       # how far those triangles reach along x
            assert 18.0 * 36.0 - strip * 36.0 <= area <= 18.0 * 36.0 + 1e-9, (target, foot, area, strip)
            q = sole_vertices(quadratic, foot=foot)
            assert np.array_equal(q, _on_patch(quadratic, foot, end)), (target, foot)
            six = quadratic.boundary_faces_quadratic()        # corners a, b, c; then (a,b), (b,c), (c,a)
            inner = np.isin(six[:, [[0, 1], [1, 2], [2, 0]]], v).all(axis=2)   # edges with both ends on the sole
            assert set(v) | set(six[:, 3:][inner]) <= set(q), (target, foot)
