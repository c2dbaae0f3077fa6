"""``softsim run``: run a scene script.

Example::

    softsim run scenes/cantilever.py --out out/cantilever --steps 200

Scene-script protocol
---------------------
A scene script is a Python file that builds a scene and simulates it. It defines

``run(out_dir: pathlib.Path, steps: int | None = None, progress=None) -> dict``
    ``out_dir`` is the folder for its outputs (created by the caller). ``steps`` is the number of
    dynamic time steps requested with ``--steps`` (``None``: the script's default, usually a
    static solve only). ``progress`` is ``None`` (no progress display) or a tqdm-compatible
    factory: ``bar = progress(total=n, desc="...")`` returns an object with ``update(k)``,
    ``set_postfix(**values)`` and ``close()``. It returns a summary dict of plain values (numbers,
    strings, paths), which ``softsim run`` prints one ``key: value`` line each.

and ends with ``if __name__ == "__main__":`` code so that ``python scenes/NAME.py`` runs it
too. The script must not call ``ti.init``: ``softsim run`` calls :func:`softsim.init` with
``--arch`` before importing it (a script run directly gets the defaults, or ``$SOFTSIM_ARCH``).
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from ..errors import ConfigError
from ..arguments import check_output_dir, int_in

#: Largest ``--steps`` accepted (dynamic time steps of one scene run).
MAX_SCENE_STEPS = 10**7


def register(subparsers):
    p = subparsers.add_parser("run", help="run a scene script (static solve and/or dynamics, VTU output)",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("script", metavar="SCRIPT.py", help="scene script defining run(out_dir, steps, progress)")
    p.add_argument("--out", metavar="DIR", default=None, help="output folder (default out/<script name>)")
    p.add_argument("--arch", choices=("cpu", "cuda", "vulkan", "metal", "auto"), default=None,
                   help="Taichi backend (default $SOFTSIM_ARCH or cpu); an unavailable one is an "
                        "error, 'auto' takes the best available")
    p.add_argument("--steps", type=int_in(0, MAX_SCENE_STEPS), default=None, metavar="N",
                   help="dynamic time steps (script default if omitted)")
    p.add_argument("--quiet", action="store_true", help="no progress bar; print only the summary")
    p.add_argument("--view", action="store_true",
                   help="show the run live in the browser viewer (pause/resume; actuator sliders for scenes "
                        "that declare VIEW = LiveScene(...)); keeps serving after the run until Ctrl-C")
    p.add_argument("--host", default="127.0.0.1", help="with --view: address to serve on (default 127.0.0.1)")
    p.add_argument("--port", type=int_in(0, 65535), default=8080,
                   help="with --view: port (default 8080; the next free one if taken; 0: any free port)")
    p.add_argument("--no-browser", action="store_true", help="with --view: do not open a web browser")
    p.set_defaults(func=run)


def load_scene_script(path) -> object:
    """Import a scene script as a module and check that it defines ``run``."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"scene script {str(path)!r} not found")
    if path.suffix != ".py":
        raise ConfigError(f"scene script must be a .py file, got {path.name!r}")
    name = f"softsim_scene_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(path.resolve().parent))
    try:
        sys.modules[name] = module
        spec.loader.exec_module(module)
    finally:
        sys.path.pop(0)
    if not callable(getattr(module, "run", None)):
        raise ConfigError(f"scene script {path.name} defines no run(out_dir, steps=None, progress=None) function")
    return module


def format_summary(summary: dict) -> str:
    """``key: value`` lines (floats with 6 significant digits)."""
    lines = []
    for key, value in summary.items():
        if isinstance(value, float):
            value = f"{value:.6g}"
        lines.append(f"{key}: {value}")
    return "\n".join(lines)


def script_main(run_function, default_out, doc: str = "", extra_arguments=None) -> None:
    """The ``if __name__ == "__main__":`` body of a scene script: parse ``--out`` and ``--steps``
    (plus ``extra_arguments(parser)``), run with a progress bar, print the summary. Extra
    arguments are passed to ``run_function`` as keyword arguments."""
    import argparse

    from ..progress import progress_factory

    parser = argparse.ArgumentParser(description=(doc or "").split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path(default_out))
    parser.add_argument("--steps", type=int_in(0, MAX_SCENE_STEPS), default=None)
    if extra_arguments:
        extra_arguments(parser)
    args = vars(parser.parse_args())
    out, steps = args.pop("out"), args.pop("steps")
    print(format_summary(run_function(out, steps=steps, progress=progress_factory(), **args)))


def run(args) -> int:
    from .. import init

    out_dir = check_output_dir(Path(args.out) if args.out else Path("out") / Path(args.script).stem)
    script = Path(args.script)
    if not script.is_file():
        raise ConfigError(f"scene script {str(script)!r} not found")
    init(arch=args.arch)
    module = load_scene_script(args.script)
    out_dir.mkdir(parents=True, exist_ok=True)
    progress = None
    if not args.quiet:
        from ..progress import progress_factory
        progress = progress_factory()
    if getattr(args, "view", False):
        from ..viewer.run_view import run_viewed
        return run_viewed(module, out_dir, args, progress, format_summary)
    summary = module.run(out_dir, steps=args.steps, progress=progress)
    if not isinstance(summary, dict):
        raise ConfigError(f"{Path(args.script).name}: run() must return a dict, got {type(summary).__name__}")
    print(format_summary(summary))
    return 0
