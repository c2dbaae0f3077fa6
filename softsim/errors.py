"""Exceptions raised by softsim. Each names the problem in its message.

The command line turns any :class:`SoftsimError` into one readable line and exit code 2.
"""


class SoftsimError(Exception):
    """Base class of every error softsim raises on purpose."""


class MeshError(SoftsimError, ValueError):
    """The mesh (file or arrays) is unusable: missing, malformed, open, inverted, ..."""


class SolverDivergedError(SoftsimError, RuntimeError):
    """A nonlinear solve did not converge.

    Attributes
    ----------
    residual_history : list of float
        Relative residual after each Newton iteration of the failed solve.
    """

    def __init__(self, message, residual_history=()):
        super().__init__(message)
        self.residual_history = list(residual_history)


class IndefiniteMatrixError(SolverDivergedError):
    """A Krylov solve met a matrix that is not positive definite (its stored preconditioner hid
    it). Newton redoes the iteration with its Hessian regularisation (the projected Hessian)."""


class InvertedElementError(SoftsimError, RuntimeError):
    """An element inverted (det F <= 0) under a material that cannot handle it, or NaN appeared."""


class ActuationError(SoftsimError, ValueError):
    """An actuator was asked for something the body cannot do (e.g. an unreachable cable pull)."""


class ConfigError(SoftsimError, ValueError):
    """A configuration file or option is invalid."""
