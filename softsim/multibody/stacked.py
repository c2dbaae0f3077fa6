"""One term over every body of a :class:`~softsim.multibody.BodySet`: the bodies' own terms of
one kind (their elasticity, their stiffness damping) side by side.

Bodies share no dof, so the energy is the sum, the gradient and the Hessian pattern are the
bodies' own concatenated (in body order: the pattern stays in CSR order) and the Hessian values
likewise; the solver sees one term, as it does for a single body.
"""
import numpy as np

from ..terms.base import Term
from ..terms.pattern import Pattern
from .adapters import OnBodyTerm


class BodySetTerm(Term):
    """Σ_k E_k(x_k) of one term per body (``terms[k]`` acts on body k of ``body_set``).

    Parameters
    ----------
    terms : sequence of Term
        One per body, each on its body's positions.
    body_set : BodySet
    """

    def __init__(self, terms, body_set):
        terms = list(terms)
        if len(terms) != len(body_set.bodies):
            raise ValueError(f"need one term per body ({len(body_set.bodies)}), got {len(terms)}")
        self.body_set = body_set
        self.parts = [OnBodyTerm(t, body_set, k) for k, t in enumerate(terms)]
        self.terms = terms
        self.dynamic = any(p.dynamic for p in self.parts)
        self.needs_projection = any(p.needs_projection for p in self.parts)
        self.internal_force = all(p.internal_force for p in self.parts)
        self._pattern = self._keys = None

    def energy(self, x):
        return float(sum(p.energy(x) for p in self.parts))

    def gradient(self, x):
        dofs, values = zip(*(p.gradient(x) for p in self.parts))
        return np.concatenate(dofs), np.concatenate(values)

    def roundoff_force(self):
        return max(p.roundoff_force() for p in self.parts)

    def pattern(self):
        patterns = [p.pattern() for p in self.parts]
        keys = tuple(id(p) for p in patterns)
        if self._pattern is None or keys != self._keys:
            present = [p for p in patterns if p is not None]
            if not present:
                self._pattern, self._keys = None, keys
                return None
            self._pattern = Pattern(np.concatenate([p.rows for p in present]), np.concatenate([p.cols for p in present]))
            self._keys = keys
            self._sizes = [0 if p is None else len(p.rows) for p in patterns]
        return self._pattern

    def hessian(self, x, project=False):
        values = []
        for part, size in zip(self.parts, self._sizes):
            if size == 0:
                continue
            h = part.hessian(x, project)
            values.append(np.zeros(size) if h is None else h)
        return np.concatenate(values) if values else None

    def max_step(self, x, dx):
        return min(float(p.max_step(x, dx)) for p in self.parts)

    def is_valid(self, x):
        return all(p.is_valid(x) for p in self.parts)

    def check_valid(self, x, where=""):
        for p in self.parts:
            p.check_valid(x, where)

    def explain_invalid(self, rejected, trials):
        return "".join(p.explain_invalid(rejected, trials) for p in self.parts)

    def bind(self, assembly):
        for p in self.parts:
            p.bind(assembly)

    def begin_solve(self, x):
        for p in self.parts:
            p.begin_solve(x)

    def end_solve(self, x):
        for p in self.parts:
            p.end_solve(x)

    def solution_changed(self, x):
        for p in self.parts:
            p.solution_changed(x)

    def set_load_fraction(self, fraction):
        for p in self.parts:
            p.set_load_fraction(fraction)

    def commit(self):
        for p in self.parts:
            p.commit()

    def node_rotations(self):
        """Every body's node rotations, stacked in the set's vertex order, (n, 3, 3)."""
        return np.concatenate([p.node_rotations() for p in self.parts])

    def set_step(self, x_n, *args):
        """Stiffness damping: start a step at ``x_n`` (the set's (n, 3) positions) on every body."""
        for p in self.parts:
            p.term.set_step(p.on.local(np.asarray(x_n).reshape(-1, 3)), *args)

    def corotated_stiffness(self):
        raise NotImplementedError("corotated_stiffness of a body set: ask each body's term (parts[k].term)")
