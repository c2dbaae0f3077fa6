"""Finite elements beyond the linear tetrahedron of :mod:`softsim.body`.

:mod:`softsim.elements.quadratic`: the 10-node (quadratic) tetrahedron — shape functions,
quadrature rules, mass matrices and its Taichi kernels. :class:`~softsim.body.SoftBody` picks it
for a mesh whose ``tets`` have ten columns (``SoftBody(mesh, material, order=2)``).
"""
