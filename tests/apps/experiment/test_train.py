"""One place builds the DL estimator from a configuration: the pipeline, ``softsim train`` and
``softsim evaluate`` train the same model from the same configuration (here with a 0-20 mm input
range, where hard-coded 0-30 mm bounds used to creep in)."""
import csv
import json

import numpy as np
import pytest

from softsim.cli import main
from softsim.apps.experiment.config import load_config, parse_config
from softsim.apps.experiment.train import make_dl_estimator

CONFIG_0_20 = """
[experiment]
base = "quick"
name = "range-0-20"
seed = 2
[robot]
factory = "fake"
[comparison]
enabled = false
[collection]
train_random = 1
train_map_tracking = 1
train_steps = 50
test_steps = [20]
input_low_mm = 0.0
input_high_mm = 20.0
chunk_steps = 25
workers = 1
progress = false
[learning]
lattice_spacing = 0.3
passes = 4
[evaluation]
baselines = ["tree"]
[figures]
enabled = false
"""


def test_the_estimator_takes_every_learning_setting_and_the_configs_input_range():
    config = parse_config(CONFIG_0_20).replace(learning={"eta": 0.45, "alpha": 0.5, "combination": "sum"})
    params = make_dl_estimator(config).get_params()
    assert params["input_low"] == [0.0, 0.0, -180.0] and params["input_high"] == [20.0, 20.0, 180.0]
    assert (params["passes"], params["lattice_spacing"], params["width"], params["alpha"], params["combine"]) == \
        (4, 0.3, 0.45, 0.5, "sum")
    paper = make_dl_estimator(load_config("paper")).get_params()
    assert paper["width"] is None and paper["passes"] == 300 and paper["input_high"] == [30.0, 30.0, 180.0]


@pytest.fixture(scope="module")
def run_0_20(tmp_path_factory):
    root = tmp_path_factory.mktemp("range")
    config = root / "range.toml"
    config.write_text(CONFIG_0_20)
    assert main(["experiment", "--config", str(config), "--out", str(root / "out")]) == 0
    return root, config


def _dl_column(path):
    with open(path, newline="") as fh:
        return [(r["trajectory"], r["state"], float(r["DL"])) for r in csv.DictReader(fh)]


def test_pipeline_train_command_and_evaluate_command_give_the_same_model(run_0_20, capsys):
    from learning.model import load_model

    root, config = run_0_20
    out = root / "out"
    piped = load_model(out / "model.npz")
    assert piped.input_normalizer.low.tolist() == [0.0, 0.0, -180.0]
    assert piped.input_normalizer.high.tolist() == [20.0, 20.0, 180.0]

    assert main(["train", "--data", str(out / "data" / "train"), "--out", str(root / "trained.npz"),
                 "--config", str(config), "--view", "truth"]) == 0   # model.npz: the clean regime
    trained = load_model(root / "trained.npz")
    assert trained.input_normalizer == piped.input_normalizer
    assert trained.lattice == piped.lattice
    assert np.array_equal(trained.weights, piped.weights)

    assert main(["evaluate", "--train", str(out / "data" / "train"), "--test", str(out / "data" / "test"),
                 "--config", str(config), "--baselines", "none", "--out", str(root / "eval"),
                 "--view", "truth"]) == 0
    assert _dl_column(root / "eval" / "table1.csv") == _dl_column(out / "table1.csv")
    capsys.readouterr()
    # the measured record gives the realistic regime's model
    assert main(["train", "--data", str(out / "data" / "train"), "--out", str(root / "measured.npz"),
                 "--config", str(config)]) == 0
    assert np.array_equal(load_model(root / "measured.npz").weights, load_model(out / "model_realistic.npz").weights)
    capsys.readouterr()


def test_train_input_range_option_overrides_the_config(run_0_20, capsys):
    from learning.model import load_model

    root, config = run_0_20
    capsys.readouterr()
    assert main(["train", "--data", str(root / "out" / "data" / "train"), "--out", str(root / "wide.npz"),
                 "--config", str(config), "--input-range", "0,30"]) == 0
    json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert load_model(root / "wide.npz").input_normalizer.high.tolist() == [30.0, 30.0, 180.0]


def test_a_learning_table_alone_is_refused_with_a_clear_message():
    with pytest.raises(TypeError, match=r"whole ExperimentConfig .* got LearningSection"):
        make_dl_estimator(load_config("quick").learning)
