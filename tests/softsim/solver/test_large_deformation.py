"""Large deformation with the stable neo-Hookean model: a block squashed to half its height in one
solve (the prescribed jump inverts the top layer at the start) and a bar twisted by half a turn in
45° increments converge without NaN, and end un-inverted and physically plausible."""
import numpy as np

import softsim
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.material import Material
from softsim.scene import Scene

SILICONE = Material(1e5, 0.45, 1070.0)


def test_block_compressed_to_half_height():
    h = 0.01
    body = SoftBody(softsim.box_mesh((0, 0, 0), (h, h, h), (4, 4, 4)), SILICONE)
    scene = Scene(body)
    scene.add(FixedBox((-1, -1, -1e-9), (1, 1, 1e-9), name="floor"))
    platen = scene.add(FixedBox((-1, -1, h - 1e-9), (1, 1, 1), name="platen"))
    target = body.positions[platen.vertices]
    target[:, 2] = 0.5 * h
    platen.set_targets(target)
    result = scene.solve_static()
    x = body.positions
    assert result.converged and np.all(np.isfinite(x))
    assert body.element_determinants().min() > 0           # nothing left inverted
    assert np.allclose(x[platen.vertices], target)
    mid = np.isclose(body.rest_positions[:, 2], 0.5 * h)     # the middle layer bulges out
    assert np.ptp(x[mid, 0]) > 1.1 * h
    volume_ratio = np.sum(body.element_determinants() * body.rest_volumes) / h ** 3
    assert 0.7 < volume_ratio < 1.0      # far less volume loss than the 50 % height loss (ν = 0.45)


def test_bar_twisted_half_a_turn():
    length, side = 0.05, 0.01
    body = SoftBody(softsim.box_mesh((0, -side / 2, -side / 2), (length, side / 2, side / 2), (20, 4, 4)), SILICONE)
    scene = Scene(body)
    scene.add(FixedBox((-1, -1, -1), (1e-9, 1, 1), name="root"))
    end = scene.add(FixedBox((length - 1e-9, -1, -1), (1, 1, 1), name="end"))
    X = body.positions[end.vertices]
    for angle in np.radians([45, 90, 135, 180]):  # rotate the end in quarter-turn halves
        c, s = np.cos(angle), np.sin(angle)
        end.set_targets(np.column_stack([X[:, 0], c * X[:, 1] - s * X[:, 2], s * X[:, 1] + c * X[:, 2]]))
        result = scene.solve_static()
        assert result.converged and np.all(np.isfinite(body.positions))
    x = body.positions
    assert body.element_determinants().min() > 0
    # the twist angle grows along the bar: about a quarter turn at mid-length
    R = body.rest_positions
    corner = np.flatnonzero(np.isclose(R[:, 0], length / 2) & np.isclose(R[:, 1], side / 2) & np.isclose(R[:, 2], side / 2))
    angle = np.degrees(np.arctan2(x[corner, 2], x[corner, 1]) - np.arctan2(R[corner, 2], R[corner, 1])) % 360
    assert 75 < float(angle[0]) < 105, angle
