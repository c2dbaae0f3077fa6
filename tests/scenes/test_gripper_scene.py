"""The gripper scene: three soft fingers close on a soft cylinder and lift it by friction,
intersection-free after every step (brute force), the object rising with the base."""
import numpy as np
import pytest

from _scene_loader import load
from softsim.multibody import points_in_tets


def overlapping_vertices(scene) -> int:
    """Every vertex of every body against every element of every other body (no bounding boxes)."""
    x, bodies = scene.body.positions, scene.bodies
    count = 0
    for i in range(len(bodies)):
        for j, b in enumerate(bodies):
            if i != j:
                xi, xj = x[scene.body.vertex_slice(i)], x[scene.body.vertex_slice(j)]
                count += int(points_in_tets(xi, xj, b.mesh.corner_tets).sum())
    return count


@pytest.mark.slow
def test_the_gripper_lifts_the_object_with_its_base_without_interpenetration():
    gripper = load("gripper")
    setup = gripper.build_scene(slip_displacement=1e-5)
    checked = []

    def check(phase, step, setup, result):
        assert overlapping_vertices(setup["scene"]) == 0, f"step {step} ({phase})"
        checked.append(step)

    lift = 3e-3
    plan = [("settle", 3), ("close", 8), ("hold", 2), ("lift", 8)]
    rows, phases = gripper.simulate(setup, 0.01, plan, lift, check)
    assert checked == list(range(1, 22))
    table = np.array(rows)
    assert phases["settle"]["grasp_force_N"] == [0.0, 0.0, 0.0]          # not touching before the close
    assert min(phases["hold"]["grasp_force_N"]) > 0.1                     # every finger grips
    assert phases["lift"]["base_rise_mm"] == pytest.approx(3.0, abs=1e-9)
    # the object rises with the base: over the lift, by the base's rise (it does not slip out)
    assert phases["lift"]["object_rise_in_lift_mm"] == pytest.approx(3.0, rel=0.1)
    lifting = table[-8:]
    assert np.all(np.diff(lifting[:, 3]) > 0), "the object's height rises at every lift step"
    # off the floor, the fingers carry its weight (contact + friction), to the dynamics' accelerations
    weight = setup["object"].masses.sum() * 9.81
    assert phases["lift"]["fingers_up_on_object_N"] == pytest.approx(weight, rel=0.1)
    assert setup["object"].positions[:, 2].min() > gripper.DHAT                   # off the floor
