"""The experiment configuration: presets, documented keys, and rejection of anything else."""
import pytest

from softsim.errors import ConfigError
from softsim.apps.experiment.config import (PRESETS, SECTIONS, ExperimentConfig, dump_toml, load_config,
                                       parse_config)


@pytest.mark.parametrize("name", PRESETS)
def test_presets_load_and_round_trip_through_toml(name):
    config = load_config(name)
    assert config.experiment.name == name
    assert parse_config(dump_toml(config)).to_dict() == config.to_dict()


def test_paper_preset_has_the_papers_scale():
    c = load_config("paper")
    assert (c.collection.train_random, c.collection.train_map_tracking, c.collection.train_steps) == (4, 4, 4000)
    assert c.collection.test_steps == [80, 141, 619, 7649]
    assert c.learning.passes == 300
    n_axis = round((c.learning.lattice_high - c.learning.lattice_low) / c.learning.lattice_spacing) + 1
    assert n_axis ** 3 == 4913


def test_quick_preset_is_smaller_than_paper():
    q, p = load_config("quick"), load_config("paper")
    assert q.collection.train_steps < p.collection.train_steps
    assert sum(q.collection.test_steps) < sum(p.collection.test_steps)


def test_unknown_key_is_rejected_listing_the_valid_keys():
    with pytest.raises(ConfigError) as err:
        parse_config("[collection]\ntrain_stepz = 10\n")
    message = str(err.value)
    assert "train_stepz" in message
    for key in ("train_steps", "test_steps", "workers", "chunk_steps"):
        assert key in message


def test_unknown_table_is_rejected_listing_the_valid_tables():
    with pytest.raises(ConfigError) as err:
        parse_config("[learnin]\npasses = 3\n")
    assert all(name in str(err.value) for name in SECTIONS)


@pytest.mark.parametrize("text, fragment", [
    ("[learning]\npasses = 'many'\n", "integer"),
    ("[learning]\npasses = 2.5\n", "integer"),
    ("[figures]\nenabled = 1\n", "true or false"),
    ("[collection]\nstart_pose = [0.0, 1.0]\n", "3 entries"),
    ("[collection]\ntest_steps = [10, 'x']\n", "integer"),
    ("[robot]\nparams = 3\n", "table"),
    ("[robot]\nfactory = 'sofa'\n", "valid factories"),
    ("[learning]\nestimator_b = 0.8\n", "-1/ts < b < 0"),
    ("[evaluation]\nbaselines = ['tree', 'forest']\n", "valid baselines"),
    ("[experiment]\nbase = 'huge'\n", "valid presets"),
    ("[collection]\ntrain_random = 0\ntrain_map_tracking = 0\n", "at least one training"),
    ("robot = 3\n", "must be a table"),
    ("[collection]\non_failure = 'ignore'\n", "valid: error, truncate"),
    ("[collection\n", "invalid TOML"),
])
def test_malformed_values_raise_config_error(text, fragment):
    with pytest.raises(ConfigError, match=None) as err:
        parse_config(text)
    assert fragment in str(err.value)


def test_a_file_overrides_its_base_preset_key_by_key(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("[experiment]\nbase = 'quick'\nseed = 7\n[robot]\nfactory = 'fake'\n")
    mine, quick = load_config(path), load_config("quick")
    assert mine.experiment.seed == 7 and mine.robot.factory == "fake"
    assert mine.collection == quick.collection and mine.learning == quick.learning


def test_without_base_missing_keys_take_the_paper_defaults():
    assert parse_config("[experiment]\nname = 'x'\n").collection == ExperimentConfig().collection


def test_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="neither a preset"):
        load_config(tmp_path / "nope.toml")


def test_replace_validates_keys():
    config = load_config("quick")
    assert config.replace(collection={"workers": 1}).collection.workers == 1
    with pytest.raises(ConfigError, match="valid keys"):
        config.replace(collection={"worker": 1})


@pytest.mark.parametrize("table, key, value, message", [
    ("measurement", "history", 1.0, "history must be in"),
    ("measurement", "sensor_position_mm", -0.5, "sensor_position_mm must be >= 0"),
    ("learning", "improved_lattice_spacing", 0.7, "improved_lattice_spacing"),
    ("learning", "improved_ridges", [], "improved_ridges"),
    ("learning", "validation_fraction", 0.6, "validation_fraction"),
    ("evaluation", "dl_factor", 0.9, "dl_factor"),
])
def test_issue14_keys_are_validated(table, key, value, message):
    from softsim.apps.experiment.config import load_config
    from softsim.errors import ConfigError

    with pytest.raises(ConfigError, match=message):
        load_config("quick").replace(**{table: {key: value}})


def test_the_presets_collect_through_the_motion_capture_measurement_model():
    from softsim.apps.experiment.config import load_config
    from softsim.apps.experiment.plan import trajectory_plan

    for preset in ("quick", "paper"):
        config = load_config(preset)
        settings = config.measurement.model_settings()
        assert settings["sensor_position_mm"] == 0.5 and settings["sensor_angle_deg"] == 0.5
        assert all(s.measurement == settings for s in trajectory_plan(config)["train"])
        off = config.replace(measurement={"enabled": False})
        assert all(s.measurement == {} for s in trajectory_plan(off)["test"])


@pytest.mark.parametrize("key, value, message", [
    ("path", "nowhere.csv", "neither circle nor line nor an existing points file"),
    ("grid", 1, "grid must be 0"),
    ("grid", 0, "no candidate inputs"),        # with samples = 0 below
    ("horizon", 6, "horizon must be in 1..5"),
    ("spacing_mm", 0.0, "spacing_mm must be > 0"),
    ("baseline", "gpr_fast", "baseline = 'gpr_fast'"),
    ("dl_factor", 0.5, "dl_factor must be >= 1"),
    ("steps", -1, "steps must be >= 0"),
])
def test_control_keys_are_validated(key, value, message):
    extra = {"samples": 0} if key == "grid" and value == 0 else {}
    with pytest.raises(ConfigError, match=message):
        load_config("quick").replace(control={key: value, **extra})


def test_both_presets_run_the_control_stage_the_paper_one_at_softsim_controls_size():
    quick, paper = load_config("quick").control, load_config("paper").control
    assert quick.enabled and paper.enabled and quick.baseline == paper.baseline == "best"
    assert (paper.grid, paper.samples, paper.radius_mm, paper.spacing_mm) == (11, 80, 100.0, 10.0)
    assert quick.grid ** 2 + quick.samples < paper.grid ** 2 + paper.samples
    assert load_config("quick").replace(control={"baseline": "gpr"}).control.baseline == "gpr"


def test_a_robot_named_on_the_command_line_drops_the_presets_params_for_another_robot():
    quick = load_config("quick")
    assert quick.robot.params == {"floor": {"warm_start": True}}
    fake = quick.with_robot("fake")
    assert fake.robot.factory == "fake" and fake.robot.params == {} and fake.comparison.enabled
    no_floor = quick.with_robot("inchworm")     # the comparison would compare the robot with itself
    assert no_floor.robot.params == {} and not no_floor.comparison.enabled
    assert quick.with_robot("inchworm-floor") is quick


def test_a_file_naming_another_robot_than_its_base_does_not_inherit_the_bases_params():
    mine = parse_config("[experiment]\nbase = 'quick'\n[robot]\nfactory = 'fake'\n")
    assert mine.robot.params == {}
    kept = parse_config("[experiment]\nbase = 'quick'\n[robot]\ntarget_tets = 600\n")
    assert kept.robot.params == {"floor": {"warm_start": True}}
    assert load_config("quick").replace(robot={"factory": "fake"}).robot.params == {}
