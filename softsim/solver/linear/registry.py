"""The registry of linear solvers: name -> solver class (or any zero-argument factory).

Each entry is a class with a ``name``, ``factorize`` (:class:`~.base.LinearSolver`) and a static
``is_available()`` saying whether it can run here (PARDISO needs MKL). ``"auto"`` picks PARDISO
where it loads, else SuperLU.
"""
from .amg import AMGSolver
from .cg import CGSolver
from .pardiso import PardisoSolver
from .splu import ScipySolver
from ..strategy.presets import PRESETS

#: name -> solver class (or factory), in order of preference for ``"auto"`` (the first that
#: loads); the reuse names are step-strategy presets (:mod:`softsim.solver.strategy.presets`).
SOLVERS = {"pardiso": PardisoSolver, "splu": ScipySolver, "cg": CGSolver, "stale": PRESETS["stale"],
           "pardiso_pcg": PRESETS["pardiso_pcg"], "amg": AMGSolver, "stale_warp": PRESETS["stale_warp"],
           "warp_pcg": PRESETS["warp_pcg"], "warp_pcg_fast": PRESETS["warp_pcg_fast"]}
#: other names accepted for a registered solver.
ALIASES = {"scipy": "splu"}
_AUTO = ("pardiso", "splu")


def register_linear_solver(name: str, factory, replace: bool = False):
    """Make ``make_linear_solver(name)`` return ``factory()``.

    Parameters
    ----------
    name : str
    factory : callable
        Zero-argument callable (usually the class) returning an object with ``name`` and
        ``factorize(K_upper, pattern_id=None, indefinite=False)``. An ``is_available()`` attribute,
        if present, is consulted by :func:`available`.
    replace : bool
        Allow overwriting a registered name.
    """
    if not isinstance(name, str) or not name or name == "auto" or name in ALIASES:
        raise ValueError(f"linear solver name must be a new non-empty string other than 'auto' and "
                         f"{sorted(ALIASES)}, got {name!r}")
    if name in SOLVERS and not replace:
        raise ValueError(f"linear solver {name!r} is already registered (pass replace=True)")
    if not callable(factory):
        raise TypeError(f"linear solver factory for {name!r} must be callable, got {type(factory).__name__}")
    SOLVERS[name] = factory


def unregister_linear_solver(name: str):
    """Remove a solver added with :func:`register_linear_solver`."""
    SOLVERS.pop(name, None)


def available() -> list:
    """Names of the registered solvers that can run here (``"auto"`` always can)."""
    return [name for name, factory in SOLVERS.items()
            if getattr(factory, "is_available", lambda: True)()]


def make_linear_solver(name: str = "auto"):
    """A linear solver by name: ``"auto"`` (PARDISO if available, else SuperLU), ``"pardiso"``,
    ``"splu"`` (alias ``"scipy"``), ``"cg"`` (block-Jacobi preconditioned CG in Taichi kernels,
    :mod:`softsim.solver.linear.cg`), ``"stale"`` (the ``"auto"`` direct solver whose
    factorisations Newton reuses across iterations and time steps: a stale-Hessian Newton,
    :mod:`softsim.solver.strategy.stale`), ``"stale_warp"`` (the same, its stored factorisation
    turned by the node rotations since it was made), ``"pardiso_pcg"`` (CG on the current matrix
    preconditioned by the factorisation of an earlier one), ``"warp_pcg"`` (the same, that
    factorisation turned by the node rotations since it was made), ``"warp_pcg_fast"`` (the same
    to 1e-3 with a single-precision preconditioner: the fast dynamics step), ``"amg"`` (CG preconditioned by
    pyamg's smoothed-aggregation multigrid, :mod:`softsim.solver.linear.amg`), or any name added
    with :func:`register_linear_solver`. A solver object (anything with ``factorize``) is returned
    as it is, so ``linear_solver=`` of the solvers also takes a configured instance. The reuse
    names are step strategies (:mod:`softsim.solver.strategy`) that are also linear solvers.

    Raises
    ------
    ValueError
        For an unknown name; the message lists the registered ones.
    ImportError, OSError
        For ``"pardiso"`` where MKL cannot be loaded.
    """
    if not isinstance(name, str) and callable(getattr(name, "factorize", None)):
        return name   # a solver object, configured by the caller (e.g. warp_pcg(tolerance=1e-3))
    if name == "auto":
        for candidate in _AUTO:
            try:
                return SOLVERS[candidate]()
            except (ImportError, OSError):
                continue
    key = ALIASES.get(name, name)
    if key not in SOLVERS:
        raise ValueError(f"unknown linear solver {name!r}; expected 'auto' or one of "
                         f"{', '.join(repr(n) for n in SOLVERS)} (available here: {', '.join(available())})")
    return SOLVERS[key]()
