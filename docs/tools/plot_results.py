"""Figures of the measured results, drawn from the JSON under ``docs/results/bench`` (never typed
by hand); each figure's caption line names its JSON, date and machine.

    python docs/tools/plot_results.py            # rewrite every figure in docs/images/results/

The pages show the committed PNGs; ``tests/test_docs_build.py`` draws them again into a
temporary folder, so a change of the JSON layout that breaks a figure is caught.
"""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "docs" / "results" / "bench"
OUT = ROOT / "docs" / "images" / "results"


def load(name: str) -> dict:
    return json.loads((BENCH / f"{name}.json").read_text())


def caption(payload: dict, name: str) -> str:
    return (f"docs/results/bench/{name}.json ({payload.get('mode')}), {payload.get('date', '?')[:10]}, "
            f"{payload.get('machine', '?')}")


def cantilever_convergence(out: Path) -> Path:
    """Tip error against the extrapolated 3-D solution vs dofs, linear and quadratic tets."""
    d = load("bench_cantilever_convergence")
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=100)
    for order, marker in ((1, "o"), (2, "s")):
        rows = [r for r in d["rows"] if r.get("order") == order and r.get("error_vs_reference") is not None]
        if rows:
            ax.loglog([r["dofs"] for r in rows], [abs(r["error_vs_reference"]) for r in rows], marker=marker,
                      label=f"{'linear' if order == 1 else 'quadratic'} tets")
    ax.set_xlabel("dofs")
    ax.set_ylabel("|tip error| vs the extrapolated 3-D solution (relative)")
    ax.set_title("cantilever under gravity: convergence")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.text(0.01, 0.01, caption(d, "bench_cantilever_convergence"), fontsize=6, color="0.4")
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    return save(fig, out / "cantilever_convergence.png")


def dynamics_strategies(out: Path) -> Path:
    """Milliseconds per implicit-Euler step of each linear-solver strategy."""
    d = load("bench_dynamics")
    rows = d["rows"]
    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=100)
    labels = [f"{r['solver']}\n({r['linear_solver']})" for r in rows]
    ax.bar(range(len(rows)), [r["ms_per_step"] for r in rows], color="tab:blue")
    ax.set_xticks(range(len(rows)), labels, fontsize=7)
    ax.set_ylabel("ms per step")
    ax.set_title(f"implicit Euler on a {rows[0]['tets']:,}-tet beam: the step strategies")
    ax.grid(True, axis="y", alpha=0.3)
    fig.text(0.01, 0.01, caption(d, "bench_dynamics"), fontsize=6, color="0.4")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return save(fig, out / "dynamics_strategies.png")


def save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


FIGURES = (cantilever_convergence, dynamics_strategies)


def main(out: Path = OUT) -> list[Path]:
    return [figure(Path(out)) for figure in FIGURES]


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=OUT, help=f"folder of the figures (default {OUT.relative_to(ROOT)})")
    for path in main(parser.parse_args().out):
        print(path)
