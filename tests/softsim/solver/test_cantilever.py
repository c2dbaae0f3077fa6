"""Cantilever under its own weight against beam theory (Timoshenko, small deflection).

Linear tets are too stiff in bending on coarse meshes; the error must shrink under refinement and
fall below 3 % on a refined mesh (ν = 0, so the 3-D solid matches the uniaxial beam assumption).
"""
import pytest

from _solver_helpers import cantilever, timoshenko_tip_deflection, tip_deflection


def relative_error(cells):
    scene = cantilever(cells)
    result = scene.solve_static()
    assert result.converged
    return tip_deflection(scene) / timoshenko_tip_deflection() - 1.0


def test_error_shrinks_under_refinement():
    errors = [relative_error(c) for c in [(20, 2, 2), (40, 4, 4), (60, 6, 6)]]
    assert all(e < 0 for e in errors)                     # too stiff, as linear tets are
    assert abs(errors[1]) < 0.6 * abs(errors[0]) and abs(errors[2]) < 0.6 * abs(errors[1]), errors
    assert abs(errors[2]) < 0.12, errors


@pytest.mark.slow
def test_refined_mesh_within_three_percent_of_timoshenko():
    assert abs(relative_error((120, 12, 12))) < 0.03      # 103,680 tets
