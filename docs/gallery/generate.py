"""Write the gallery: one page per scene in ``scenes/``, made by running the scene.

For each ``scenes/NAME.py`` this runs ``softsim run scenes/NAME.py --quiet --out out/NAME``
(with the scene's fast ``--steps`` from :data:`FAST_STEPS`) in a fresh process and an empty
folder, captures what it prints and the picture it names (the summary's ``picture`` /
``animation`` / ``path_plot`` keys), and writes ``docs/gallery/NAME.md`` (the scene's docstring,
the picture, the command, the printed output), the picture under ``docs/gallery/images/`` and
the index ``docs/gallery/index.md``. Nothing on a page is typed by hand.

    python docs/gallery/generate.py                 # every scene (minutes)
    python docs/gallery/generate.py --only cantilever finger
    python docs/gallery/generate.py --index-only     # rewrite index.md from the pages there

``tests/test_docs_gallery.py`` checks that the pages match the scene list and that a fresh run
of the cheapest scene prints what its page says.
"""
from __future__ import annotations

import argparse
import ast
import datetime
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "scenes"
GALLERY = ROOT / "docs" / "gallery"
IMAGES = GALLERY / "images"

#: ``--steps`` of each scene's gallery run (``None``: the scene's default). Small where the
#: default takes minutes; a scene missing here runs with its default.
FAST_STEPS = {
    "cantilever": None,          # the static solve only
    "cube_drop": None,           # 150 steps of 2 ms: the cube comes to rest
    "finger": None,              # 10 pull increments to 20 mm
    "finger_obstacle": None,     # 8 pull increments to 20 mm
    "inchworm_floor": 0,         # the three modes' steps from rest, no further walk
    "inchworm_floor_picture": None,
    "inchworm_walk": 8,          # walk straight, then start turning left
    "multi_cavity": 10,          # 10 implicit steps after the static phases
    "pneunet": None,             # 6 pressure steps, then volume control
}
#: Summary keys whose value names the scene's picture, in order of preference.
PICTURE_KEYS = ("animation", "picture", "path_plot")
#: Summary keys that hold wall-clock times: they vary from run to run.
TIMING_KEY = re.compile(r"(_s|_ms|wall.*)$")


def scene_names() -> list[str]:
    """The shipped scenes: every ``scenes/*.py`` that defines ``run``."""
    names = []
    for path in sorted(SCENES.glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        if any(isinstance(node, ast.FunctionDef) and node.name == "run" for node in tree.body):
            names.append(path.stem)
    return names


def docstring(name: str) -> str:
    """The scene module's docstring (reST double back-quotes turned into Markdown code)."""
    text = ast.get_docstring(ast.parse((SCENES / f"{name}.py").read_text(encoding="utf-8"))) or ""
    paragraphs = []
    for paragraph in text.replace("``", "`").split("\n\n"):
        if re.search(r"^-{3,}\s+-{3,}", paragraph, re.M):      # a fixed-width two-column table
            paragraph = f"```text\n{paragraph.replace('`', '')}\n```"
        paragraphs.append(paragraph)
    return "\n\n".join(paragraphs)


def command(name: str) -> str:
    """The command line the page shows (and the gallery runs, with ``--quiet``)."""
    steps = FAST_STEPS.get(name)
    return f"softsim run scenes/{name}.py" + (f" --steps {steps}" if steps is not None else "") + f" --out out/{name}"


def run_scene(name: str, workdir: Path) -> tuple[str, float]:
    """Run one scene as a user does, in ``workdir``: (printed summary, wall time in s)."""
    script = SCENES / f"{name}.py"
    argv = ["run", str(script), "--quiet", "--out", f"out/{name}"]
    if FAST_STEPS.get(name) is not None:
        argv += ["--steps", str(FAST_STEPS[name])]
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    code = "import sys; from softsim.cli import main; sys.exit(main(sys.argv[1:]))"
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code, *argv], cwd=workdir, env=env, capture_output=True,
                          text=True, timeout=3600)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"scene {name} failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
    return summary_lines(proc.stdout), wall


def summary_lines(stdout: str) -> str:
    """What the scene printed, without Taichi's start-up banner."""
    return "\n".join(line for line in stdout.splitlines() if not line.startswith("[Taichi]")).strip()


def parse_summary(text: str) -> dict[str, str]:
    """``{key: value}`` of the ``key: value`` lines of a printed summary."""
    out = {}
    for line in text.splitlines():
        key, sep, value = line.partition(": ")
        if sep and re.fullmatch(r"[A-Za-z_][\w]*", key):
            out[key] = value
    return out


def picture_of(name: str, summary: dict[str, str], workdir: Path) -> Path | None:
    """The picture the scene names, else one drawn here from the last VTU it wrote (the body at
    the end of the run, coloured by displacement), else None."""
    for key in PICTURE_KEYS:
        if key in summary and (workdir / summary[key]).is_file():
            return workdir / summary[key]
    for vtu in sorted((workdir / "out").rglob("*.vtu"), key=lambda p: (p.stat().st_mtime, p.name), reverse=True):
        picture = draw_vtu(vtu, workdir / f"{name}_gallery.png", title(name))
        if picture is not None:
            return picture
    return None


def draw_vtu(vtu: Path, png: Path, label: str) -> Path | None:
    """A picture of a VTU snapshot of the body (None if it holds no tets): its points are either
    the rest positions with a ``displacement_m`` field or the deformed positions with a
    ``displacement`` field."""
    import meshio
    import numpy as np

    from softsim.mesh import TetMesh
    from softsim.viz import render_surface

    data = meshio.read(vtu)
    tets = next((block.data for block in data.cells if block.type in ("tetra", "tetra10")), None)
    if tets is None:                      # a part without a body (cables, floor): not this one
        return None
    points = np.asarray(data.points, float)
    if "displacement_m" in data.point_data:
        rest, positions = points, points + data.point_data["displacement_m"]
    else:
        positions, rest = points, points - data.point_data.get("displacement", 0.0)
    render_surface(TetMesh(rest, tets), positions, path=png, title=f"{label}: {vtu.name}")
    return png


def machine() -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{platform.system().lower()} {platform.machine()}, {os.cpu_count()} cores, "
            f"Python {platform.python_version()}, load {load:.1f} at the start")


def commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def title(name: str) -> str:
    return name.replace("_", " ")


def write_page(name: str, printed: str, wall: float, picture: Path | None) -> Path:
    image_md = ""
    if picture is not None:
        IMAGES.mkdir(parents=True, exist_ok=True)
        target = IMAGES / f"{name}{picture.suffix}"
        shutil.copyfile(picture, target)
        image_md = f"![{title(name)}](images/{target.name})\n\n"
    timing = sorted(k for k in parse_summary(printed) if TIMING_KEY.search(k))
    varies = (f" Wall-clock times vary from run to run: {', '.join(f'`{k}`' for k in timing)}." if timing else "")
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    page = (f"<!-- generated by docs/gallery/generate.py: do not edit by hand -->\n"
            f"# {title(name)}\n\n{image_md}"
            f"```bash\n{command(name)}\n```\n\n"
            f"## What it shows\n\n{docstring(name)}\n\n"
            f"## What it prints\n\n"
            f"```text\n{printed}\n```\n\n"
            f"Generated on {stamp} from commit {commit()} ({machine()}); the run took {wall:.0f} s "
            f"including Taichi's kernel compilation.{varies} The source is "
            f"`scenes/{name}.py`.\n")
    path = GALLERY / f"{name}.md"
    path.write_text(page, encoding="utf-8")
    return path


def write_index() -> Path:
    rows = []
    for name in scene_names():
        page = GALLERY / f"{name}.md"
        if not page.is_file():
            continue
        first = docstring(name).split("\n\n")[0].replace("\n", " ")
        pictures = sorted(IMAGES.glob(f"{name}.*"))
        thumb = f"![{title(name)}](images/{pictures[0].name}){{ width=\"220\" }}" if pictures else ""
        rows.append(f"| [{title(name)}]({name}.md) | {thumb} | {first} |")
    text = ("<!-- generated by docs/gallery/generate.py: do not edit by hand -->\n"
            "# Gallery\n\n"
            "One page per scene in `scenes/`. Each page was written by running its scene "
            "(`python docs/gallery/generate.py`): the picture, the command and the printed output "
            "are that run's.\n\n"
            "| scene | picture | what it shows |\n|---|---|---|\n" + "\n".join(rows) + "\n")
    path = GALLERY / "index.md"
    path.write_text(text, encoding="utf-8")
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", nargs="+", metavar="SCENE", help="run only these scenes")
    parser.add_argument("--index-only", action="store_true", help="only rewrite index.md")
    args = parser.parse_args(argv)
    names = scene_names()
    if args.only:
        unknown = sorted(set(args.only) - set(names))
        if unknown:
            parser.error(f"no such scene: {unknown} (scenes: {names})")
        names = [n for n in names if n in args.only]
    if not args.index_only:
        for name in names:
            with tempfile.TemporaryDirectory() as tmp:
                printed, wall = run_scene(name, Path(tmp))
                page = write_page(name, printed, wall, picture_of(name, parse_summary(printed), Path(tmp)))
            print(f"{name}: {wall:.0f} s -> {page.relative_to(ROOT)}", flush=True)
    print(write_index().relative_to(ROOT))
    return 0


if __name__ == "__main__":
    sys.exit(main())
