"""Finite elements: each element type owns its geometry, masses and kernels.

:class:`~softsim.elements.base.Element` is the interface; :class:`~softsim.elements.linear.LinearTet`
(4 nodes, :mod:`softsim.elements.linear`, kernels in :mod:`softsim.elements.linear_kernels`,
matrix-free products in :mod:`softsim.elements.products`) and
:class:`~softsim.elements.quadratic.QuadraticTet` (10 nodes, :mod:`softsim.elements.quadratic`:
shape functions, quadrature rules, mass matrices; kernels in
:mod:`softsim.elements.quadratic_kernels`) implement it. :func:`element_type` picks the type
from the mesh (:data:`ELEMENTS`, keyed by nodes per element); a
:class:`~softsim.body.SoftBody` keeps the state and delegates to its element.
"""
from ..errors import MeshError
from .base import Element
from .linear import LinearTet
from .quadratic import QuadraticTet

#: Element types by nodes per element.
ELEMENTS = {LinearTet.nodes: LinearTet, QuadraticTet.nodes: QuadraticTet}

__all__ = ["Element", "LinearTet", "QuadraticTet", "ELEMENTS", "element_type"]


def element_type(mesh, order=None, quadrature_degree=None):
    """The element type of ``mesh`` (from ``mesh.tets.shape[1]``), checked against ``order``
    (1: linear, 2: quadratic, None: inferred), and its keyword arguments.

    Returns
    -------
    (type, dict)
        An :class:`Element` subclass and the keyword arguments it takes (``quadrature_degree``).
    """
    nodes = mesh.tets.shape[1] if mesh.tets.ndim == 2 else None
    kind = ELEMENTS.get(nodes)
    if kind is None:
        raise MeshError(f"tets must have 4 (linear) or 10 (quadratic) nodes per element, got shape {mesh.tets.shape}")
    declared = getattr(mesh, "order", kind.order)
    if declared != kind.order:
        raise MeshError(f"mesh.order is {declared} but its tets have {nodes} nodes")
    if order is not None:
        if order not in (1, 2):
            raise ValueError(f"order must be 1 (linear tets) or 2 (quadratic tets), got {order!r}")
        if order != kind.order:
            hint = ("; make one with softsim.mesh.to_quadratic(mesh)" if order == 2 else
                    "; use the corner tets mesh.tets[:, :4] of a linear mesh")
            raise ValueError(f"order={order} asked, but the mesh has {nodes}-node (order {kind.order}) "
                             f"tetrahedra{hint}")
    if quadrature_degree is None:
        return kind, {}
    if not kind.takes_quadrature_degree:
        raise ValueError("quadrature_degree applies to quadratic (order 2) elements; a linear tet has a "
                         "constant F and is integrated exactly at one point")
    return kind, {"quadrature_degree": quadrature_degree}
