"""The registry's step strategies by name: settings of :class:`~.stale.StaleNewton` and
:class:`~.krylov.PreconditionedCG`, not classes of their own.

=================  =======================================================================
``"stale"``        stale-Hessian Newton with the ``"auto"`` direct solver
``"stale_warp"``   the same, its stored factorisation turned by the node rotations since
``"pardiso_pcg"``  CG (to 1e-8) preconditioned by the factorisation of an earlier matrix
``"warp_pcg"``     the same to 1e-6, that factorisation turned by the node rotations since
``"warp_pcg_fast"`` the same to 1e-3 with a single-precision preconditioner: the fast dynamics
                   step (on the 19k-tet beam of ``bench_dynamics.py`` the exact
                   one-iteration step to 0.02 % of the tip path at 2.5× its speed, 6.1× at
                   100k tets)
=================  =======================================================================
"""
from .krylov import PreconditionedCG
from .stale import StaleNewton


def stale_warp(base=None, max_contraction=0.25, max_age=None) -> StaleNewton:
    """``"stale_warp"``: :class:`~.stale.StaleNewton` with ``warp=True``."""
    return StaleNewton(base, max_contraction, max_age, warp=True, name="stale_warp")


def warp_pcg(base=None, tolerance=1e-6, max_cg_iterations=8, max_age=None, warm_start=True, matrix_free=True,
             precision="double") -> PreconditionedCG:
    """``"warp_pcg"``: :class:`~.krylov.PreconditionedCG` with ``warp=True`` (CG to 1e-6)."""
    return PreconditionedCG(base, tolerance, max_cg_iterations, max_age, warm_start, matrix_free, precision,
                            warp=True, name="warp_pcg")


def warp_pcg_fast(base=None, tolerance=1e-3, max_cg_iterations=8, max_age=None, warm_start=True, matrix_free=True,
                  precision="single") -> PreconditionedCG:
    """``"warp_pcg_fast"``: :func:`warp_pcg` to 1e-3 with a single-precision PARDISO
    preconditioner (SuperLU in float64 where MKL does not load): the fast dynamics step."""
    return PreconditionedCG(base, tolerance, max_cg_iterations, max_age, warm_start, matrix_free, precision,
                            warp=True, name="warp_pcg_fast")


for _preset in (stale_warp, warp_pcg, warp_pcg_fast):
    _preset.is_available = lambda: True

#: registry name -> factory of the step strategies that are also linear solvers
PRESETS = {"stale": StaleNewton, "pardiso_pcg": PreconditionedCG, "stale_warp": stale_warp, "warp_pcg": warp_pcg,
           "warp_pcg_fast": warp_pcg_fast}
