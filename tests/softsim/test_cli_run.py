"""``softsim run SCRIPT.py``: imports a scene script, calls its run(out_dir, steps, progress) and
prints the summary; the cantilever scene writes its VTU, series and beam-theory comparison."""
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from softsim.cli import main
from softsim.commands.run import load_scene_script

REPO = Path(__file__).resolve().parents[2]

TINY_SCENE = textwrap.dedent("""
    import json
    from pathlib import Path

    def run(out_dir, steps=None, progress=None):
        bar = progress(total=steps or 1, desc="tiny") if progress else None
        if bar:
            bar.update(steps or 1)
            bar.close()
        (Path(out_dir) / "done.json").write_text(json.dumps({"steps": steps}))
        return {"steps": steps, "out": str(out_dir), "pi": 3.14159265358979}

    if __name__ == "__main__":
        print(run(Path("."), None, None))
""")


@pytest.fixture
def tiny_script(tmp_path):
    path = tmp_path / "tiny.py"
    path.write_text(TINY_SCENE)
    return path


def test_run_calls_the_script_and_prints_its_summary(tiny_script, tmp_path, capsys):
    assert main(["run", str(tiny_script), "--out", str(tmp_path / "o"), "--steps", "7", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "steps: 7" in out and "pi: 3.14159" in out
    assert (tmp_path / "o" / "done.json").read_text() == '{"steps": 7}'


def test_bad_scripts_are_one_line_errors(tmp_path, capsys):
    assert main(["run", str(tmp_path / "missing.py")]) == 2
    assert "not found" in capsys.readouterr().err
    no_run = tmp_path / "norun.py"
    no_run.write_text("x = 1\n")
    assert main(["run", str(no_run)]) == 2
    assert "defines no run" in capsys.readouterr().err


def test_console_script_with_arch(tiny_script, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "softsim.cli", "run", str(tiny_script), "--arch", "cpu",
                           "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "steps: None" in proc.stdout


def test_cantilever_scene_writes_vtu_series_and_beam_theory(tmp_path, monkeypatch):
    scene = load_scene_script(REPO / "scenes" / "cantilever.py")
    monkeypatch.setattr(scene, "CELLS", (10, 2, 2))       # coarse: the physics is tested elsewhere
    calls = []

    class Bar:
        def __init__(self, total, desc):
            calls.append(total)

        def update(self, k):
            calls.append(k)

        def set_postfix(self, **kw):
            pass

        def close(self):
            pass

    summary = scene.run(tmp_path, steps=3, progress=Bar)
    assert calls == [3, 1, 1, 1]
    assert Path(summary["static_vtu"]).is_file()
    frames = list(ET.parse(summary["series"]).getroot().iter("DataSet"))
    assert len(frames) == 4 and all((tmp_path / f.get("file")).is_file() for f in frames)
    assert 0 < summary["tip_deflection_mm"] < summary["timoshenko_mm"]   # linear tets: too stiff
    assert summary["timoshenko_mm"] > summary["euler_bernoulli_mm"]


SERIES_SCENE = textwrap.dedent("""
    import softsim
    from softsim.body import SoftBody
    from softsim.io import VTUSeries
    from softsim.material import Material

    def run(out_dir, steps=None, progress=None):
        body = SoftBody(softsim.box_mesh(divisions=(1, 1, 1)), Material(1e5, 0.3))
        series = VTUSeries(out_dir, "frames")
        for k in range(steps):
            series.write(body, 0.01 * k)
        return {"frames": steps}
""")


def test_a_rerun_into_the_same_folder_leaves_only_the_new_series(tmp_path):
    """Issue 30: after a run of 5 frames, a rerun stopped at 2 (Ctrl-C, or fewer --steps) left
    frames 2-4 beside a .pvd listing 0-1."""
    script = tmp_path / "series_scene.py"
    script.write_text(SERIES_SCENE)
    out = tmp_path / "o"
    (out / "mine.vtu").parent.mkdir()
    (out / "mine.vtu").write_text("the user's\n")
    for steps in ("5", "2"):
        assert main(["run", str(script), "--out", str(out), "--steps", steps, "--quiet"]) == 0
    listed = [d.get("file") for d in ET.parse(out / "frames.pvd").getroot().iter("DataSet")]
    assert sorted(p.name for p in out.glob("*.vtu")) == sorted(listed + ["mine.vtu"])
    assert listed == ["frames_000000.vtu", "frames_000001.vtu"]
