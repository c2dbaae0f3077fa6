"""Self-contact in the inchworm's lattice (issue 12): the one-sided 30 mm pull on a fine mesh
(~17k tets) ends with no inverted element and the lattice's holes open (the body's boundary
never touches or crosses itself).

What the inversions were (measured on the 17,042-tet mesh, one-sided pull (l1, 0), loaded 2-core
machine): with the old eyelet spreading (vertices within the radius, linear-field-exact weights;
before commit 036eff5) the smallest det F was 0.118 at 20 mm, and 3 / 4 tets inverted at 25 / 30 mm
(det F down to −0.69), with or without self-contact. They were interior tets of the end blocks
(regions 0 and 2, not the lattice), 2.0–2.7 mm from the pulled cable's anchor points (x = ±51 mm,
anchor radius 7 mm) and its first eyelets: the cable's end load crushing single elements. No pair
of boundary primitives ever came within d̂ (0.127 mm), so it was not struts passing through each
other, and self-contact could not prevent it; a 6 mm eyelet radius (anchors unchanged) gave the
same 3 / 4 inverted tets. With the ball-of-material eyelets (commit 036eff5) the same pull keeps
det F ≥ 0.290 (the worst tet now at the front box's edge, x = 56.5 mm) with self-contact on or
off, and no self-contact pair is active at the end (the holes stay open with a margin above d̂).
Direct 30 mm pull with self-contact: 22 Newton iterations, ~80 s loaded. On the floor
(``FloorInchworm``, fixed boxes, ``self_contact=True``, same mesh) the whole (30, 0) mm gait step
keeps det F ≥ 0.382 (pull), 0.504 (switch), 0.500 (release), the lowest node 0.0998 mm above the
floor (94 s, 43 Newton iterations, 16 s of CCD, loaded).
"""
import numpy as np
import pytest

from softsim.apps.inchworm import Inchworm
from softsim.contact import Contact
from softsim.mesh.tetmesh import signed_volumes
from softsim.units import MM

pytestmark = pytest.mark.slow     # a 17k-tet robot with self-contact: ~2 min on the shared 2-core machine

#: Smallest det F accepted at the end of the pull (measured 0.290; the old eyelets gave −0.69).
MIN_VOLUME_RATIO = 0.15


@pytest.fixture(scope="module")
def pulled():
    robot = Inchworm(target_tets=20000, warm_start=False)
    contact = robot.scene.add(Contact([], self_contact=True))
    robot.reset()
    robot.cables[0].set_shortening(30 * MM)
    robot.cables[1].set_shortening(0.0)
    result = robot.scene.solve_static("one-sided 30 mm pull: ")
    return robot, contact, result


def test_the_one_sided_30_mm_pull_on_a_fine_mesh_inverts_no_element(pulled):
    robot, _, result = pulled
    assert result.converged and robot.mesh.n_tets > 15000
    assert robot.cables[0].shortening == pytest.approx(30 * MM)
    tets = robot.mesh.tets[:, :4]
    ratio = signed_volumes(robot.body.positions, tets) / signed_volumes(robot.mesh.vertices, tets)
    worst = int(np.argmin(ratio))
    assert ratio.min() > MIN_VOLUME_RATIO, (
        f"{int(np.sum(ratio <= 0))} inverted tets; smallest det F {ratio.min():.3f} in region "
        f"{int(robot.mesh.regions[worst])} at {np.round(robot.mesh.vertices[tets[worst]].mean(axis=0) / MM, 1)} mm")


def test_the_lattice_does_not_pass_through_itself(pulled):
    import ipctk

    robot, contact, _ = pulled
    x = robot.body.positions
    assert contact.is_valid(x)
    surface = np.ascontiguousarray(x[contact.surface.vertices])     # no obstacles: the collision mesh is the surface
    assert not ipctk.has_intersections(contact.ipc, surface)
    assert contact.minimum_distance(x) > 0
