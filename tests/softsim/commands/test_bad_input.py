"""Every bad input of the commands: one line on stderr, exit code 2, nothing written or overwritten.

One table: the command line, the expected exit code and a fragment of the one line. Each case
runs in a folder holding a file ``afile``, an existing run-like folder ``existing/`` (with a
``keep.txt``), a garbage and a truncated model file, an empty TOML and two tiny trajectories;
the whole folder must be byte-for-byte the same afterwards.
"""
import io
import os
from pathlib import Path

import numpy as np
import pytest

from softsim.cli import main

HUGE = "refusing a huge collection without --yes"
TABLE = [
    # command line                                                           exit  message fragment
    ("collect --policy random --steps 10000000000 --out o",                    2, "argument --steps: must be an integer from 1 to 100000000"),
    ("collect --policy random --steps 0 --out o",                              2, "argument --steps: must be an integer from 1"),
    ("collect --policy random --steps 3 --workers 0 --out o",                  2, "argument --workers: must be an integer from 1 to 1024, got 0"),
    ("collect --policy random --steps 3 --workers -3 --out o",                 2, "argument --workers: must be an integer from 1 to 1024, got -3"),
    ("collect --policy random --steps 3 --workers 100000 --out o",             2, "argument --workers: must be an integer from 1 to 1024, got 100000"),
    ("collect --policy random --steps 3 --workers two --out o",                2, "argument --workers: must be an integer, got 'two'"),
    ("collect --policy random --steps 3 --chunk-steps 0 --out o",              2, "argument --chunk-steps: must be an integer from 1"),
    ("collect --policy random --steps 3 --dask-local 0 --out o",               2, "argument --dask-local: must be an integer from 1 to 1024, got 0"),
    ("collect --policy random --steps 3 --workers 2 --dask-local 2 --out o",   2, "argument --dask-local: not allowed with argument --workers"),
    ("collect --policy random --steps 3 --scheduler localhost:8786 --out o",   2, "argument --scheduler: must be a Dask scheduler address"),
    ("collect --policy random --steps 3 --trajectories 0 --out o",             2, "argument --trajectories: must be an integer from 1 to 10000"),
    ("collect --policy random --steps 3 --seed -1 --out o",                    2, "argument --seed: must be an integer from 0"),
    ("collect --policy random --steps 3 --start 1,2 --out o",                  2, "--start must be Y1,Y2,THETA"),
    ("collect --policy random --steps 3 --start 1,2,nan --robot fake --out o", 2, "start_pose must be 3 finite numbers"),
    ("collect --policy random --steps 3 --out afile/sub",                      2, "--out afile/sub: cannot be created"),
    ("collect --policy random --steps 3 --out afile",                          2, "--out afile: exists and is not a folder"),
    ("collect --policy random --steps 3 --config empty.toml --out o",          2, "the configuration is empty"),
    ("collect --policy random --steps 3 --config missing.toml --out o",        2, "neither a preset"),
    ("collect --policy random --steps 50000000 --out o",                       2, HUGE),
    ("train --data data --passes 0 --out m.npz",                               2, "argument --passes: must be an integer from 1 to 100000, got 0"),
    ("train --data data --out afile/m.npz",                                    2, "--out afile/m.npz: cannot be created"),
    ("train --data data --out existing",                                       2, "--out existing: is a folder"),
    ("train --data data --out m.npz --input-range 5,1",                        2, "--input-range needs LOW < HIGH"),
    ("train --data data --out m.npz --input-range 0,inf",                      2, "--input-range needs finite LOW,HIGH"),
    ("train --data data --out m.npz --config empty.toml",                      2, "the configuration is empty"),
    ("train --data nothing-here --out m.npz",                                  2, "nothing-here"),
    ("evaluate --train data --test data --model garbage.npz --out r",          2, "--model garbage.npz: not a readable softsim model file"),
    ("evaluate --train data --test data --model truncated.npz --out r",        2, "--model truncated.npz: not a readable softsim model file"),
    ("evaluate --train data --test data --model missing.npz --out r",          2, "--model missing.npz: no such file"),
    ("evaluate --train data --test data --out afile/sub",                      2, "--out afile/sub: cannot be created"),
    ("evaluate --train data --test data --passes 0 --out r",                   2, "argument --passes: must be an integer from 1"),
    ("evaluate --train data --test data --baselines nope --out r",             2, "unknown baselines ['nope']"),
    ("evaluate --train data --test data --improved-model garbage.npz --out r", 2, "--improved-model garbage.npz: not a readable softsim model file"),
    ("evaluate --train data --test data --improved-model m.npz --no-improved --out r", 2, "--improved-model and --no-improved contradict"),
    ("experiment --out afile/sub",                                             2, "--out afile/sub: cannot be created"),
    ("experiment --out afile",                                                 2, "--out afile: exists and is not a folder"),
    ("experiment --workers 0 --out r",                                         2, "argument --workers: must be an integer from 1 to 1024, got 0"),
    ("experiment --dask-local 0 --out r",                                      2, "argument --dask-local: must be an integer from 1 to 1024, got 0"),
    ("experiment --scheduler nowhere --out r",                                 2, "argument --scheduler: must be a Dask scheduler address"),
    ("experiment --config empty.toml --out r",                                 2, "the configuration is empty"),
    ("calibrate finger afile --out fit.json",                                 2, "afile: line 1: the header lacks the column(s) marker"),
    ("calibrate finger missing.csv",                                           2, "measurement file 'missing.csv' not found"),
    ("calibrate finger --synthesize afile/x.csv",                              2, "--synthesize afile/x.csv: cannot be created"),
    ("calibrate finger --synthesize existing",                                 2, "--synthesize existing: is a folder"),
    ("calibrate finger --synthesize x.csv --noise-mm -1",                      2, "argument --noise-mm: must be a finite number >= 0"),
    ("run scene.py --out afile/sub",                                           2, "--out afile/sub: cannot be created"),
    ("run scene.py --steps -1 --out r",                                        2, "argument --steps: must be an integer from 0 to 10000000, got -1"),
    ("run missing.py --out r",                                                 2, "scene script 'missing.py' not found"),
    # softsim control (issue 14, item 5): path, planner and model checks before anything runs
    ("control --model missing.npz --path circle --out r",                      2, "--model missing.npz: no such file"),
    ("control --model garbage.npz --path circle --out r",                      2, "--model garbage.npz: not a readable softsim model file"),
    ("control --model garbage.npz --path nope.csv --out r",                    2, "--path nope.csv: neither circle nor line nor a points file"),
    ("control --model garbage.npz --path afile --out r",                       2, "afile:1: header ['a file'"),
    ("control --model garbage.npz --path circle --radius 0 --out r",           2, "argument --radius: must be a finite number > 0, got 0"),
    ("control --model garbage.npz --path line --length nan --out r",           2, "argument --length: must be a finite number > 0, got nan"),
    ("control --model garbage.npz --path circle --centre 1 --out r",           2, "--centre must be Y1,Y2 in mm"),
    ("control --model garbage.npz --path circle --horizon 0 --out r",          2, "argument --horizon: must be an integer from 1 to 5, got 0"),
    ("control --model garbage.npz --path circle --heading-weight -1 --out r",  2, "argument --heading-weight: must be a finite number >= 0"),
    ("control --model garbage.npz --path circle --grid 1 --out r",             2, "--grid must be 0 (no grid) or at least 2"),
    ("control --model garbage.npz --path circle --grid 0 --samples 0 --out r", 2, "leave the planner no candidate inputs"),
    ("control --model garbage.npz --path circle --baselines nope --train data --out r", 2, "unknown baselines ['nope']"),
    ("control --model garbage.npz --path circle --baselines gpr --out r",      2, "--baselines gpr needs --train"),
    ("control --model garbage.npz --path circle --out afile",                  2, "--out afile: exists and is not a folder"),
    # issue 30: what is too large, and the limit (was "out of memory"); no pickle advice for a garbage model
    ("control --model garbage.npz --path circle --radius 1e12 --out r",        2, "--path circle: the circle path is 6.28319e+12 mm long: 6.28319e+11 waypoints at a spacing of 10 mm, more than the limit of 100,000"),
    ("control --model garbage.npz --path line --length 1e300 --out r",         2, "--path line: the line path is 1e+300 mm long: 1e+299 waypoints"),
    ("control --model garbage.npz --path circle --out r",                      2, "--model garbage.npz: not a readable softsim model file: not an .npz archive, it is empty, truncated or another kind of file"),
    ("evaluate --train data --test data --model truncated.npz --out r",        2, "--model truncated.npz: not a readable softsim model file: not an .npz archive"),
    ("control --model garbage.npz --path circle --train data --view raw --out r", 2, "argument --view: invalid choice: 'raw'"),
]


@pytest.fixture
def workspace(tmp_path, monkeypatch):
    from learning.data import Trajectory, write_trajectory

    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("a file, not a folder\n")
    (tmp_path / "existing").mkdir()
    (tmp_path / "existing" / "keep.txt").write_text("keep\n")
    (tmp_path / "garbage.npz").write_bytes(b"this is not an npz file\n")
    buf = io.BytesIO()
    np.savez(buf, weights=np.zeros(100), settings=np.array("{}"))
    (tmp_path / "truncated.npz").write_bytes(buf.getvalue()[:150])
    (tmp_path / "empty.toml").write_text("# nothing here\n")
    (tmp_path / "scene.py").write_text("def run(out_dir, steps=None, progress=None):\n    return {}\n")
    rng = np.random.default_rng(0)
    for name in ("a", "b"):
        write_trajectory(Trajectory(rng.uniform(0, 30, (20, 2)), rng.uniform(-5, 5, (21, 3))),
                         tmp_path / "data" / f"{name}.csv")
    return tmp_path


def _snapshot(root):
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None, p.stat().st_mtime_ns)
            for p in sorted(root.rglob("*"))}


@pytest.mark.parametrize("command, code, fragment", TABLE, ids=[c for c, _, _ in TABLE])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(workspace, capsys, command, code, fragment):
    before = _snapshot(workspace)
    try:
        rc = main(command.split())
    except SystemExit as exc:  # argparse
        rc = exc.code
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == code, err
    assert len(lines) == 1, err
    assert lines[0].startswith(f"softsim {command.split()[0]}: error: "), lines[0]
    assert fragment in lines[0]
    assert _snapshot(workspace) == before



@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc")
@pytest.mark.parametrize("command", ["collect --policy random --steps 3 --robot fake --out /proc/nope",
                                     "experiment --out /proc/nope", "run scene.py --out /proc/nope/deeper"])
def test_an_output_folder_on_a_pseudo_filesystem_cannot_be_created_with_the_os_reason(workspace, capsys, command):
    """Issue 30: as root (``os.access`` says yes everywhere) ``--out /proc/nope`` got "needs more disk
    space than /proc has free (0 B)"; not as root, "/proc is not writable"."""
    rc = main(command.split())
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err, err
    out = command.split("--out ")[1]
    assert err.startswith(f"softsim {command.split()[0]}: error: --out {out}: cannot be created"), err
    assert "disk space" not in err
    if os.geteuid() == 0:
        assert err.endswith(": cannot be created in /proc: No such file or directory"), err
