"""Result files name paths relative to their folder: a copied run folder names no machine's path."""
from softsim.io import relative_to_folder


def test_paths_inside_the_folder_or_its_parent_become_relative_and_others_stay(tmp_path):
    run = tmp_path / "run"
    stage = run / "control"
    value = {"csv": str(stage / "trajectories" / "DL.csv"), "folder": str(stage),
             "models": {"DL": str(run / "model.npz"), "mine": "/opt/elsewhere/m.npz"},
             "list": [str(stage / "path.png"), 3, "plain text"], "relative": "already/relative.csv"}
    assert relative_to_folder(value, stage) == {
        "csv": "trajectories/DL.csv", "folder": ".", "models": {"DL": "../model.npz", "mine": "/opt/elsewhere/m.npz"},
        "list": ["path.png", 3, "plain text"], "relative": "already/relative.csv"}
