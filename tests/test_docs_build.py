"""The documentation site builds with warnings as errors, and its generated parts are there.

``mkdocs build --strict`` (mkdocs.yml at the root) fails on a broken link, a missing anchor, a
page left out of the nav, a docstring mkdocstrings cannot parse, or a results marker whose JSON
is missing. The figures in the pages' tables come from ``docs/results`` (``docs/tools/
render_results.py``), the ``--help`` texts from the command line itself.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "tools"))

import plot_results  # noqa: E402
import render_results  # noqa: E402

@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1",
               PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stderr[-4000:]}"
    return out


def test_the_site_builds_strict_with_every_section(site):
    for page in ("index.html", "getting-started/index.html", "gallery/index.html", "gallery/finger/index.html",
                 "tutorials/stl-pneumatic-finger/index.html", "sofa/index.html", "physics/index.html",
                 "solvers/index.html", "contact/index.html", "experiment/index.html", "cli/index.html",
                 "benchmarks/index.html", "api/softsim/index.html", "api/learning/index.html",
                 "recipes/term/index.html", "turns/index.html"):
        assert (site / page).is_file(), page


def test_generated_parts_are_filled_in(site):
    cli = (site / "cli" / "index.html").read_text(encoding="utf-8")
    assert "usage: softsim run" in cli and "usage: softsim experiment" in cli      # --help, generated
    assert "lattice_spacing" in cli                                                 # the presets, included
    bench = (site / "benchmarks" / "index.html").read_text(encoding="utf-8")
    assert "bench_dynamics.json" in bench and "<table>" in bench
    api = (site / "api" / "scene" / "index.html").read_text(encoding="utf-8")
    assert "softsim.scene.Scene" in api                                             # mkdocstrings ran
    for page in site.rglob("*.html"):
        assert "<!-- results:" not in page.read_text(encoding="utf-8"), f"{page}: a results marker left unexpanded"


def test_a_results_table_is_made_from_the_json_rows():
    rows = [{"solver": "a", "ms": 1.23456, "n": 12000}, {"solver": "b", "ms": 2.0, "n": 3},
            {"other": "x", "nested": {"skip": 1}}]
    text = render_results.table(rows)
    assert "| solver | ms | n |" in text and "| a | 1.235 | 12,000 |" in text and "| b | 2 | 3 |" in text
    assert "| other |" in text and "nested" not in text                           # one table per column set


def test_a_missing_benchmark_json_names_the_command_that_writes_it():
    with pytest.raises(FileNotFoundError, match="run_benchmarks.py no_such_bench"):
        render_results.render("no_such_bench")


def test_every_benchmark_json_records_when_and_where_it_ran():
    files = sorted(render_results.BENCH.glob("*.json"))
    assert files, "no benchmark results under docs/results/bench"
    for path in files:
        payload = json.loads(path.read_text())
        for key in ("benchmark", "mode", "rows", "date", "machine"):
            assert key in payload, f"{path.name} has no {key!r}"


def test_the_result_figures_are_drawn_from_the_json(tmp_path):
    drawn = plot_results.main(tmp_path)
    assert [p.name for p in drawn] == ["cantilever_convergence.png", "dynamics_strategies.png"]
    for path in drawn:
        assert path.stat().st_size > 10_000, path
        assert (plot_results.OUT / path.name).is_file(), f"docs/images/results/{path.name} is not committed"
