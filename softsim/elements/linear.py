"""The linear (4-node) tetrahedron inside Taichi kernels: its deformation gradient.

Shared by the kernels of :mod:`softsim.body` and the matrix-free products of
:mod:`softsim.elements.products` (so neither imports the other).
"""
import taichi as ti


@ti.func
def deformation_gradient(u: ti.template(), tets: ti.template(), B: ti.template(), e):
    """F of linear tet e: F = Σ_a x_a ⊗ B_a = I + Σ_a u_a ⊗ B_a  (Σ_a X_a ⊗ B_a = I, Σ_a B_a = 0)."""
    t = tets[e]
    Bm = B[e]
    F = ti.Matrix.identity(float, 3)
    for a in ti.static(range(4)):
        ua = u[t[a]]
        for i, j in ti.static(ti.ndrange(3, 3)):
            F[i, j] += ua[i] * Bm[a, j]
    return F
