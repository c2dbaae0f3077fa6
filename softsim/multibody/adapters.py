"""Adapters that put a term, constraint or fixed region of one body of a
:class:`~softsim.multibody.BodySet` into the set's dofs.

A part made for body k (its elasticity, a cable, a fixed box: anything attached to that
:class:`~softsim.body.SoftBody`) sees only that body's positions, ``x[offsets[k]:offsets[k+1]]``;
its gradient dofs, Jacobians, Hessian patterns and fixed vertices are moved by ``3 offsets[k]``
(``offsets[k]`` for vertices). Element-block Hessians (elasticity, stiffness damping) are
gathered by a stiffness assembler of the body alone (the same fixed-order kernel as a one-body
scene) into the values of a sparse pattern of the set: bodies' dofs never mix, so the pattern is
the body's own, shifted.
"""
import numpy as np

from ..constraints.base import Constraint, Dirichlet, PotentialForce
from ..terms.base import Term
from ..terms.pattern import Assembled, ElementBlocks, ElementPattern, Pattern


class _Slice:
    """Body k's rows of the set's (n, 3) arrays and its dof shift."""

    def __init__(self, body_set, k):
        self.body_set, self.index = body_set, int(k)
        self.body = body_set.bodies[k]
        self.rows = body_set.vertex_slice(k)
        self.vertex_offset = int(body_set.offsets[k])
        self.dof_offset = 3 * self.vertex_offset
        self.all_dofs = np.arange(self.dof_offset, self.dof_offset + self.body.n_dofs)

    def local(self, x):
        return np.asarray(x)[self.rows]

    def dofs(self, dofs):
        """The set's dofs of the body's ``dofs`` (an int array or the dense slice)."""
        if isinstance(dofs, slice):
            return self.all_dofs[dofs]
        return np.asarray(dofs, dtype=np.int64) + self.dof_offset


class OnBodyTerm(Term):
    """A :class:`~softsim.terms.Term` of body k of a body set, acting on the set's dofs.

    Parameters
    ----------
    term : Term
        A term whose positions are body k's (its elasticity, a cable's force, stiffness damping).
    body_set : BodySet
    k : int
    """

    def __init__(self, term, body_set, k):
        self.term, self.on = term, _Slice(body_set, k)
        self.dynamic = term.dynamic
        self.needs_projection = term.needs_projection
        self.internal_force = term.internal_force
        self.name = getattr(term, "name", type(term).__name__)
        self._assembler = None
        self._pattern = self._inner_key = None

    def __getattr__(self, name):   # the wrapped term's own API (a cable force's tension, ...)
        if name in ("term", "on"):
            raise AttributeError(name)
        return getattr(self.term, name)

    # ------------------------------------------------------------------ values
    def energy(self, x):
        return self.term.energy(self.on.local(x))

    def gradient(self, x):
        d, v = self.term.gradient(self.on.local(x))
        return self.on.dofs(d), v

    def roundoff_force(self):
        return self.term.roundoff_force()

    def _body_assembler(self):
        if self._assembler is None:
            from ..solver.assembly import StiffnessAssembler   # the body's own element pattern
            self._assembler = StiffnessAssembler(self.on.body)
        return self._assembler

    def pattern(self):
        inner = self.term.pattern()
        if inner is None:
            self._pattern = None
            return None
        key = inner.key() if self.dynamic and not isinstance(inner, ElementPattern) else id(inner)
        if self._pattern is None or key != self._inner_key:
            self._inner = inner
            if isinstance(inner, ElementPattern):
                a = self._body_assembler()
                rows, cols = a.rows, a.cols
            else:
                rows, cols = inner.rows, inner.cols
            s = self.on.dof_offset
            self._pattern, self._inner_key = Pattern(rows + s, cols + s), key
        return self._pattern

    def hessian(self, x, project=False):
        h = self.term.hessian(self.on.local(x), project)
        if h is None:
            return None
        if isinstance(h, ElementBlocks):
            a = self._body_assembler()
            src = h.source
            if isinstance(src, np.ndarray):
                vals = a.element_data(element_hessians=src)
            elif src is None:
                vals = a.element_data()
            else:
                vals = a.element_data(source=src)
            return vals * h.scale if h.scale != 1.0 else vals
        if isinstance(h, Assembled):      # values in the body assembler's pattern (bound below)
            return np.asarray(h.values, float)
        return self._inner.take(h)

    # ------------------------------------------------------------------ line search, hooks
    def max_step(self, x, dx):
        return self.term.max_step(self.on.local(x), self.on.local(dx))

    def is_valid(self, x):
        return self.term.is_valid(self.on.local(x))

    def check_valid(self, x, where=""):
        self.term.check_valid(self.on.local(x), f"{where}{self.on.body_set.names[self.on.index]}: ")

    def explain_invalid(self, rejected, trials):
        return self.term.explain_invalid(rejected, trials)

    def bind(self, assembly):
        inner = self.term.pattern()
        self.term.bind(self._body_assembler() if isinstance(inner, ElementPattern) else assembly)

    def begin_solve(self, x):
        self.term.begin_solve(self.on.local(x))

    def end_solve(self, x):
        self.term.end_solve(self.on.local(x))

    def solution_changed(self, x):
        self.term.solution_changed(self.on.local(x))

    def set_load_fraction(self, fraction):
        self.term.set_load_fraction(fraction)

    def commit(self):
        self.term.commit()

    def node_rotations(self):
        return self.term.node_rotations()


class OnBodyForce(OnBodyTerm, PotentialForce):
    """A :class:`~softsim.constraints.PotentialForce` part (gravity of one body, a cable under
    force control) of body k, in the set's dofs."""

    def energy(self, x):
        return OnBodyTerm.energy(self, x)

    def gradient(self, x):
        return OnBodyTerm.gradient(self, x)

    def pattern(self):
        return OnBodyTerm.pattern(self)

    def hessian(self, x, project=False):
        return OnBodyTerm.hessian(self, x, project)


class OnBodyConstraint(Constraint):
    """A :class:`~softsim.constraints.Constraint` (a cable under displacement control) of body k,
    in the set's dofs; its multiplier and active flag are the wrapped constraint's."""

    def __init__(self, constraint, body_set, k):
        self.constraint, self.on = constraint, _Slice(body_set, k)
        self.unilateral = constraint.unilateral
        self.dynamic = constraint.dynamic
        self.name = constraint.name
        self._pattern = None

    multiplier = property(lambda self: self.constraint.multiplier,
                          lambda self, v: setattr(self.constraint, "multiplier", v))
    active = property(lambda self: self.constraint.active, lambda self, v: setattr(self.constraint, "active", v))

    def value(self, x):
        return self.constraint.value(self.on.local(x))

    def jacobian(self, x):
        d, v = self.constraint.jacobian(self.on.local(x))
        return self.on.dofs(d), v

    def hessian_dofs(self):
        d = self.constraint.hessian_dofs()
        return None if d is None else self.on.dofs(d)

    def hessian_structure(self):
        return self.constraint.hessian_structure()

    def pattern(self):
        inner = self.constraint.pattern()
        if inner is None:
            return None
        if self._pattern is None or self._pattern[0] is not inner:
            s = self.on.dof_offset
            shifted = Pattern(inner.rows + s, inner.cols + s)
            shifted.take = inner.take
            self._pattern = (inner, shifted)
        return self._pattern[1]

    def hessian(self, x):
        return self.constraint.hessian(self.on.local(x))

    def scale(self):
        return self.constraint.scale()


class OnBodyDirichlet(Dirichlet):
    """A :class:`~softsim.constraints.Dirichlet` part (a fixed or moving region) of body k, with
    its vertices in the set's numbering."""

    def __init__(self, region, body_set, k):
        self.region, self.on = region, _Slice(body_set, k)
        self.name = getattr(region, "name", "fixed")

    enabled = property(lambda self: self.region.enabled)
    targets = property(lambda self: self.region.targets)
    axes = property(lambda self: self.region.axes)

    @property
    def vertices(self):
        return np.asarray(self.region.vertices, dtype=np.int64) + self.on.vertex_offset


def on_body(part, body_set, k):
    """The adapter of a primitive part (term, constraint or Dirichlet region) of body k."""
    if isinstance(part, PotentialForce):
        return OnBodyForce(part, body_set, k)
    if isinstance(part, Constraint):
        return OnBodyConstraint(part, body_set, k)
    if isinstance(part, Dirichlet):
        return OnBodyDirichlet(part, body_set, k)
    if isinstance(part, Term):
        return OnBodyTerm(part, body_set, k)
    raise TypeError(f"cannot place a {type(part).__name__} on one body of a body set")
