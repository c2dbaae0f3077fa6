"""The linearised equilibrium: the Hessian K of the scene's potential at a solved state, on the
free dofs, and solves with it.

K = Σ_t ∇²E_t + Σ_i T_i ∇²c_i is assembled by the static solver's own
:class:`~softsim.solver.problem.Problem` at the current positions and multipliers (the matrix its
Newton iterations factorise, here at the converged point). Solves ``K Z = R`` (many right-hand
sides) either

- **reuse**: with the factorisation of the static solver's last Newton iteration (kept by
  :class:`~softsim.solver.strategy.recording.KeepsLastFactorization`, see
  :func:`keep_last_factorization`) as the preconditioner of iterative refinement,
  Z ← Z + M⁻¹ (R − K Z), to a relative residual of ``tolerance`` per column: that matrix is K at
  a point one (quadratically small) Newton step away, so a few sweeps reach round-off; or
- **fresh**: a new factorisation of K (its own linear solver, so no factorisation the static
  solver keeps is overwritten),

the first where it is there and contracts, the second otherwise (:attr:`EquilibriumSystem.how`
says which, :attr:`EquilibriumSystem.sweeps` how many refinement sweeps).
"""
import time
import weakref

import numpy as np

from ..solver.strategy.recording import KeepsLastFactorization

_FRESH_SOLVERS = weakref.WeakKeyDictionary()   # scene -> the linear solver of fresh factorisations


def keep_last_factorization(scene) -> KeepsLastFactorization:
    """Make the scene's static solver keep the factorisation of its last Newton iteration (its step
    strategy wrapped, the steps unchanged); returns the wrapper. Idempotent."""
    newton = scene.static_solver.newton
    if not isinstance(newton.strategy, KeepsLastFactorization):
        newton.strategy = KeepsLastFactorization(newton.strategy)
    return newton.strategy


def _fresh_solver(scene):
    solver = _FRESH_SOLVERS.get(scene)
    if solver is None:
        from ..solver.linear import make_linear_solver
        solver = _FRESH_SOLVERS[scene] = make_linear_solver("auto")
    return solver


class EquilibriumSystem:
    """K at the scene's current (solved) state on the free dofs (see the module docstring).

    Parameters
    ----------
    scene : Scene
    reuse : bool
        Try the last Newton factorisation first (default True).
    tolerance : float
        Relative residual of each refined column.
    newton : Newton, optional
        Whose problem (terms, constraints) the equilibrium is of: the static solver's by default,
        an integrator's for a time step (its inertia and damping terms included).
    floor : float
        A refinement that stops contracting below this relative residual has reached the
        round-off floor of the products with K (1e-11 to 1e-10 on the trunk) and is accepted.
    max_sweeps : int
        Refinement sweeps before falling back to a fresh factorisation.

    Attributes
    ----------
    problem : Problem
        The static solver's problem, set up for the components in effect.
    free : (f,) int ndarray
        The free dofs (rows and columns of K).
    x : (n, 3) ndarray
        The positions, m.
    multipliers : (k,) ndarray
        The multipliers of ``problem.constraints`` (0 where inactive).
    active : (k,) bool ndarray
    """

    def __init__(self, scene, reuse=True, tolerance=1e-11, max_sweeps=12, floor=1e-9, newton=None):
        self.scene = scene
        self.tolerance, self.max_sweeps, self.floor = float(tolerance), int(max_sweeps), float(floor)
        t0 = time.perf_counter()
        newton = scene.static_solver.newton if newton is None else newton
        p = self.problem = newton.problem
        p.setup()
        fixed = np.zeros(scene.body.n_dofs, dtype=bool)
        for d in p.dirichlet:
            fixed[(3 * d.vertices[:, None] + np.arange(3)).ravel()] = True
        p.free = ~fixed
        p.pattern = p.assembler.reduced(p.free)
        self.free = p.pattern.free
        self.x = scene.body.positions
        self.multipliers = np.array([c.multiplier if c.active else 0.0 for c in p.constraints], float)
        self.active = np.array([bool(c.active) or not c.unilateral for c in p.constraints], bool)
        for t in p.terms:
            t.solution_changed(self.x)
        data = p.assemble(self.x, self.multipliers, self.active)
        self.K_upper = p.matrix(data)
        diag = self.K_upper.diagonal()
        self.K = (self.K_upper + self.K_upper.T).tocsr()
        self.K.setdiag(diag)
        self.assembly_time = time.perf_counter() - t0
        strategy = newton.strategy
        last = getattr(strategy, "last", None) if reuse else None
        self._stored = last.factorization if (last is not None and last.pattern_id == p.pattern.id
                                             and last.factorization.solve is not None) else None
        self._fresh = None
        self.how, self.sweeps, self.solve_time = None, 0, 0.0

    def gradient(self):
        """The objective's gradient g over all dofs at the current positions (N), and the internal
        and external force norms the solver's residual is relative to."""
        p = self.problem
        u = self.x - self.scene.body.rest_positions
        _, g, f_int, f_ext, _ = p.evaluate(u)
        return g, f_int, f_ext

    def _refine(self, R):
        M = self._stored
        Z = M.solve(R)
        scale = np.linalg.norm(R, axis=0)
        scale[scale == 0] = 1.0
        previous = np.inf
        for sweep in range(1, self.max_sweeps + 1):
            E = R - self.K @ Z
            rel = float(np.max(np.linalg.norm(E, axis=0) / scale))
            if rel <= self.tolerance:
                self.sweeps = sweep - 1
                return Z
            if rel > 0.5 * previous:        # not contracting any more
                if rel <= self.floor:          # at the round-off floor of K's products: done
                    self.sweeps = sweep - 1
                    return Z
                return None                    # the stored matrix is too far off

            previous = rel
            Z = Z + M.solve(E)
        return None

    def solve(self, R) -> np.ndarray:
        """Z with K Z = R, R of shape (f,) or (f, m) over :attr:`free`."""
        t0 = time.perf_counter()
        R = np.asarray(R, float)
        single = R.ndim == 1
        R2 = R[:, None] if single else R
        Z = None
        if R2.shape[1] == 0:
            Z, self.how = np.zeros_like(R2), self.how or "none"
        if Z is None and self._stored is not None:
            Z = self._refine(R2)
            if Z is not None:
                self.how = "reused"
        if Z is None:
            if self._fresh is None:
                solver = _fresh_solver(self.scene)
                fact = solver.factorize(self.K_upper, ("sensitivity", self.problem.pattern.id))
                if fact.solve is None:   # not positive definite: pivot (a KKT point on an unstable branch)
                    fact = solver.factorize(self.K_upper, ("sensitivity", self.problem.pattern.id), indefinite=True)
                if fact.solve is None:
                    raise np.linalg.LinAlgError("the equilibrium's stiffness matrix is singular: the sensitivities "
                                                "are undefined (is the body held by a fixed region or a constraint?)")
                self._fresh = fact
            Z = self._fresh.solve(R2).reshape(R2.shape)
            self.how, self.sweeps = "fresh", 0
        self.solve_time += time.perf_counter() - t0
        return Z[:, 0] if single else Z
