"""Taichi initialisation: done once, by the library, with the architecture as a setting.

Nothing in softsim calls ``ti.init`` at import time. The first object that needs Taichi calls
:func:`ensure_initialized`, which uses the settings of an earlier :func:`init` call or the
defaults (``arch="cpu"``, float64). The environment variable ``SOFTSIM_ARCH`` overrides the
default architecture (``cpu``, ``cuda``, ``vulkan``, ``metal``, ``gpu``).
"""
import os

_state = {"initialized": False, "arch": None, "precision": None}

_ARCHES = ("cpu", "cuda", "vulkan", "metal", "gpu")


def init(arch: str | None = None, precision: str = "float64", num_threads: int | None = None,
         debug: bool = False):
    """Initialise Taichi for softsim.

    Parameters
    ----------
    arch : {"cpu", "cuda", "vulkan", "metal", "gpu"}, optional
        Taichi backend. Default ``$SOFTSIM_ARCH`` or ``"cpu"``.
    precision : {"float64", "float32"}
        Default floating-point type of all fields and kernels.
    num_threads : int, optional
        CPU threads for Taichi's parallel loops (default: all cores).
    debug : bool
        Taichi debug mode (bounds checks); slow.

    Returns
    -------
    dict
        The settings in force. Calling again with the same settings is a no-op; with different
        settings it raises ``RuntimeError`` because Taichi fields cannot survive a re-init.
    """
    import taichi as ti

    arch = (arch or os.environ.get("SOFTSIM_ARCH", "cpu")).lower()
    if arch not in _ARCHES:
        raise ValueError(f"unknown Taichi arch {arch!r}; expected one of {_ARCHES}")
    if precision not in ("float64", "float32"):
        raise ValueError(f"precision must be 'float64' or 'float32', got {precision!r}")
    if _state["initialized"]:
        if (arch, precision) != (_state["arch"], _state["precision"]):
            raise RuntimeError(
                f"Taichi already initialised with arch={_state['arch']}, precision={_state['precision']}; "
                "it cannot be re-initialised in the same process")
        return settings()
    fp = ti.f64 if precision == "float64" else ti.f32
    kwargs = dict(arch=getattr(ti, arch), default_fp=fp, default_ip=ti.i32, debug=debug, unrolling_limit=0,
                  log_level=ti.WARN, offline_cache=True)
    if num_threads and arch == "cpu":
        kwargs["cpu_max_num_threads"] = int(num_threads)
    ti.init(**kwargs)
    _state.update(initialized=True, arch=arch, precision=precision)
    return settings()


def ensure_initialized():
    """Initialise with the defaults unless :func:`init` was already called."""
    if not _state["initialized"]:
        init()
    return settings()


def settings() -> dict:
    """The Taichi settings in force (``initialized``, ``arch``, ``precision``)."""
    return dict(_state)
