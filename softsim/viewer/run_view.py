"""``softsim run SCRIPT --view``: the command's side (serve, feed, stop on Ctrl-C); see :mod:`.live`."""
from __future__ import annotations

from .live import RunControl, add_run_controls, run_live_scene, run_script_viewed
from .server import LiveFrames, Viewer
from .sliders import LiveScene, SliderValues


def start_viewer(name, args, title, kind=None):
    """A :class:`Viewer` of a growing frame list, its URL printed (and a browser opened unless
    ``--no-browser``)."""
    viewer = Viewer(LiveFrames(name, kind), host=args.host, port=args.port, title=title)
    print(f"softsim run --view: serving {viewer.url}; Ctrl-C stops", flush=True)
    if not args.no_browser:
        import webbrowser
        webbrowser.open(viewer.url)
    return viewer


def run_viewed(module, out_dir, args, progress, format_summary) -> int:
    """Run ``module`` (a loaded scene script) with the viewer (see :mod:`.live`), print its summary
    with ``format_summary(summary)``, then keep serving until Ctrl-C. Returns the exit code."""
    from ..errors import ConfigError

    declaration = getattr(module, "VIEW", None)
    if declaration is not None and not isinstance(declaration, LiveScene):
        raise ConfigError(f"{args.script}: VIEW must be a softsim.viewer.LiveScene, got {type(declaration).__name__}")
    name = getattr(module, "__name__", "scene").removeprefix("softsim_scene_")
    kind = None if declaration is None else ("static" if declaration.dt is None else "dynamic")
    viewer = start_viewer(name, args, "softsim run --view", kind)
    control = RunControl()
    try:
        if declaration is not None:
            values = SliderValues(declaration.sliders)
            add_run_controls(viewer, control, declaration.sliders, values)
            taken = run_live_scene(declaration, viewer, control, steps=args.steps, values=values)
            print(f"live view: {taken} steps; still serving {viewer.url}; Ctrl-C stops", flush=True)
        else:
            add_run_controls(viewer, control)
            summary = run_script_viewed(module, out_dir, args.steps, progress, viewer, control)
            if not isinstance(summary, dict):
                raise ConfigError(f"{args.script}: run() must return a dict, got {type(summary).__name__}")
            print(format_summary(summary), flush=True)
            print(f"run finished; still serving {viewer.url}; Ctrl-C stops", flush=True)
        viewer.wait()
    except KeyboardInterrupt:
        viewer.stop()
        print("softsim run --view: stopped", flush=True)
    return 0
