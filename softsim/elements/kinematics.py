"""The linear (4-node) tetrahedron inside Taichi kernels: its deformation gradient and rotations.

Shared by the kernels of :mod:`softsim.elements.linear_kernels` and the matrix-free products of
:mod:`softsim.elements.products` (so neither imports the other). The kernels' arrays are flat
scalar ndarrays: displacements ``u`` (3 n,) (dof = 3 v + axis), ``tets`` (4 m,) int32 (node a of
element e at 4 e + a), shape-function gradients ``B`` (12 m,) (B_e[a, j] at 12 e + 3 a + j). Flat
arrays are copied from NumPy by the one copy kernel Taichi already compiles for the volumes and
Lamé parameters; vector and matrix ndarrays would compile one more per shape.
"""
import taichi as ti

from ..material.tensor import polar_rotation


@ti.func
def node_vector(u: ti.template(), v):
    """The 3-vector of node v in a flat (3 n,) array."""
    return ti.Vector([u[3 * v], u[3 * v + 1], u[3 * v + 2]])


@ti.func
def element_nodes(tets: ti.template(), e):
    """The 4 node indices of linear tet e in a flat (4 m,) array."""
    return ti.Vector([tets[4 * e], tets[4 * e + 1], tets[4 * e + 2], tets[4 * e + 3]])


@ti.func
def shape_gradients(B: ti.template(), e):
    """B_e, the 4×3 shape-function gradients of linear tet e in a flat (12 m,) array, 1/m."""
    Bm = ti.Matrix.zero(float, 4, 3)
    for a, j in ti.static(ti.ndrange(4, 3)):
        Bm[a, j] = B[12 * e + 3 * a + j]
    return Bm


@ti.func
def deformation_gradient(u: ti.template(), tets: ti.template(), B: ti.template(), e):
    """F of linear tet e: F = Σ_a x_a ⊗ B_a = I + Σ_a u_a ⊗ B_a  (Σ_a X_a ⊗ B_a = I, Σ_a B_a = 0)."""
    t = element_nodes(tets, e)
    Bm = shape_gradients(B, e)
    F = ti.Matrix.identity(float, 3)
    for a in ti.static(range(4)):
        ua = node_vector(u, t[a])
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
