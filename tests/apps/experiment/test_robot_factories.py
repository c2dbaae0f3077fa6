"""The floor robots are one ``[robot] factory`` setting away, and the report says which robot ran.

(Building and stepping the floor robot through its factory: ``tests/apps/test_robot.py``; its
collection's resume: ``test_kill_resume_floor.py``.)
"""
import pytest

from softsim.apps.experiment import robots
from softsim.apps.experiment.config import load_config, parse_config
from softsim.apps.experiment.plan import step_time_s
from softsim.apps.experiment.report import _robot_text, robot_model
from softsim.errors import ConfigError


def test_the_floor_robots_are_registered_and_valid_in_a_config():
    assert {"inchworm", "inchworm-floor", "inchworm-floor-friction", "fake"} <= set(robots.ROBOT_FACTORIES)
    for name in ("inchworm-floor", "inchworm-floor-friction"):
        config = parse_config(f"[experiment]\nbase = 'quick'\n[robot]\nfactory = '{name}'\n"
                              "params = {floor = {warm_start = true, mu_down = 0.8}}\n")
        assert config.robot.factory == name and name in robots.WORKER_MEMORY_BYTES


def test_the_presets_run_the_robot_on_its_floor_and_the_quick_one_compares_it_with_the_robot_without():
    for preset in ("quick", "paper"):
        assert load_config(preset).robot.factory == "inchworm-floor"
    comparison = load_config("quick").comparison
    assert comparison.enabled and comparison.factory == "inchworm"
    assert not load_config("paper").comparison.enabled


@pytest.mark.parametrize("params, message", [
    ({"gravity": False}, "always has gravity"),
    ({"warm_start": True}, "params.floor.warm_start"),
    ({"floor": {"contact_mode": "friction"}}, "contact_mode is set by the factory"),
    ({"floor": {"magnets": 1}}, r"unknown floor params \['magnets'\].*valid floor params: mu_down"),
    ({"floor": {"mu_up": -1.0}}, "bad floor params .*mu_up must be >= 0"),
    ({"floor": 3}, "must be a table of FloorParams fields"),
    ({"stiffness": 3}, r"unknown inchworm params \['stiffness'\].*element_order, floor"),
])
def test_bad_floor_robot_settings_are_refused_by_name_before_anything_is_built(params, message):
    with pytest.raises(ConfigError, match=message):
        robots.make_robot({"factory": "inchworm-floor", "target_tets": 600, "params": params})


def test_describe_robot_says_floor_contact_mode_and_gravity_of_every_factory():
    floor = robots.describe_robot({"factory": "inchworm-floor", "target_tets": 600, "params": {}})
    assert (floor["floor"], floor["contact_mode"], floor["gravity"], floor["target_tets"]) == \
        (True, "fixed-box", True, 600)
    legs = robots.describe_robot({"factory": "inchworm-floor-friction", "params": {"floor": {"mu_down": 0.7}}})
    assert (legs["contact_mode"], legs["gravity"]) == ("friction", True) and "mu 0.7 down" in legs["model"]
    bare = robots.describe_robot({"factory": "inchworm", "target_tets": 3000, "params": {"element_order": 2}})
    assert (bare["floor"], bare["contact_mode"], bare["gravity"], bare["element_order"]) == (False, None, False, 2)
    assert robots.describe_robot({"factory": "fake"})["gravity"] is None


def test_the_report_names_the_robot_that_ran_and_its_mesh():
    settings = {"factory": "inchworm-floor-friction", "target_tets": 600, "mode": "quasi-static", "params": {}}
    mesh = {"n_tets": 2076, "n_vertices": 561, "sha256": "c5c6dbce", "file": "inchworm_600.vtu", "source": "shipped"}
    model = robot_model(settings, [{"mesh": mesh}, {"mesh": mesh}, {}])
    assert model["factory"] == "inchworm-floor-friction" and model["contact_mode"] == "friction"
    assert model["gravity"] is True and model["mesh_tets"] == [2076] and model["mode"] == "quasi-static"
    text = _robot_text(settings, model)
    assert text == "on the floor z = 0, contact mode `friction`, gravity on, ~600 tetrahedra, quasi-static"
    bare = {"factory": "inchworm", "target_tets": 3000, "mode": "quasi-static", "params": {}}
    assert _robot_text(bare, robot_model(bare)).startswith("no floor, no gravity")
    assert _robot_text({"factory": "fake"}, robot_model({"factory": "fake"})) == "analytic stand-in, no FEM"


def test_the_collection_estimate_knows_the_floor_step_is_slower():
    bare = step_time_s({"factory": "inchworm", "target_tets": 3000})
    floor = step_time_s({"factory": "inchworm-floor", "target_tets": 3000})
    assert floor == pytest.approx(robots.RELATIVE_STEP_TIME["inchworm-floor"] * bare) and floor > 1.5 * bare
    assert step_time_s({"factory": "inchworm-floor-friction", "target_tets": 3000}) == pytest.approx(18.6 * bare)
