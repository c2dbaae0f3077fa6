"""tiruntime: the one owner of the process's Taichi runtime.

Taichi has one runtime per process and ``ti.init`` invalidates every field made before it, so
exactly one module may call it. Both :mod:`softsim` (the simulator, through
:mod:`softsim.backend`, which re-exports this module) and :mod:`learning` (its compiled
deterministic-learning recursion) import this small neutral package; neither imports the other.

* :func:`init` initialises Taichi once with the given settings; calling it again with the same
  (or compatible) settings is a no-op, with conflicting settings it raises
  :class:`RuntimeConflictError`.
* :func:`ensure_initialized` initialises with the defaults unless someone already did.
* :func:`settings` reports what is in force.

Architecture (``arch``):

``"cpu"``, ``"cuda"``, ``"vulkan"``, ``"metal"``
    Exactly that backend. If it is not available here, :class:`ArchUnavailableError` is raised
    (Taichi's own behaviour, a warning and a silent fall-back to the CPU, is turned off).
``"gpu"``
    The first available of CUDA, Vulkan, Metal; an error if there is none.
``"auto"``
    The first available of CUDA, Vulkan, Metal, else the CPU; :func:`settings` reports the
    backend chosen (``arch``) next to the one requested (``requested_arch``).

The default ``arch`` is the environment variable ``SOFTSIM_ARCH`` (same choices, same rules) or
``"cpu"``. OpenGL is not probed: on machines without a GL driver Taichi's probe crashes the
process.

If the application called ``ti.init`` itself before any of the above, its runtime is adopted
(its architecture and default float type are reported by :func:`settings`) rather than replaced.

Compiled kernels (measured with ``benchmarks/bench_startup.py``, Taichi 1.7): Taichi's offline
cache (on, in ``~/.cache/taichi/ticache`` or ``$TI_OFFLINE_CACHE_FILE_PATH``; every process that
inherits the environment shares it) keeps the machine code of each kernel instance across
processes, written when a process exits normally. Its key is the kernel's intermediate
representation plus the compile settings, so it keeps kernels made inside functions (closures,
e.g. one set per material model) as long as their code is the same in every process, but

* not Taichi's front end (Python AST to IR), which every process runs for every kernel it
  launches: for the elastic Hessian of linear tets, fully unrolled, about 1-4 s of a warm start
  (half of it formatting source positions, which :func:`init` makes Taichi do once per position);
* not across thread settings: ``num_threads`` (Taichi's ``cpu_max_num_threads``) is compiled into
  the parallel loops, so single-threaded collection workers and a process on all cores compile
  (and cache) the same kernel separately, each once;
* not a value captured from Python that differs between calls (a new entry per value).
"""
from __future__ import annotations

import os
import sys

__all__ = ["ARCHES", "ENV_ARCH", "PRECISIONS", "ArchUnavailableError", "RuntimeConflictError",
           "TaichiRuntimeError", "ensure_initialized", "init", "settings"]

#: Accepted values of ``arch`` (and of ``$SOFTSIM_ARCH``).
ARCHES = ("cpu", "cuda", "vulkan", "metal", "gpu", "auto")
#: Accepted values of ``precision``.
PRECISIONS = ("float64", "float32")
#: Environment variable giving the default architecture.
ENV_ARCH = "SOFTSIM_ARCH"
_GPU_ORDER = ("cuda", "vulkan", "metal")

_DEFAULT = {"initialized": False, "arch": None, "requested_arch": None, "precision": None,
            "num_threads": None, "debug": False, "adopted": False}
_state = dict(_DEFAULT)


class TaichiRuntimeError(RuntimeError):
    """The Taichi runtime cannot be set up as asked."""


class ArchUnavailableError(TaichiRuntimeError):
    """The requested Taichi architecture is not available on this machine."""


class RuntimeConflictError(TaichiRuntimeError):
    """Taichi is already initialised with settings that differ from the requested ones."""


def _arch_name(arch) -> str:
    """Taichi ``Arch`` -> our name (``x64``/``arm64`` are ``"cpu"``)."""
    name = getattr(arch, "name", str(arch).split(".")[-1])
    return "cpu" if name in ("x64", "arm64") else name


def _requested_arch(arch: str | None) -> str:
    source = "arch"
    if arch is None:
        arch, source = os.environ.get(ENV_ARCH) or "cpu", f"${ENV_ARCH}"
    if not isinstance(arch, str) or arch.lower() not in ARCHES:
        raise ValueError(f"unknown Taichi arch {arch!r} (from {source}); expected one of {', '.join(ARCHES)}")
    return arch.lower()


def _compatible(requested: str, in_force: str) -> bool:
    if requested == "auto":
        return True
    if requested == "gpu":
        return in_force in _GPU_ORDER
    return requested == in_force


def _adopt_existing():
    """Record a runtime that the application initialised with ``ti.init`` directly."""
    if _state["initialized"] or "taichi" not in sys.modules:   # nobody can have initialised it
        return
    import taichi as ti
    from taichi.lang import impl

    if impl.get_runtime().prog is None:
        return

    cfg = impl.current_cfg()
    _state.update(initialized=True, arch=_arch_name(cfg.arch), requested_arch=None,
                  precision="float64" if cfg.default_fp == ti.f64 else "float32",
                  num_threads=None, debug=bool(cfg.debug), adopted=True)


def init(arch: str | None = None, precision: str | None = None, num_threads: int | None = None,
         debug: bool | None = None) -> dict:
    """Initialise Taichi for this process (once).

    Parameters
    ----------
    arch : {"cpu", "cuda", "vulkan", "metal", "gpu", "auto"}, optional
        Backend (see the module docstring). Default ``$SOFTSIM_ARCH`` or ``"cpu"``.
    precision : {"float64", "float32"}, optional
        Default floating-point type of fields and kernels (default ``"float64"``).
    num_threads : int, optional
        CPU threads of Taichi's parallel loops (default: all cores).
    debug : bool, optional
        Taichi's debug mode (bounds checks; slow). Default off.

    Returns
    -------
    dict
        :func:`settings`.

    Raises
    ------
    ValueError
        Unknown ``arch`` or ``precision``, or ``num_threads`` < 1.
    ArchUnavailableError
        The requested backend is not available here (names the requested and the available one).
    RuntimeConflictError
        Taichi is already initialised with other settings; fields cannot survive a re-init.

    Notes
    -----
    The defaults apply to the first call only: on a repeated call, the settings that are given
    must match those in force (``"auto"`` matches any backend, ``"gpu"`` any GPU backend) and
    the omitted ones are not checked.
    """
    if arch is not None:
        _requested_arch(arch)
    if precision is not None and precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
    if num_threads is not None and (int(num_threads) != num_threads or num_threads < 1):
        raise ValueError(f"num_threads must be a positive integer, got {num_threads!r}")
    _adopt_existing()
    if _state["initialized"]:
        _check_same(arch and arch.lower(), precision, num_threads, debug)
        return settings()
    requested = _requested_arch(arch)
    precision = precision or "float64"

    import taichi as ti

    _memoize_position_info()
    fp = ti.f64 if precision == "float64" else ti.f32
    kwargs = dict(default_fp=fp, default_ip=ti.i32, debug=bool(debug), unrolling_limit=0,
                  offline_cache=True)
    if num_threads:
        kwargs["cpu_max_num_threads"] = int(num_threads)
    if requested == "auto":
        # the fall-back to the CPU is wanted here: keep Taichi's warning about it quiet
        ti.init(arch=[getattr(ti, a) for a in _GPU_ORDER], enable_fallback=True, log_level=ti.ERROR, **kwargs)
        ti.set_logging_level(ti.WARN)
    else:
        wanted = [getattr(ti, a) for a in _GPU_ORDER] if requested == "gpu" else getattr(ti, requested)
        try:
            ti.init(arch=wanted, enable_fallback=False, log_level=ti.WARN, **kwargs)
        except RuntimeError as exc:
            if "not supported" not in str(exc):
                raise
            raise _unavailable(requested) from None
    from taichi.lang import impl

    in_force = _arch_name(impl.current_cfg().arch)
    if not _compatible(requested, in_force):     # e.g. a Taichi version that falls back anyway
        ti.reset()
        raise _unavailable(requested, in_force)
    _state.update(initialized=True, arch=in_force, requested_arch=requested, precision=precision,
                  num_threads=int(num_threads) if num_threads else None, debug=bool(debug), adopted=False)
    return settings()


def _memoize_position_info() -> None:
    """Make Taichi's front end format each source position once per process.

    Taichi 1.7 attaches to every statement it builds a text naming its source position (file,
    line, the line with a ``^^^`` marker, wrapped with ``textwrap``) for error messages. An
    unrolled ``ti.static`` loop builds the same source node many times: for the elastic Hessian
    of linear tets about 65,000 ``textwrap.wrap`` calls, half the front end's time (which the
    offline cache cannot keep). The text depends only on the position, the node's kind and the
    source lines, so it is memoised on exactly those: the same text, at once. Taichi versions
    without ``ASTTransformerContext.get_pos_info`` are left alone.
    """
    try:
        from taichi.lang.ast import ast_transformer_utils
    except ImportError:  # pragma: no cover - another Taichi layout
        return
    context = getattr(ast_transformer_utils, "ASTTransformerContext", None)
    original = getattr(context, "get_pos_info", None)
    if original is None or getattr(original, "memoized_by_tiruntime", False):
        return
    texts = {}

    def get_pos_info(self, node):
        # the same node object comes back at every unrolled iteration: its text rides on it,
        # tagged with the context it was made in (file, offsets, function)
        context_key = (self.file, self.lineno_offset, self.indent, self.func.func.__name__)
        seen = getattr(node, "_tiruntime_position", None)
        if seen is not None and seen[0] == context_key:
            return seen[1]
        try:
            body = getattr(node, "body", None)
            first = body[0].lineno if isinstance(body, list) and body else None
            key = (*context_key, type(node).__name__, node.lineno, node.end_lineno, node.col_offset,
                   node.end_col_offset, first, tuple(self.src[node.lineno - 1:max(node.end_lineno, node.lineno)]))
        except (AttributeError, TypeError):
            return original(self, node)
        text = texts.get(key)
        if text is None:
            text = texts[key] = original(self, node)
        node._tiruntime_position = (context_key, text)
        return text

    get_pos_info.memoized_by_tiruntime = True
    get_pos_info.original, get_pos_info.texts = original, texts
    context.get_pos_info = get_pos_info


def _unavailable(requested: str, fallback: str = "cpu") -> ArchUnavailableError:
    what = ("Taichi arch 'gpu': none of cuda, vulkan, metal" if requested == "gpu"
            else f"Taichi arch {requested!r}")
    return ArchUnavailableError(
        f"{what} is not available on this machine (available: {fallback}); "
        f"use arch 'cpu', or 'auto' for the best available backend")


def _check_same(requested, precision, num_threads, debug):
    s = _state
    diffs = []
    if requested is not None and not _compatible(requested, s["arch"]):
        diffs.append(f"arch {requested!r} (in force: {s['arch']!r})")
    if precision is not None and precision != s["precision"]:
        diffs.append(f"precision {precision!r} (in force: {s['precision']!r})")
    if num_threads is not None and not s["adopted"] and num_threads != s["num_threads"]:
        diffs.append(f"num_threads {num_threads} (in force: {s['num_threads'] or 'all cores'})")
    if debug is not None and bool(debug) != s["debug"]:
        diffs.append(f"debug {bool(debug)} (in force: {s['debug']})")
    if diffs:
        raise RuntimeConflictError(
            "Taichi is already initialised in this process; it cannot be re-initialised with "
            + ", ".join(diffs) + ". Call init() once, before anything uses Taichi")


def ensure_initialized() -> dict:
    """Initialise with the defaults (``$SOFTSIM_ARCH`` or cpu, float64) unless already done."""
    _adopt_existing()
    if not _state["initialized"]:
        init()
    return settings()


def settings() -> dict:
    """The settings in force.

    Returns
    -------
    dict
        ``initialized`` (bool), ``arch`` (backend in force: ``"cpu"``, ``"cuda"``, ...),
        ``requested_arch`` (as asked, e.g. ``"auto"``; None when adopted), ``precision``,
        ``num_threads`` (None: all cores), ``debug``, ``adopted`` (True when the application
        had called ``ti.init`` itself).
    """
    _adopt_existing()
    return dict(_state)
