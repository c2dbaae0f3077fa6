"""The `Term` protocol: one additive part of the potential that the solvers minimise.

Every term contributes an energy E_t(x) (J) to the objective Φ(x) = Σ_t E_t(x) of a solve, its
gradient ∂E_t/∂x (N) and its Hessian ∂²E_t/∂x² (N/m). Elasticity, inertia, Rayleigh damping,
gravity, point loads and force-controlled cables are terms; constraints (displacement-controlled
cables) and Dirichlet regions are not (they keep their own protocol in
:mod:`softsim.constraints.base`). This is PolyFEM's ``Form`` (value, first/second derivative,
``max_step_size``, ``is_step_valid``, ``init``/``solution_changed``), adapted to softsim's fixed
sparsity pattern and bit-reproducible assembly.

Conventions
-----------
Positions ``x`` are the (n, 3) array of current vertex positions in metres, the degrees of
freedom are ``dof = 3 * vertex + axis``.

- **Gradient**: always sparse, ``(dofs, values)`` with ``values[k] = ∂E/∂x[dofs[k]]``. ``dofs`` is an
  int array of distinct dofs, or :data:`ALL_DOFS` (``slice(None)``) for a dense gradient over all
  ``3 n`` dofs in dof order (the solver then adds it without indexing).
- **Hessian**: :meth:`Term.pattern` returns the term's sparsity pattern (one of
  :mod:`softsim.terms.pattern`: :class:`~softsim.terms.pattern.Pattern` (COO, upper triangle),
  :class:`~softsim.terms.pattern.BlockPattern` (a dense block on a few dofs, with a mask),
  :class:`~softsim.terms.pattern.DiagonalPattern`, :class:`~softsim.terms.pattern.ElementPattern`
  ((3k)×(3k) blocks on the body's k-node elements)) or None when the Hessian is zero. :meth:`Term.hessian`
  returns the values in the form of that pattern (see each pattern class). A pattern is
  *static* (the default: the same for the life of the term, built into the stiffness pattern
  once) unless the term sets ``dynamic = True``; a dynamic pattern is asked for again at the
  start of every solve (contact: the set of close pairs) and may change between solves, not
  within one.

- **Hessian operator** (optional): :meth:`Term.hessian_operator` returns the Hessian as an
  operator, ``H @ v`` over all dofs (:mod:`softsim.terms.operator`), for matrix-free Krylov
  solves; None (the default) when it can only be assembled. A term on the body's elements asks
  the body's element for it (the elastic term: the element's per-element stiffnesses, fused with
  the stiffness damping of the same element into one kernel by
  :func:`~softsim.terms.operator.sum_operators`); the solver only sums operators.

The protocol, in full (every method has a default except :meth:`Term.energy` and
:meth:`Term.gradient`):

=====================  ==========================================================================
values                 :meth:`~Term.energy`, :meth:`~Term.gradient`, :meth:`~Term.pattern`,
                       :meth:`~Term.hessian`, :meth:`~Term.hessian_operator`
line search            :meth:`~Term.max_step`, :meth:`~Term.is_valid`, :meth:`~Term.check_valid`,
                       :meth:`~Term.explain_invalid`
one solve              :meth:`~Term.bind`, :meth:`~Term.begin_solve`, :meth:`~Term.solution_changed`,
                       :meth:`~Term.end_solve`
loads                  :meth:`~Term.set_load_fraction`, :meth:`~Term.commit`
convergence            :meth:`~Term.roundoff_force`
flags                  ``dynamic``, ``needs_projection``, ``internal_force``
=====================  ==========================================================================

Hooks of one solve, in order: :meth:`Term.bind` and :meth:`Term.begin_solve` once (lagged
quantities: friction, the damping matrix at the start of a time step), then for every trial point
:meth:`Term.solution_changed`, :meth:`Term.energy`, :meth:`Term.gradient` (and :meth:`Term.hessian`
at accepted points, or :meth:`Term.hessian_operator` where a matrix-free solve asks for products
instead), :meth:`Term.max_step` bounds each line search and :meth:`Term.is_valid`
rejects trial points; :meth:`Term.end_solve` once at the end (also when the solve fails).
Load stepping calls :meth:`Term.set_load_fraction`; a converged solve :meth:`Term.commit`.

The solver sees a term only through this protocol: it never calls the body's kernels nor asks
what a term is (``tests/test_layering.py`` checks it).
"""
import numpy as np

from ..errors import InvertedElementError

#: ``dofs`` of a dense gradient over every dof, in dof order (``g[ALL_DOFS] += values``).
ALL_DOFS = slice(None)


class Term:
    """One additive part of the potential energy (see the module docstring).

    Attributes
    ----------
    dynamic : bool
        Whether :meth:`pattern` may change between solves (default False: static).
    needs_projection : bool
        Whether the Hessian may be indefinite and must be projected to SPD when the solver
        regularises by projection (:meth:`hessian` is then called with ``project=True``).
    internal_force : bool
        Whether the gradient is an internal (elastic) force: the solver's force scale takes the
        norm of the internal forces and of the external ones separately.
    """

    dynamic = False
    needs_projection = False
    internal_force = False

    # ------------------------------------------------------------------ values
    def energy(self, x: np.ndarray) -> float:
        """Energy at positions ``x`` (n, 3) m, in J."""
        raise NotImplementedError(f"{type(self).__name__}.energy")

    def gradient(self, x: np.ndarray):
        """``(dofs, values)``: ∂E/∂x in N on the listed dofs (or :data:`ALL_DOFS`)."""
        raise NotImplementedError(f"{type(self).__name__}.gradient")

    def pattern(self):
        """Sparsity pattern of the Hessian (a :mod:`softsim.terms.pattern` object) or None when
        the Hessian is zero."""
        return None

    def hessian(self, x: np.ndarray, project: bool = False):
        """Hessian values in the form of :meth:`pattern` (N/m), or None (zero at this x).
        ``project=True`` (only asked of terms with ``needs_projection``): the nearest SPD
        Hessian (per element / block)."""
        return None

    def hessian_operator(self, x: np.ndarray):
        """The Hessian at ``x`` as an operator (:class:`~softsim.terms.operator.Operator`:
        ``H @ v`` for v (3 n,) m over every dof, (3 n,) N; the unprojected Hessian of
        :meth:`hessian`), or None (default): the term can only be assembled, and a solver that
        wants products assembles the whole matrix instead."""
        return None

    def roundoff_force(self) -> float:
        """The round-off floor of the term's gradient, N (an elastic force: ε times the sum of the
        element force magnitudes); default 0. The solver's convergence test stops demanding a
        smaller residual than the largest floor of its terms."""
        return 0.0

    # ------------------------------------------------------------------ line search
    def max_step(self, x: np.ndarray, dx: np.ndarray) -> float:
        """Largest admissible fraction α ∈ (0, 1] of the step ``dx`` (n, 3) m from ``x`` (CCD for
        contact). Default 1."""
        return 1.0

    def is_valid(self, x: np.ndarray) -> bool:
        """Whether the term can be evaluated at ``x`` (e.g. no inverted element for a material
        that cannot represent inversion). Default True."""
        return True

    def check_valid(self, x: np.ndarray, where: str = ""):
        """Raise :class:`~softsim.errors.InvertedElementError` naming the problem when ``x`` is not
        valid (called at the start of a solve)."""
        if not self.is_valid(x):
            raise InvertedElementError(f"{where}{type(self).__name__} cannot be evaluated at the start of the solve")

    def explain_invalid(self, rejected: int, trials: int) -> str:
        """Why ``rejected`` of ``trials`` line-search points were not valid (for the solver's error)."""
        return f"; {rejected} of {trials} trial steps were not valid for {type(self).__name__}"

    # ------------------------------------------------------------------ hooks
    def begin_solve(self, x: np.ndarray):
        """Called once at the start of every solve at the starting positions."""

    def end_solve(self, x: np.ndarray):
        """Called once at the end of every solve (converged or not) at the final positions."""

    def bind(self, assembly):
        """Called with the solver's stiffness assembly (a
        :class:`~softsim.solver.assembly.StiffnessAssembler`: its global pattern ``rows``,
        ``cols``, ``indptr`` and :meth:`gather` of element blocks) before :meth:`begin_solve`, for
        terms whose values live in that pattern (:class:`~softsim.terms.pattern.Assembled`)."""

    def solution_changed(self, x: np.ndarray):
        """Called by the solver whenever the unknowns changed, before any value at ``x``."""

    def set_load_fraction(self, fraction: float):
        """Apply ``fraction`` in [0, 1] of the change requested since the last commit."""

    def commit(self):
        """Record the current settings as converged."""
