"""The linear (4-node) tetrahedron inside Taichi kernels: its deformation gradient and rotations.

Shared by the kernels of :mod:`softsim.elements.linear_kernels` and the matrix-free products of
:mod:`softsim.elements.products` (so neither imports the other).
"""
import taichi as ti

from ..material.tensor import polar_rotation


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


@ti.func
def rotation_of(F):
    """The polar rotation of F; the identity where F is near singular (|det F| <= 1e-8)."""
    R = ti.Matrix.identity(float, 3)
    if ti.abs(F.determinant()) > 1e-8:
        R = polar_rotation(F)
    return R


@ti.func
def turn_rest_block(R, rest: ti.template(), out: ti.template(), e):
    """out_e = Q K⁰_e Qᵀ, Q = diag(R, R, R, R): (a i, b k) entry Σ_jl R_ij K⁰_(a j),(b l) R_kl."""
    for a, b in ti.ndrange(4, 4):
        base = e * 144 + 3 * a * 12 + 3 * b
        for i, k in ti.static(ti.ndrange(3, 3)):
            acc = 0.0
            for j, l in ti.static(ti.ndrange(3, 3)):
                acc += R[i, j] * rest[base + j * 12 + l] * R[k, l]
            out[base + i * 12 + k] = acc
