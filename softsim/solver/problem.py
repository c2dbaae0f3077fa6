"""The nonlinear problem of one solve: the scene's terms and constraints over the free dofs.

A :class:`Problem` is what :class:`~softsim.solver.newton.Newton` iterates on. Its unknowns are
the displacements u = x − X of the free vertices (Dirichlet vertices are held at their targets;
displacements keep their full precision, see :attr:`SoftBody.displacements`) and the
multipliers T of the active constraints. It evaluates

- the objective Φ(x) = Σ_t E_t(x) over its terms (:mod:`softsim.terms`: the body's elasticity,
  the scene's energy terms, the integrator's inertia and damping), and its gradient g;
- the KKT residual r = g + Jᵀ T on the free dofs and the constraint values c;
- the matrix K = Σ_t ∇²E_t + Σ_i T_i ∇²c_i in one fixed sparsity pattern (built once per
  combination of terms and constraints; dynamic term patterns rebuild it between solves);
- the Newton step of the KKT system (:meth:`kkt_step`) and the admissible step and validity
  of a trial point (the terms' ``max_step`` / ``is_valid``).

The scene's components are walked only by :class:`~softsim.scene.Scene`
(:meth:`~softsim.scene.Scene.terms`, :meth:`~softsim.scene.Scene.constraints`,
:meth:`~softsim.scene.Scene.fixed_regions`).
"""
import numpy as np

from ..errors import SolverDivergedError
from ..terms.base import Term
from ..terms.elastic import ElasticTerm
from ..terms.operator import sum_operators
from ..terms.pattern import Assembled, ElementBlocks, ElementPattern
from .assembly import StiffnessAssembler


class Problem:
    """The problem Newton solves on a scene.

    Parameters
    ----------
    scene : Scene
    terms : sequence of Term
        Terms added to the scene's own (an integrator's inertia and damping), last.
    """

    def __init__(self, scene, terms=()):
        self.scene = scene
        self.body = scene.body
        self.extra_terms = list(terms)
        self._assemblers = {}
        mats = self.body.materials.values()
        lo, hi = self.body.mesh.bounding_box()
        # Smallest force scale of the relative test, 1e-6 E L² (E the stiffest material, L the
        # bounding-box diagonal), so that a tiny load does not demand a tiny absolute residual.
        self.force_floor = 1e-6 * max(m.youngs_modulus for m in mats) * float(np.sum((hi - lo) ** 2))
        self.roundoff_force = max([t.roundoff_force() for t in scene.terms()], default=0.0)
        self.terms, self.constraints, self.dirichlet = [], [], []
        #: round every trial point to the positions it stands for (see :meth:`trial`)
        self.round_to_positions = False

    # ------------------------------------------------------------------ structure
    def components(self):
        """(terms, constraints, fixed regions) in effect now."""
        scene = self.scene
        for t in self.extra_terms:
            if not isinstance(t, Term):
                raise TypeError(f"solver terms must be softsim.terms.Term, got {type(t).__name__}")
        return scene.terms() + self.extra_terms, scene.constraints(), scene.fixed_regions()

    def assembler_for(self, terms, constraints):
        """The stiffness pattern for the terms and constraints in effect (cached per combination
        of static patterns, so switching a cable between force and displacement control rebuilds
        nothing; a term with a dynamic pattern rebuilds it when its pattern changed)."""
        owners, patterns = [], []
        for o in terms:
            p = o.pattern()
            if p is not None:
                owners.append(o)
                patterns.append(p)
        for c in constraints:
            p = c.pattern()
            if p is not None:
                owners.append(c)
                patterns.append(p)
        key = tuple((id(o), p.key()) if o.dynamic else id(o) for o, p in zip(owners, patterns))
        if key not in self._assemblers:
            if any(isinstance(k, tuple) for k in key):   # a dynamic pattern: keep only the latest
                for old in [k for k in self._assemblers if any(isinstance(i, tuple) for i in k)]:
                    del self._assemblers[old]
            assembler = StiffnessAssembler(self.body, patterns=[p for p in patterns if not isinstance(p, ElementPattern)])
            slots = {id(o): (None if isinstance(p, ElementPattern) else assembler.slots(p), p)
                     for o, p in zip(owners, patterns)}
            self._assemblers[key] = (assembler, slots)
        return self._assemblers[key]

    def setup(self):
        """Take the components in effect and their stiffness pattern (no other side effect);
        :meth:`begin` does it at the start of every solve."""
        self.terms, self.constraints, self.dirichlet = self.components()
        self.assembler, self._slots = self.assembler_for(self.terms, self.constraints)
        # the matrix sums the element-pattern terms first (elasticity, stiffness damping: whole
        # gathered arrays), then the sparse patterns, each group in term order (a fixed order)
        with_hessian = [t for t in self.terms if id(t) in self._slots]
        self._hessian_terms = ([t for t in with_hessian if self._slots[id(t)][0] is None] +
                               [t for t in with_hessian if self._slots[id(t)][0] is not None])
        self._constraint_slots = [self._slots.get(id(c)) for c in self.constraints]
        for t in self.terms:
            t.bind(self.assembler)
        return self.terms, self.constraints, self.dirichlet

    def begin(self, where=""):
        """Set up one solve: the components in effect, the pattern, the Dirichlet values in u, the
        free dofs, the multipliers; calls every term's ``bind`` and ``begin_solve``."""
        body = self.body
        self.where = where
        self.setup()
        X = body.rest_positions
        u = body.displacements
        fixed = np.zeros(body.n_dofs, dtype=bool)
        for d in self.dirichlet:
            d.apply_to(u, rest=X)
            fixed[d.fixed_dofs()] = True
        self.free = ~fixed
        self.pattern = self.assembler.reduced(self.free)
        if len(self.pattern.free) == 0:
            raise SolverDivergedError(f"{where}every vertex is fixed; nothing to solve")
        T = np.array([c.multiplier if c.active else 0.0 for c in self.constraints], dtype=float)
        active = np.array([c.active or not c.unilateral for c in self.constraints], dtype=bool)
        body.displacements = u
        x = body.positions
        for t in self.terms:
            t.solution_changed(x)
            t.begin_solve(x)
        return u, T, active

    def trial(self, u, alpha, dx):
        """The displacements u + α dx of a line-search trial point, (n, 3) m.

        With ``round_to_positions`` they are rounded to the positions they stand for,
        (X + u) − X: the displacements a state restored from its positions has. An integrator
        that starts each step from its positions (so that a restored run repeats the original bit
        for bit) then starts from the very bits its last trial point was evaluated at, and the
        elastic energy and gradient found there are reused rather than computed again. The
        price is a residual floor of one position ulp (‖K‖ ε |x|), far below a time step's
        tolerance.
        """
        ut = u + alpha * dx
        if self.round_to_positions:
            X = self.body.rest_positions
            ut = (X + ut) - X
        return ut

    def restore(self, u):
        """Put the body back at displacements u (a rejected line search)."""
        self.body.displacements = u
        x = self.body.positions
        for t in self.terms:
            t.solution_changed(x)
        return x

    def end(self, u, T, active):
        """Finish a solve at displacements u: the body holds them, the constraints get their
        multipliers and active flags."""
        self.restore(u)
        for i, c in enumerate(self.constraints):
            c.multiplier = float(T[i]) if active[i] else 0.0
            c.active = bool(active[i])

    def end_solve(self):
        """Every term's ``end_solve`` hook at the body's positions (once per solve, also when it
        failed)."""
        x = self.body.positions
        for t in self.terms:
            t.solution_changed(x)
            t.end_solve(x)

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, u, terms=None):
        """Objective, gradient (all dofs), internal and external force norms at displacements u
        (set on the body at full precision), and the positions x = X + u."""
        body = self.body
        body.displacements = u
        x = body.positions
        energy = 0.0
        g = np.zeros(body.n_dofs)
        f_int = f_ext = 0.0
        for t in self.terms if terms is None else terms:
            t.solution_changed(x)
            energy += t.energy(x)
            d, v = t.gradient(x)
            g[d] += v
            if t.internal_force:
                f_int += float(np.dot(v, v))
            else:
                f_ext += float(np.dot(v, v))
        return energy, g, np.sqrt(f_int), np.sqrt(f_ext), x

    def energy(self, x):
        """Φ(x) = Σ_t E_t(x), J: what the solver minimises (constraints add no energy)."""
        u = np.asarray(x, float) - self.body.rest_positions
        return self.evaluate(u)[0]

    def is_valid(self, x) -> bool:
        return all(t.is_valid(x) for t in self.terms)

    def check_valid(self, x):
        """Raise :class:`~softsim.errors.InvertedElementError` (naming the problem) if a term
        cannot be evaluated at x."""
        for t in self.terms:
            t.check_valid(x, self.where)

    def max_step(self, x, dx) -> float:
        """The largest step fraction every term admits along dx (n, 3) m, at most 1."""
        alpha = 1.0
        for t in self.terms:
            alpha = min(alpha, float(t.max_step(x, dx)))
        return alpha

    def explain_invalid(self, x, rejected, trials) -> str:
        return "".join(t.explain_invalid(rejected, trials) for t in self.terms if not t.is_valid(x))

    # ------------------------------------------------------------------ constraints, residual
    def constraint_state(self, x):
        vals = np.array([c.value(x) for c in self.constraints], dtype=float)
        jacs = [c.jacobian(x) for c in self.constraints]
        return vals, jacs

    def residual(self, g, vals, jacs, T, active, f_int, f_ext):
        """KKT residual r = g + Jᵀ T, its relative norm on the free dofs, the largest relative
        constraint violation; also sets ``roundoff_rel``, the round-off floor relative to the
        force scale."""
        r = g.copy()
        f_c = 0.0
        for i, (d, v) in enumerate(jacs):
            if active[i]:
                r[d] += T[i] * v
                f_c += abs(T[i]) * float(np.linalg.norm(v))
        scale = max(f_int, f_ext, f_c, self.force_floor)
        rel = float(np.linalg.norm(r[self.free])) / scale
        self.roundoff_rel = self.roundoff_force / scale
        cviol = max([abs(vals[i]) / self.constraints[i].scale() for i in range(len(vals)) if active[i]], default=0.0)
        return r, rel, cviol

    def activate_violated(self, vals, active) -> bool:
        """Make slack unilateral constraints that are violated (c > 0) active; whether any was."""
        changed = False
        for i, c in enumerate(self.constraints):
            if c.unilateral and not active[i] and vals[i] > 0:
                active[i] = True
                changed = True
        return changed

    # ------------------------------------------------------------------ the matrix
    def assemble(self, x, T, active, project=False, terms=None) -> np.ndarray:
        """CSR values (upper triangle, all dofs) of K at x; ``project``: the terms that need it
        contribute their SPD-projected Hessians. ``terms``: only these terms' Hessians (and no
        constraint's; for diagnostics and tests)."""
        assembler = self.assembler
        data = None
        blocks = []   # element-block sources still to gather: (Taichi ndarray or None, scale)
        for t in self._hessian_terms if terms is None else [t for t in self._hessian_terms if t in terms]:
            h = t.hessian(x, True) if project and t.needs_projection else t.hessian(x)
            if h is None:
                continue
            if isinstance(h, ElementBlocks):
                src = h.source
                if isinstance(src, np.ndarray):   # explicit blocks are written into elem_hess first
                    vals = assembler.element_data(src)
                    if h.scale != 1.0:
                        vals *= h.scale
                    data = vals if data is None else data + vals
                else:
                    blocks.append((src, h.scale))
                continue
            if blocks:
                data = self._gather_blocks(blocks, data)
                blocks = []
            if data is None:
                data = np.zeros(assembler.nnz)
            if isinstance(h, Assembled):
                data += h.values
            else:
                slots, pattern = self._slots[id(t)]
                data[slots] += pattern.take(h)
        if blocks:
            data = self._gather_blocks(blocks, data)
        if data is None:
            data = np.zeros(assembler.nnz)
        if terms is not None:
            return data
        for i, c in enumerate(self.constraints):
            entry = self._constraint_slots[i]
            if active[i] and entry is not None and T[i] != 0.0:
                H = c.hessian(x)
                if H is not None:
                    slots, pattern = entry
                    data[slots] += pattern.take(T[i] * H)
        return data

    def _gather_blocks(self, blocks, data):
        """Gather element-block sources [(source, scale), ...] into the CSR values and add them to
        ``data`` (None: start from them): two sources (elasticity and stiffness damping) in one
        pass over the pattern, in term order."""
        assembler = self.assembler
        i = 0
        while i < len(blocks):
            (src, scale) = blocks[i]
            if i + 1 < len(blocks) and scale == 1.0:
                vals = assembler.element_data_sum(src, blocks[i + 1][0], blocks[i + 1][1])
                i += 2
            else:
                vals = assembler.element_data(source=src) if src is not None else assembler.element_data()
                if scale != 1.0:
                    vals *= scale
                i += 1
            data = vals if data is None else data + vals
        return data

    def hessian_operator(self, x, T, active):
        """K at x as a matrix-free operator on the free dofs (``K @ v``, v over ``pattern.free``):
        the terms' :meth:`~softsim.terms.Term.hessian_operator` summed (neighbours fused where they
        can be, :func:`~softsim.terms.operator.sum_operators`); None where a term can only be
        assembled or an active constraint has a Hessian (cables: the caller assembles)."""
        for i, entry in enumerate(self._constraint_slots):
            if active[i] and entry is not None and T[i] != 0.0:
                return None
        operators = []
        for t in self._hessian_terms:
            op = t.hessian_operator(x)
            if op is None:
                return None
            operators.append(op)
        return HessianOperator(sum_operators(operators), self.pattern.free, self.body.n_dofs)

    def full_matrix(self, data):
        """The symmetric sparse matrix over all dofs of assembled values (diagnostics, tests)."""
        return self.assembler.full_matrix(data)

    def matrix(self, data):
        """The free-dof matrix (upper triangle CSR) of assembled values."""
        return self.pattern.matrix(data)

    # ------------------------------------------------------------------ the step
    def kkt_step(self, fact, g, vals, jacs, active):
        """Newton step dx (over all dofs) and the new multipliers T, with the active set updated
        for unilateral constraints whose multiplier would turn negative: K dx = −g − Jᵀ T,
        J dx = −c on the active set, T = 0 elsewhere (Schur complement, one multi-RHS solve)."""
        free, constraints = self.free, self.constraints
        n_free = int(free.sum())
        k = len(constraints)
        Jf = np.zeros((k, len(g)))
        for i, (d, v) in enumerate(jacs):
            Jf[i, d] += v
        Jf = Jf[:, free]
        sol = fact.solve(np.column_stack([-g[free], Jf.T])).reshape(n_free, k + 1)
        u, Y = sol[:, 0], sol[:, 1:]
        active = active.copy()
        T = np.zeros(k)
        for _ in range(k + 1):
            idx = np.flatnonzero(active)
            T[:] = 0.0
            if len(idx):
                T[idx] = np.linalg.solve(Jf[idx] @ Y[:, idx], Jf[idx] @ u + vals[idx])
            negative = [i for i in idx if constraints[i].unilateral and T[i] < 0]
            if not negative:
                break
            active[negative] = False
        dx = np.zeros(len(g))
        dx[free] = u - Y @ T
        self._correction = (Jf, Y) if k else None
        return dx, T, active

    def second_order_correction(self, vals, active):
        """The second-order correction of the last :meth:`kkt_step`'s step (all dofs, or None
        without active constraints): d with K d + Jᵀ μ = 0, J d = −c for the constraint values
        ``vals`` at a trial point, K and J those of the step (its solved Y = K⁻¹Jᵀ: no new
        solve). The step meets the constraints to first order only; along a long step a cable's
        length drifts at second order, and the l1 merit's penalty ν|c| then rejects a step that
        lowers the energy (the Maratos effect): the trial point moved by d meets them to second
        order (Nocedal & Wright, *Numerical Optimization*, §15.6)."""
        if getattr(self, "_correction", None) is None:
            return None
        Jf, Y = self._correction
        idx = np.flatnonzero(active)
        if not len(idx):
            return None
        mu = np.linalg.solve(Jf[idx] @ Y[:, idx], vals[idx])
        d = np.zeros(len(self.free))
        d[self.free] = -Y[:, idx] @ mu
        return d


class HessianOperator:
    """y = K v on the free dofs from the terms' Hessian operators (no matrix formed).

    Parameters
    ----------
    operators : list of Operator
        Operators over every dof (:mod:`softsim.terms.operator`), added in order.
    free : int array
        Free dofs (the operator's rows and columns, in order).
    n_dofs : int
    """

    def __init__(self, operators, free, n_dofs):
        self.operators, self.free = list(operators), np.asarray(free)
        self.n_dofs = int(n_dofs)
        self.shape = (len(self.free), len(self.free))
        self.products = 0

    def __matmul__(self, v):
        full = np.zeros(self.n_dofs)
        full[self.free] = v
        y = None
        for op in self.operators:
            if y is None:
                y = op @ full
            else:
                y += op @ full
        if y is None:
            y = np.zeros(self.n_dofs)
        self.products += 1
        return y[self.free]


def roundoff_force(body) -> float:
    """Round-off floor of the elastic force residual of ``body``, N (its elastic term's
    :meth:`~softsim.terms.ElasticTerm.roundoff_force`: ε ‖Σ_e V_e (μ_e + λ'_e) |B_e,a|‖ over the
    vertices a)."""
    return ElasticTerm(body).roundoff_force()
