"""Finite elements beyond the linear tetrahedron of :mod:`softsim.body`, and its shared parts.

:mod:`softsim.elements.linear`: the linear tet's deformation gradient inside kernels;
:mod:`softsim.elements.products`: matrix-free Hessian products of linear tets.

:mod:`softsim.elements.quadratic`: the 10-node (quadratic) tetrahedron — shape functions,
quadrature rules, mass matrices and its Taichi kernels. :class:`~softsim.body.SoftBody` picks it
for a mesh whose ``tets`` have ten columns (``SoftBody(mesh, material, order=2)``).
"""
