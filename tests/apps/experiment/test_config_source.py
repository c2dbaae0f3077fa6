"""The report and ``summary.json`` name the configuration without naming the machine: a shipped
preset by its path inside the package (``softsim/configs/quick.toml``), the user's file as typed."""
import json

from softsim.apps.experiment.config import load_config, portable_source, preset_path


def test_a_preset_is_recorded_by_its_path_in_the_package_and_a_users_file_as_typed(tmp_path):
    assert load_config("paper").source == str(preset_path("paper"))   # read from the installed file
    assert portable_source(load_config("paper").source) == "softsim/configs/paper.toml"
    assert portable_source(str(preset_path("quick"))) == "softsim/configs/quick.toml"
    assert portable_source("my/run.toml") == "my/run.toml"
    assert portable_source(str(tmp_path / "quick.toml")) == str(tmp_path / "quick.toml")   # not the preset


def test_report_and_summary_of_a_preset_run_name_no_absolute_path(tmp_path):
    from softsim.apps.experiment.pipeline import run_experiment

    config = load_config("quick").replace(
        robot={"factory": "fake"}, measurement={"enabled": False}, figures={"enabled": False},
        control={"enabled": False}, comparison={"enabled": False}, evaluation={"baselines": ["tree"]},
        collection={"train_random": 1, "train_map_tracking": 0, "train_steps": 30, "test_steps": [10],
                    "workers": 1, "progress": False},
        learning={"passes": 2, "improved": False, "convergence": False})
    installed = str(preset_path("quick"))
    assert config.source == installed
    run_experiment(config, tmp_path / "out", log=lambda *_: None)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["config_source"] == "softsim/configs/quick.toml"
    report = (tmp_path / "out" / "report.md").read_text()
    assert "Configuration: `softsim/configs/quick.toml`" in report
    assert installed not in report and installed not in (tmp_path / "out" / "summary.json").read_text()
    # the trajectories' files are named relative to the run folder, not by this machine's paths
    assert str(tmp_path) not in (tmp_path / "out" / "summary.json").read_text()
