"""``softsim view``: replay a finished run in the browser (an interactive 3-D viewer).

Example::

    softsim view out/finger                 # a run folder (its longest .pvd series)
    softsim view out/experiment --series walk_000 --port 8090 --no-browser

It serves the viewer on ``http://HOST:PORT/`` (printed), opens a browser unless ``--no-browser``,
and runs until Ctrl-C. See ``docs/viewer.md``.
"""
from __future__ import annotations

import time

from ..arguments import int_in


def register(subparsers):
    p = subparsers.add_parser("view", help="replay a run (.pvd series or robot trajectory) in a browser viewer",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", metavar="RUN_DIR", help="run folder, .pvd file or trajectory .csv")
    p.add_argument("--series", default=None, metavar="NAME",
                   help="which series of the folder (a .pvd or trajectory file stem; default the longest)")
    p.add_argument("--mesh", default=None, metavar="PATH",
                   help="the robot's rest mesh for a trajectory (default the shipped inchworm mesh)")
    p.add_argument("--field", default=None,
                   choices=("displacement", "von Mises", "contact pressure", "region"),
                   help="initial colour field of the bodies (default displacement; region for a trajectory, "
                        "whose body moves rigidly)")
    p.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int_in(0, 65535), default=8080,
                   help="port (default 8080; the next free one if taken; 0: any free port)")
    p.add_argument("--fps", type=float, default=10.0, help="playback frames per second (default 10)")
    p.add_argument("--no-browser", action="store_true", help="do not open a web browser")
    p.set_defaults(func=run)


def run(args) -> int:
    started = time.perf_counter()
    from ..viewer import Viewer, open_run

    source = open_run(args.run_dir, series=args.series, mesh=args.mesh)
    field = args.field or ("region" if source.kind == "trajectory" else "displacement")
    viewer = Viewer(source, host=args.host, port=args.port, field=field, fps=args.fps,
                    title="softsim view")
    ready = time.perf_counter() - started
    print(f"softsim view: {source.name}, {len(source)} frames, serving {viewer.url} "
          f"(first frame ready {ready:.2f} s after start); Ctrl-C stops", flush=True)
    if not args.no_browser:
        import webbrowser
        webbrowser.open(viewer.url)
    try:
        viewer.load_all()
        viewer.wait()
    except KeyboardInterrupt:
        print("softsim view: stopped", flush=True)
    return 0
