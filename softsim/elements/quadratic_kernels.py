"""Compile-once Taichi kernels of the quadratic (10-node) tetrahedron, per material model
(the arithmetic of :mod:`softsim.elements.quadratic`'s formulas; called by
:class:`~softsim.elements.quadratic.QuadraticTet`)."""
import taichi as ti

from ..material import get_model
from ..material.tensor import polar_rotation
from .kinematics import node_vector

#: Nodes per element and the local dofs of one element (3 per node).
NODES = 10
DOFS = 3 * NODES

_KERNEL_CACHE: dict = {}


def kernels_for(model_name: str) -> dict:
    """Compile-once Taichi kernels of the quadratic element for a material model.

    Arguments: displacements ``u`` (3 n,) (dof = 3 v + axis), ``tets`` (m, 10) int32, ``B`` (m, q, 10, 3),
    ``W`` (m, q), Lamé ``mu``, ``lam`` (m,). Each element is computed by one thread, its
    quadrature points and nodes in a fixed order, and written to its own slots (no atomics):
    bit-reproducible whatever the number of threads.
    """
    model = get_model(model_name)
    key = (model_name, id(model))
    if key in _KERNEL_CACHE:
        return _KERNEL_CACHE[key]

    arr = ti.types.ndarray()

    @ti.func
    def deformation_gradient(u: ti.template(), tets: ti.template(), B: ti.template(), e, q):
        F = ti.Matrix.identity(float, 3)
        for a in range(NODES):
            ua = node_vector(u, tets[e, a])
            for i, j in ti.static(ti.ndrange(3, 3)):
                F[i, j] += ua[i] * B[e, q, a, j]
        return F

    @ti.kernel
    def energy(u: arr, tets: arr, B: arr, W: arr, mu: arr, lam: arr, out: arr):
        for e in range(tets.shape[0]):
            acc = 0.0
            for q in range(W.shape[1]):
                F = deformation_gradient(u, tets, B, e, q)
                acc += W[e, q] * model.energy_density(F, mu[e], lam[e])
            out[e] = acc

    @ti.kernel
    def det(u: arr, tets: arr, B: arr, out: arr):
        # the smallest det F over the element's quadrature points
        for e in range(tets.shape[0]):
            lo = deformation_gradient(u, tets, B, e, 0).determinant()
            for q in range(1, B.shape[1]):
                lo = ti.min(lo, deformation_gradient(u, tets, B, e, q).determinant())
            out[e] = lo

    @ti.kernel
    def gradient(u: arr, tets: arr, B: arr, W: arr, mu: arr, lam: arr, out: arr):
        for e in range(tets.shape[0]):
            base = e * DOFS
            for s in range(DOFS):
                out[base + s] = 0.0
            for q in range(W.shape[1]):
                F = deformation_gradient(u, tets, B, e, q)
                P = model.first_piola(F, mu[e], lam[e])
                w = W[e, q]
                for a in range(NODES):
                    for i in ti.static(range(3)):
                        g = 0.0
                        for j in ti.static(range(3)):
                            g += P[i, j] * B[e, q, a, j]
                        out[base + 3 * a + i] = out[base + 3 * a + i] + w * g

    @ti.kernel
    def hessian(u: arr, tets: arr, B: arr, W: arr, mu: arr, lam: arr, out: arr):
        # node blocks (a, b ≥ a) accumulated over the points, then (b, a) = (a, b)ᵀ copied:
        # 55 of the 100 blocks computed, and the element Hessian is exactly symmetric
        for e in range(tets.shape[0]):
            base = e * DOFS * DOFS
            for s in range(DOFS * DOFS):
                out[base + s] = 0.0
            for q in range(W.shape[1]):
                F = deformation_gradient(u, tets, B, e, q)
                D = model.stress_derivative(F, mu[e], lam[e])
                w = W[e, q]
                Bl = ti.Matrix.zero(float, NODES, 3)      # this point's gradients, in registers
                for c, j in ti.static(ti.ndrange(NODES, 3)):
                    Bl[c, j] = B[e, q, c, j]
                for a in range(NODES):
                    Ba = ti.Vector([B[e, q, a, 0], B[e, q, a, 1], B[e, q, a, 2]])
                    for i in ti.static(range(3)):
                        G = ti.Matrix.zero(float, 3, 3)   # G[k, l] = w Σ_j B[a,j] D[3i+j, 3k+l]
                        for k, l in ti.static(ti.ndrange(3, 3)):
                            for j in ti.static(range(3)):
                                G[k, l] += Ba[j] * D[3 * i + j, 3 * k + l]
                        G *= w
                        row = base + (3 * a + i) * DOFS
                        for b in ti.static(range(NODES)):
                            if b >= a:
                                for k in ti.static(range(3)):
                                    h = 0.0
                                    for l in ti.static(range(3)):
                                        h += G[k, l] * Bl[b, l]
                                    out[row + 3 * b + k] = out[row + 3 * b + k] + h
            for a in range(NODES):
                for b in range(a + 1, NODES):
                    for i, k in ti.static(ti.ndrange(3, 3)):
                        out[base + (3 * b + k) * DOFS + 3 * a + i] = out[base + (3 * a + i) * DOFS + 3 * b + k]

    @ti.kernel
    def corotate(u: arr, tets: arr, B: arr, W: arr, rest: arr, out: arr):
        # out_e = Q K⁰_e Qᵀ, Q = diag(R, ..., R) with ONE rotation per element: the polar rotation
        # of the element's volume-averaged deformation gradient F̄ = Σ_q W_q F_q / Σ_q W_q
        # (identity if F̄ is near singular)
        for e in range(tets.shape[0]):
            Fm = ti.Matrix.zero(float, 3, 3)
            vol = 0.0
            for q in range(W.shape[1]):
                Fm += W[e, q] * deformation_gradient(u, tets, B, e, q)
                vol += W[e, q]
            Fm /= vol
            R = ti.Matrix.identity(float, 3)
            if ti.abs(Fm.determinant()) > 1e-8:
                R = polar_rotation(Fm)
            for a, b in ti.ndrange(NODES, NODES):
                blk = e * DOFS * DOFS + 3 * a * DOFS + 3 * b
                for i, k in ti.static(ti.ndrange(3, 3)):
                    acc = 0.0
                    for j, l in ti.static(ti.ndrange(3, 3)):
                        acc += R[i, j] * rest[blk + j * DOFS + l] * R[k, l]
                    out[blk + i * DOFS + k] = acc

    kernels = dict(energy=energy, det=det, gradient=gradient, hessian=hessian, corotate=corotate)
    _KERNEL_CACHE[key] = kernels
    return kernels
