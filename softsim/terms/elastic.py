"""Elasticity as a term: the body's hyperelastic energy, computed by the kernels of its element."""
import numpy as np

from .base import ALL_DOFS, Term
from .operator import ElasticStiffnessOperator
from .pattern import ElementBlocks, ElementPattern


class ElasticTerm(Term):
    """E(x) = Σ_e V_e Ψ(F_e) of a :class:`~softsim.body.SoftBody`, J.

    The kernels work on the body's displacements, which the solver sets at full precision
    (see :attr:`SoftBody.displacements`) before it asks for values at ``x``; asked at any other
    ``x`` (a test, a diagnostic) the term moves the body there first. Element Hessians are gathered into the stiffness pattern in a fixed order
    (bit-reproducible); with ``project=True`` every indefinite element block is projected to SPD.

    Parameters
    ----------
    body : SoftBody
    """

    needs_projection = True
    internal_force = True

    def __init__(self, body):
        self.body = body
        self._hessian_held = None   # the body's position buffer elem_hess was last computed for
        self._pattern = None
        self._evaluated = None      # (displacements, energy, gradient) of the last evaluation

    def _at(self, x):
        """Make sure the body holds x (the solver has set it already, at full precision)."""
        if not np.array_equal(x, self.body._positions):
            self.body.positions = x

    def _evaluate(self):
        """Energy and gradient at the body's displacements, from one fused kernel pass, once per
        state: the solver asks for both at every point, and a time step starts where the last
        one's line search ended (the same displacements: nothing is recomputed)."""
        u = self.body._displacements
        version = getattr(self.body, "material_version", 0)
        c = self._evaluated
        if c is None or c[3] != version or not (c[0] is u or np.array_equal(c[0], u)):
            energy, g = self.body.elastic_energy_and_gradient()
            c = self._evaluated = (u, energy, g.ravel(), version)
        return c[1], c[2]

    def energy(self, x):
        self._at(x)
        return self._evaluate()[0]

    def gradient(self, x):
        self._at(x)
        return ALL_DOFS, self._evaluate()[1]

    def pattern(self):
        if self._pattern is None:
            self._pattern = ElementPattern(self.body.mesh.tets, self.body.n_dofs)
        return self._pattern

    def hessian(self, x, project=False):
        self._at(x)
        # (every update of the body's positions replaces its buffer: identity tells staleness)
        if not (project and self._hessian_held is self.body._positions):   # unless elem_hess is current
            self.body.compute_element_hessians()
        if not project:
            self._hessian_held = self.body._positions
            return ElementBlocks(None)
        self._hessian_held = None   # the assembler writes the projected blocks into elem_hess
        return ElementBlocks(self.body.projected_element_hessians())

    def hessian_operator(self, x):
        """The elastic Hessian at ``x`` from the element's per-element stiffnesses (one kernel per
        product; fused with the stiffness damping of the same element), or None where the element
        has no matrix-free products (quadratic elements: assembled)."""
        if not self.body.element.has_products:
            return None
        self._at(x)
        return ElasticStiffnessOperator(self.body.element)

    def node_rotations(self):
        """The rotation of every node at the body's current positions, (n_vertices, 3, 3): what a
        warped preconditioner is turned by (:mod:`softsim.solver.strategy.preconditioner`)."""
        return self.body.nodal_rotations()

    def roundoff_force(self):
        return self.body.element.roundoff_force()

    def is_valid(self, x):
        if self.body.allows_inversion:
            return True
        self._at(x)
        return not bool((self.body.element_determinants() <= 0).any())

    def check_valid(self, x, where=""):
        self._at(x)
        self.body.check_elements(where)

    def explain_invalid(self, rejected, trials):
        body = self.body
        J = body.element_determinants()
        return (f"; {rejected} of {trials} trial steps inverted an element, which "
                f"the {body.model_name} model cannot represent (smallest det F now {J.min():.3g}, "
                f"element {int(np.argmin(J))}): elements are collapsing; the stable_neo_hookean "
                "model resists collapse and survives inversion")
