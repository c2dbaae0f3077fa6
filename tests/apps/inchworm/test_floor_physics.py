"""The inchworm on its floor obeys the physics it models (issue 26's verification), in both leg modes:

- no vertex goes below the floor z = 0 in any phase of any gait step (a brute-force check of
  every vertex after the settle and after every phase of a few random pulls);
- the gait is mirror symmetric: the shipped mesh is exactly symmetric about y = 0
  (:mod:`softsim.mesh.symmetry`: one half meshed and reflected), so equal pulls walk straight and
  (l1, l2) and (l2, l1) are mirror images of each other, the whole body vertex for vertex, to the
  solver's tolerance;
- static equilibrium on the floor: at the end of every solved phase the floor's total normal
  force (the barrier's force, ``Contact.total_force``: −∂E/∂x of its floor term) carries the
  robot's weight less the vertical pull of the cables and the fixed boxes' reactions, to 1e-3;
  a fixed box holds its sole at the height it stands at on the floor (the floor pushes on the
  held sole as much as on the settled one), so at rest the floor carries the whole weight.

The robots are the shipped 2,076-tet inchworm (``target_tets=600``, the smallest shipped mesh)
without warm start. A step costs 0.3-4 s; the module 27 s on the shared 2-core machine.
"""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from softsim.apps.inchworm.body import cable_path_mm
from softsim.apps.inchworm.floor import FloorInchworm, FloorParams
from softsim.units import MM

GRAVITY = 9.81                      # m/s² (the robot's gravity is (0, 0, −9.81))
MODES = ("fixed-box", "friction")
#: Random pulls (mm) of the below-the-floor and equilibrium checks: three gait steps in a row.
PULLS_MM = np.random.default_rng(26).uniform(0.0, 30.0, size=(3, 2)).round(2)


def _balance(robot):
    """Vertical forces on the body now, N: ``weight``, ``floor`` (the barrier's normal force),
    ``cables`` (their net vertical pull, −T ∂L/∂z summed: zero for a cable whose both ends are
    in the body, as the inchworm's are), ``boxes`` (the enabled fixed boxes' reaction: minus
    every other force on their vertices) and ``free`` (what is left on the free vertices, the
    equilibrium's residual)."""
    body, x = robot.body, robot.body.positions
    n = body.n_vertices
    weight = GRAVITY * body.body_force_masses.sum()
    contact = robot.contact.contact_forces(x)
    cables = np.zeros((n, 3))
    for cable in robot.cables:
        dofs, g = cable.measure_gradient(x)
        np.add.at(cables.ravel(), dofs, -cable.tension * np.asarray(g))
    force = -body.elastic_gradient() + contact + cables
    force[:, 2] -= GRAVITY * body.body_force_masses
    fixed = np.zeros(n, dtype=bool)
    for box in (robot.front, robot.rear):
        if box.enabled:
            fixed[box.vertices] = True
    settled = robot.contact.contact_forces(robot._settled)[:, 2]
    # friction acts in the floor's plane: no vertical part
    return {"weight": weight, "floor": contact[:, 2].sum(), "cables": cables[:, 2].sum(),
            "boxes": -force[fixed, 2].sum(), "free": force[~fixed, 2].sum(),
            "held_sole": contact[fixed, 2].sum(), "held_sole_settled": settled[fixed].sum()}


@pytest.fixture(scope="module", params=MODES)
def robot(request):
    return FloorInchworm(floor=FloorParams(contact_mode=request.param), target_tets=600)


@pytest.fixture(scope="module")
def walked(robot):
    """The robot settled at the origin, then three random gait steps, with every vertex's
    position after each phase and the vertical balance at the end of every solve."""
    robot.reset()
    balances = [("settle", _balance(robot))]
    solve = robot._solve

    def probed(phase, info, options=None):
        result = solve(phase, info, options)
        balances.append((phase, _balance(robot)))
        return result

    robot._solve = probed
    try:
        frames = [("settle", robot.body.positions)]
        robot.pulls = []            # each step's pull record (its lagged solves)
        for l1, l2 in PULLS_MM:
            result = robot.step(l1 * MM, l2 * MM, record=True)
            frames += [(f"({l1}, {l2}) {phase}", x) for phase, x in result.info["frames"].items()]
            robot.pulls.append(((l1, l2), result.info["phases"]["pull"]))
    finally:
        del robot._solve
    return robot, frames, balances


def test_a_walking_pull_keeps_its_relagged_solves(walked):
    """Every re-lagged pull solve of the walk converges (none is dropped, ``lag_failed``), and
    the lagged iterations stop because the friction bounds settled (``lag_tolerance``) or their
    count ran out. Before: with the boxes the re-lag started slid back along the floor (a held
    foot cannot slide: a residual of 1 off); with the friction legs the line search cut every
    step to 1/256 (the cables' second-order drift priced by the l1 merit: the Maratos effect,
    now met by the line search's second-order correction); both failed in 12 iterations."""
    robot = walked[0]
    f = robot.floor_params
    for pull, record in robot.pulls:
        assert not record.get("lag_failed"), f"pull {pull} mm: the re-lagged solve was dropped"
        assert record["lagged_iterations"] == f.lagged_iterations or record["lag_change"] <= f.lag_tolerance, \
            f"pull {pull} mm: {record}"


def test_no_vertex_goes_below_the_floor_in_any_phase_of_any_step(walked):
    """The barrier keeps every boundary vertex at a strictly positive distance from the floor
    (the line search never crosses it: CCD), so no vertex, inside or on the boundary, is below
    z = 0 — and the body stands on the floor (a vertex within the barrier's reach d̂)."""
    robot, frames, _ = walked
    dhat = robot.contact.activation_distance
    assert len(frames) == 1 + 4 * len(PULLS_MM)
    for where, x in frames:
        assert x[:, 2].min() > 0.0, f"{where}: vertex {int(np.argmin(x[:, 2]))} at z = {x[:, 2].min() / MM:.3g} mm"
        assert x[:, 2].min() < dhat, f"{where}: the body is not standing on the floor"


def test_the_floor_carries_the_weight_at_the_end_of_every_phase(walked):
    """Σ floor normal force + net vertical cable pull + box reactions = weight, to 1e-3 of the
    weight, after the settle and every solved phase (measured: 2e-5 at worst). With the friction
    legs there are no boxes: the floor alone carries the weight. A fixed box sets its sole down
    flat at the height where it stands settled on the floor (``FloorInchworm._set_down``), so the
    floor pushes on the held sole exactly as on the settled one (to 1e-9 of the weight), and at
    rest — the settle and every release — the box carries nothing: the floor carries the weight
    (measured: 1e-5 of it). In the pull and the switch the box holds its sole flat against the
    cables' bending moment, pulling down on it by 0.6-1.7 weights (measured) while the sliding
    foot's heel presses on the floor: the fixed boxes' grip, which a friction leg does not have.
    (Their ``fix_front`` switches the boxes without a solve; nothing is checked there.)"""
    robot, _, balances = walked
    mode = robot.floor_params.contact_mode
    solved = {"settle", "pull", "switch", "release"} | ({"fix_front"} if mode == "friction" else set())
    assert {phase for phase, _ in balances} == solved
    for phase, b in balances:
        w = b["weight"]
        assert 0.5 < w < 1.5, f"weight {w:.3g} N"          # the 2,076-tet robot: 0.876 N (89 g)
        assert abs(b["cables"]) < 1e-9 * w, f"{phase}: the cables pull the body by {b['cables']:.3g} N"
        assert abs(b["floor"] + b["cables"] + b["boxes"] - w) < 1e-3 * w, (phase, b)
        if mode == "friction":
            assert b["boxes"] == 0.0 and abs(b["floor"] - w) < 1e-3 * w, (phase, b)
        else:
            assert b["floor"] > 0.1 * w, f"{phase}: the floor carries {b['floor'] / w:.1%} of the weight"
            assert abs(b["held_sole"] - b["held_sole_settled"]) < 1e-9 * w, (phase, b)
            if phase in ("settle", "release"):
                assert abs(b["boxes"]) < 1e-3 * w and abs(b["floor"] - w) < 1e-3 * w, (phase, b)


def _mirror_index(mesh):
    """For every vertex, the index of its mirror image across y = 0 (the mesh must be exactly
    symmetric: every mirrored rest vertex is a vertex, to 1e-12 m)."""
    X = mesh.vertices
    distance, index = cKDTree(X).query(X * [1.0, -1.0, 1.0])
    assert distance.max() < 1e-12, f"the mesh is not mirror symmetric: {distance.max():.3g} m off"
    return index


def _walk_from_rest(robot, l1_mm, l2_mm):
    robot.reset()
    before = robot.state()
    result = robot.step(l1_mm * MM, l2_mm * MM)
    return result.state - before, robot.body.positions


#: How far (m, rad) two solves that should be mirror images may differ. The robot is exactly
#: symmetric, so the mirrored solves take the same Newton path and differ only by the order in
#: which they sum the same forces (a mirrored vertex has another index): measured on the 2,076-tet
#: robot, the body 1.6e-13 mm (fixed boxes) and 4.8e-11 mm (friction legs) off its mirror image,
#: Δy2 of equal pulls 5e-15 / 5e-13 mm, Δθ 5e-14 / 7e-13 deg. The bounds leave room for two
#: solves that stop at different iterates below the solver's tolerance (relative residual 1e-6),
#: and are still 1e4 times below the drift of a mesh that is not symmetric (0.01-1 mm).
MIRROR_POSITION_M = 1e-6 * MM
MIRROR_HEADING_RAD = np.radians(1e-6)


def test_the_robot_is_mirror_symmetric_about_y_0(robot):
    """Mesh, fixed boxes and cables: the left cable is the right one mirrored."""
    index = _mirror_index(robot.mesh)
    assert np.array_equal(index[index], np.arange(robot.mesh.n_vertices))
    for box in (robot.front, robot.rear):
        assert set(index[box.vertices]) == set(box.vertices), box.name
    body = robot.params.body
    np.testing.assert_array_equal(cable_path_mm(body, "left"), cable_path_mm(body, "right") * [1.0, -1.0, 1.0])


def test_equal_pulls_walk_straight(robot):
    d, _ = _walk_from_rest(robot, 15.0, 15.0)
    assert d[0] > 5 * MM, f"stride {d[0] / MM:.3f} mm"
    assert abs(d[1]) < MIRROR_POSITION_M, f"sideways {d[1] / MM:.3g} mm"
    assert abs(d[2]) < MIRROR_HEADING_RAD, f"turn {np.degrees(d[2]):.3g} deg"


def test_swapped_pulls_are_mirror_images(robot):
    index = _mirror_index(robot.mesh)
    d, x = _walk_from_rest(robot, 12.0, 24.0)
    e, y = _walk_from_rest(robot, 24.0, 12.0)
    assert abs(d[2]) > np.radians(1.0), f"an unequal pull turns: {np.degrees(d[2]):.3g} deg"
    assert abs(d[0] - e[0]) < MIRROR_POSITION_M and abs(d[1] + e[1]) < MIRROR_POSITION_M, (d, e)
    assert abs(d[2] + e[2]) < MIRROR_HEADING_RAD, (np.degrees(d[2]), np.degrees(e[2]))
    off = np.abs(y[index] * [1.0, -1.0, 1.0] - x).max()
    assert off < MIRROR_POSITION_M, f"the mirrored body is {off / MM:.3g} mm off"
