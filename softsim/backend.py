"""Taichi initialisation: done once per process, with the architecture as a setting.

The runtime has one owner, the neutral package :mod:`tiruntime`, shared with :mod:`learning`
(neither package imports the other); this module re-exports it with softsim's error types.
Nothing in softsim calls ``ti.init`` at import time: the first object that needs Taichi calls
:func:`ensure_initialized`, which uses the settings of an earlier :func:`init` call (by softsim,
by :mod:`learning` or by the application's own ``ti.init``) or the defaults (``arch="cpu"``,
float64). The environment variable ``SOFTSIM_ARCH`` overrides the default architecture
(``cpu``, ``cuda``, ``vulkan``, ``metal``, ``gpu``, ``auto``). A backend that is not available
on this machine is an error (:class:`BackendError`), except with ``auto`` (the best available).
"""
from __future__ import annotations

import tiruntime
from tiruntime import ARCHES, PRECISIONS, settings

from .errors import ConfigError, SoftsimError

__all__ = ["ARCHES", "PRECISIONS", "BackendError", "ensure_initialized", "init", "settings"]


class BackendError(SoftsimError, tiruntime.TaichiRuntimeError):
    """Taichi cannot be initialised as asked: backend not available, or a conflicting re-init.

    Also a :class:`tiruntime.TaichiRuntimeError` (and a ``RuntimeError``).
    """


def init(arch: str | None = None, precision: str | None = None, num_threads: int | None = None,
         debug: bool | None = None) -> dict:
    """Initialise Taichi for softsim.

    Parameters
    ----------
    arch : {"cpu", "cuda", "vulkan", "metal", "gpu", "auto"}, optional
        Taichi backend. Default ``$SOFTSIM_ARCH`` or ``"cpu"``. ``"auto"``: the first available
        of CUDA, Vulkan, Metal, else the CPU (reported by :func:`settings` as ``arch``).
    precision : {"float64", "float32"}, optional
        Default floating-point type of all fields and kernels (default float64).
    num_threads : int, optional
        CPU threads for Taichi's parallel loops (default: all cores).
    debug : bool, optional
        Taichi debug mode (bounds checks); slow.

    Returns
    -------
    dict
        The settings in force (:func:`tiruntime.settings`). Calling again with the same
        settings is a no-op.

    Raises
    ------
    ConfigError
        Unknown arch or precision.
    BackendError
        The backend is not available on this machine, or Taichi is already initialised with
        other settings (Taichi fields cannot survive a re-init).
    """
    return _call(tiruntime.init, arch=arch, precision=precision, num_threads=num_threads, debug=debug)


def ensure_initialized() -> dict:
    """Initialise with the defaults unless Taichi was already initialised; the settings in force."""
    return _call(tiruntime.ensure_initialized)


def _call(function, **kwargs):
    try:
        return function(**kwargs)
    except tiruntime.TaichiRuntimeError as exc:
        raise BackendError(str(exc)) from None
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
