"""Gravity and point loads: energy −f·x, and load stepping from no load (a new force is ramped
from zero on its first solve, from the last converged value after ``set``)."""
import numpy as np
import pytest

import softsim
from softsim.body import SoftBody
from softsim.forces import Gravity, PointLoad
from softsim.material import Material


@pytest.fixture(scope="module")
def body():
    return SoftBody(softsim.box_mesh((0, 0, 0), (0.02, 0.01, 0.01), (2, 1, 1)), Material(1e5, 0.3, 1000.0))


def _force(term, x):
    dofs, grad = term.gradient(x)
    f = np.zeros(x.size)
    f[dofs] = -grad
    return f


@pytest.mark.parametrize("make", [lambda b: Gravity((0.0, -9.81, 0.0)),
                                  lambda b: PointLoad([0, 3], (0.0, 0.0, -0.5))], ids=["gravity", "point_load"])
def test_a_new_load_is_ramped_from_zero(body, make):
    term = make(body)
    term.attach(body)
    x = body.rest_positions + 0.001
    full_f, full_e = _force(term, x), term.energy(x)
    assert np.any(full_f) and full_e != 0.0
    for s in (1.0 / 128, 0.5, 1.0):
        term.set_load_fraction(s)
        assert np.allclose(_force(term, x), s * full_f, rtol=1e-14, atol=0.0)
        assert term.energy(x) == pytest.approx(s * full_e, rel=1e-14)
    term.set_load_fraction(0.0)
    assert not np.any(_force(term, x)) and term.energy(x) == 0.0


def test_after_a_commit_the_ramp_starts_from_the_converged_load(body):
    g = Gravity((0.0, 0.0, -10.0))
    g.attach(body)
    g.commit()                       # as after a converged solve
    g.set((0.0, 0.0, -20.0))
    g.set_load_fraction(0.25)
    assert np.allclose(g.acceleration, (0.0, 0.0, -12.5))
    p = PointLoad([1], (1.0, 0.0, 0.0))
    p.attach(body)
    p.commit()
    p.set((3.0, 0.0, 0.0))
    p.set_load_fraction(0.5)
    assert np.allclose(p.force, [[2.0, 0.0, 0.0]])


def test_bad_load_input_is_rejected_with_a_clear_error():
    with pytest.raises(ValueError, match="gravity acceleration must be 3 finite numbers"):
        Gravity((0.0, -9.81))
    with pytest.raises(ValueError, match="gravity acceleration"):
        Gravity((0.0, np.nan, 0.0))
    with pytest.raises(ValueError, match=r"force must be \(3,\) or \(2, 3\) N"):
        PointLoad([0, 1], np.ones((3, 3)))
