"""A term's Hessian as an operator: "apply me" (``H @ v``) without forming H.

:meth:`Term.hessian_operator <softsim.terms.base.Term.hessian_operator>` returns one of these (or
None: the term can only be assembled). An operator acts on a vector over every dof (3 n,) m and
returns (3 n,) N, like scipy's ``LinearOperator`` (``shape``, ``@``, :meth:`Operator.matvec`).
A solver sums the operators of its terms with :func:`sum_operators`: neighbouring operators that
know a cheaper joint form (:meth:`Operator.fuse`: per-element stiffnesses of one element, applied
in one kernel) are fused first, so the solver never needs to know what a term is.
"""
import numpy as np


class Operator:
    """y = H v from a function (``matvec``) over every dof.

    Parameters
    ----------
    n_dofs : int
    matvec : callable
        (3 n,) m -> (3 n,) N.
    """

    def __init__(self, n_dofs, matvec):
        self.shape = (int(n_dofs), int(n_dofs))
        self._matvec = matvec

    def matvec(self, v) -> np.ndarray:
        return self._matvec(v)

    def __matmul__(self, v):
        return self.matvec(v)

    def fuse(self, other):
        """An operator applying ``self + other`` more cheaply than the two apart, or None (default)."""
        return None


class ElementStiffnessOperator(Operator):
    """H = s Σ_e B_eᵀ C_e B_e with per-element stiffnesses C_e of an element type that has
    matrix-free products (:mod:`softsim.elements.products`): one kernel and a fixed-order gather.

    Parameters
    ----------
    element : softsim.elements.Element
    values : Taichi ndarray or callable
        The packed C of every element (m·45 values), or a function of no arguments that makes them
        (called on first use: a fused sum never makes them).
    scale : float
        s.
    """

    def __init__(self, element, values, scale=1.0):
        super().__init__(3 * element.n_vertices, None)
        self.element, self._values, self.scale = element, values, float(scale)

    def values(self):
        """The packed C (made on first use where given as a function)."""
        if callable(self._values):
            self._values = self._values()
        return self._values

    def matvec(self, v):
        y = self.element.stress_product(v, self.values())
        if self.scale != 1.0:
            y *= self.scale
        return y

    def fuse(self, other):
        """self + other in one stiffness of the element (``element.sum_buffer()``)."""
        if not (isinstance(other, ElementStiffnessOperator) and other.element is self.element):
            return None
        out = self.element.sum_buffer()
        self.element.combine_stiffness(self.scale, self.values(), other.scale, other.values(), out)
        return ElementStiffnessOperator(self.element, out)


class ElasticStiffnessOperator(ElementStiffnessOperator):
    """The elastic Hessian of an element at its displacements, C_e = V_e ∂P/∂F(F_e): fused with
    another stiffness of the same element in one pass (``element.stiffness_sum``; C_elastic is
    never stored on its own)."""

    def __init__(self, element, scale=1.0):
        super().__init__(element, element.stiffness, scale)

    def fuse(self, other):
        if not (isinstance(other, ElementStiffnessOperator) and other.element is self.element):
            return None
        if callable(self._values):     # not made yet: the fused kernel computes it in the sum
            out = self.element.sum_buffer()
            self.element.stiffness_sum(self.scale, other.scale, other.values(), out)
            return ElementStiffnessOperator(self.element, out)
        return super().fuse(other)


def sum_operators(operators):
    """The operators in order, neighbours fused where they can be (:meth:`Operator.fuse`)."""
    fused = []
    for op in operators:
        joint = fused[-1].fuse(op) if fused else None
        if joint is None:
            fused.append(op)
        else:
            fused[-1] = joint
    return fused
