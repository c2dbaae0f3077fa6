"""The cantilever scene's default (quadratic tets, 10×1×1 cells) is within 1 % of Timoshenko's
beam theory, as `softsim run scenes/cantilever.py` prints, and its dynamic run settles towards
the static deflection."""
import importlib.util
from pathlib import Path

import pytest

SCENE = Path(__file__).resolve().parents[2] / "scenes" / "cantilever.py"


@pytest.fixture(scope="module")
def cantilever():
    spec = importlib.util.spec_from_file_location("scene_cantilever", SCENE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_default_scene_is_quadratic_and_within_one_percent_of_timoshenko(cantilever, tmp_path):
    summary = cantilever.run(tmp_path, steps=3)
    assert summary["element_order"] == 2 and summary["dofs"] < 1000      # a coarse mesh
    assert abs(summary["error_vs_timoshenko_percent"]) < 1.0, summary
    assert summary["tip_deflection_mm"] > summary["euler_bernoulli_mm"]  # shear deflection is in it
    assert 0 < summary["dynamic_tip_deflection_mm"] < 2.5 * summary["tip_deflection_mm"]
    assert Path(summary["static_vtu"]).is_file() and Path(summary["series"]).is_file()
    assert (tmp_path / "cantilever.png").stat().st_size > 0
    from softsim.io import read_run_folder
    run = read_run_folder(tmp_path)
    assert run.kinds == {"cantilever_static": "static", "cantilever_dynamic": "dynamic"}
    assert run.times["cantilever_static"] == [1.0] and run.times["cantilever_dynamic"] == [0.0, 0.01, 0.02, 0.03]


def test_linear_tets_on_the_same_cells_lock(cantilever):
    """Linear tets on the default's cells are far too stiff: the reason the default is quadratic."""
    scene = cantilever.build_scene(order=1)
    assert scene.solve_static().converged
    _, timo = cantilever.beam_theory_tip_deflection(cantilever.LENGTH, cantilever.WIDTH, cantilever.HEIGHT,
                                                    cantilever.YOUNGS_MODULUS, cantilever.POISSON_RATIO,
                                                    cantilever.DENSITY, -cantilever.GRAVITY[2])
    assert cantilever.tip_deflection(scene) < 0.5 * timo
