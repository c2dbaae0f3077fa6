"""Progress display: a tqdm bar on a terminal, a few plain lines in a log (no cursor codes)."""
import io

from softsim.apps.experiment.collect import TrajectorySpec, collect_trajectory
from softsim.progress import LineProgress, progress_bar, progress_factory


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_collection_progress_in_a_log_is_one_plain_line_per_10_percent(tmp_path, capsys):
    spec = TrajectorySpec(name="logged", policy="random", steps=200, seed=1, robot={"factory": "fake"}, chunk_steps=50)
    collect_trajectory(spec, tmp_path, progress=True)
    err = capsys.readouterr().err  # pytest's stderr is not a terminal, like a log file
    assert "\r" not in err and "\x1b" not in err
    lines = err.splitlines()
    assert [line.split(":")[1].split("%")[0].strip() for line in lines] == [str(p) for p in range(10, 101, 10)]
    assert lines[-1].startswith("logged: 100% (200/200 step, ")


def test_on_a_terminal_it_is_a_tqdm_bar_and_disabled_means_silent():
    from tqdm import tqdm

    terminal = _Terminal()
    bar = progress_bar(total=10, desc="x", stream=terminal)
    assert isinstance(bar, tqdm) and not bar.disable
    bar.close()
    assert isinstance(progress_bar(total=10, stream=io.StringIO()), LineProgress)
    log = io.StringIO()
    silent = progress_bar(total=10, enabled=False, stream=log)
    silent.update(10)
    silent.close()
    assert log.getvalue() == ""


def test_scene_factory_lines_carry_the_postfix_and_work_without_a_total():
    log = io.StringIO()
    bar = progress_factory(stream=log)(total=4, desc="static")
    bar.set_postfix(residual=1.5e-9)
    for _ in range(4):
        bar.update(1)
    bar.close()
    assert log.getvalue().splitlines()[-1].startswith("static: 100% (4/4 it, ")
    assert log.getvalue().splitlines()[-1].endswith("residual=1.5e-09")
    unknown = LineProgress(desc="steps", stream=log, every_count=2)
    unknown.update(2)
    assert log.getvalue().splitlines()[-1].startswith("steps: 2 it (")
