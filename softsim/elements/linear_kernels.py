"""Compile-once Taichi kernels of the linear (4-node) tetrahedron, per material model.

Arguments: displacements ``u`` (3 n,), ``tets`` (4 m,) int32, shape-function gradients ``B``
(12 m,) (flat arrays: :mod:`softsim.elements.kinematics`), rest volumes ``vol`` (m,), Lamé ``mu``,
``lam`` (m,). Each element (or node) is computed by one thread and written to its own slots (no
atomics): bit-reproducible whatever the number of threads.
:class:`~softsim.elements.linear.LinearTet` calls them.
"""
import taichi as ti

from ..material import get_model
from ..material.tensor import polar_rotation
from .kinematics import deformation_gradient, element_nodes, node_vector, rotation_of, shape_gradients, turn_rest_block

_KERNEL_CACHE: dict = {}


def kernels_for(model_name: str) -> dict:
    """Compile-once Taichi kernels for a material model."""
    model = get_model(model_name)
    key = (model_name, id(model))  # a name re-registered with another model gets its own kernels
    if key in _KERNEL_CACHE:
        return _KERNEL_CACHE[key]

    arr = ti.types.ndarray()

    @ti.func
    def scatter_gradient(P, Bm, factor, out: ti.template(), e):
        # out_(e, a, i) = factor Σ_j P_ij B[a,j]  (∂E_e/∂x_(a,i) with factor = V)
        for a, i in ti.static(ti.ndrange(4, 3)):
            g = 0.0
            for j in ti.static(range(3)):
                g += P[i, j] * Bm[a, j]
            out[e * 12 + 3 * a + i] = factor * g

    @ti.kernel
    def energy(x: arr, tets: arr, B: arr, vol: arr, mu: arr, lam: arr, out: arr):
        for e in range(tets.shape[0] // 4):
            F = deformation_gradient(x, tets, B, e)
            out[e] = vol[e] * model.energy_density(F, mu[e], lam[e])

    @ti.kernel
    def det(x: arr, tets: arr, B: arr, out: arr):
        for e in range(tets.shape[0] // 4):
            out[e] = deformation_gradient(x, tets, B, e).determinant()

    @ti.kernel
    def gradient(x: arr, tets: arr, B: arr, vol: arr, mu: arr, lam: arr, out: arr):
        # ∂E_e/∂x_(a,i) = V Σ_j P_ij B[a,j]
        for e in range(tets.shape[0] // 4):
            F = deformation_gradient(x, tets, B, e)
            scatter_gradient(model.first_piola(F, mu[e], lam[e]), shape_gradients(B, e), vol[e], out, e)

    @ti.kernel
    def hessian(x: arr, tets: arr, B: arr, vol: arr, mu: arr, lam: arr, out: arr):
        # H_(a,i),(b,k) = V Σ_jl B[a,j] ∂P_ij/∂F_kl B[b,l]. The node loop a runs, not unrolled: a
        # quarter of the code, 3x less LLVM time on a cold cache, as fast. The sums are written in
        # the order of the unrolled kernel, but LLVM's fast-math code rounds up to a tenth of the
        # entries 1 ulp apart from it (at most 3e-16 relative)
        for e in range(tets.shape[0] // 4):
            F = deformation_gradient(x, tets, B, e)
            D = model.stress_derivative(F, mu[e], lam[e])
            Bm = shape_gradients(B, e)
            V = vol[e]
            for a in range(4):
                Ba = ti.Vector([B[12 * e + 3 * a], B[12 * e + 3 * a + 1], B[12 * e + 3 * a + 2]])
                for i in ti.static(range(3)):
                    G = ti.Matrix.zero(float, 3, 3)  # G[k, l] = Σ_j B[a,j] D[3i+j, 3k+l]
                    for k, l in ti.static(ti.ndrange(3, 3)):
                        for j in ti.static(range(3)):
                            G[k, l] += Ba[j] * D[3 * i + j, 3 * k + l]
                    for b, k in ti.static(ti.ndrange(4, 3)):
                        h = 0.0
                        for l in ti.static(range(3)):
                            h += G[k, l] * Bm[b, l]
                        out[e * 144 + (3 * a + i) * 12 + 3 * b + k] = V * h

    @ti.kernel
    def corotate(x: arr, tets: arr, B: arr, rest: arr, out: arr):
        # out_e = Q K⁰_e Qᵀ, Q = diag(R, R, R, R), R the polar rotation of F (identity if F is
        # near singular): (a i, b k) entry Σ_jl R_ij K⁰_(a j),(b l) R_kl
        for e in range(tets.shape[0] // 4):
            turn_rest_block(rotation_of(deformation_gradient(x, tets, B, e)), rest, out, e)

    @ti.kernel
    def energy_gradient(x: arr, tets: arr, B: arr, vol: arr, mu: arr, lam: arr, out_e: arr, out_g: arr):
        # energy and gradient in one pass (F once per element): the arithmetic of energy and gradient
        for e in range(tets.shape[0] // 4):
            F = deformation_gradient(x, tets, B, e)
            out_e[e] = vol[e] * model.energy_density(F, mu[e], lam[e])
            scatter_gradient(model.first_piola(F, mu[e], lam[e]), shape_gradients(B, e), vol[e], out_g, e)

    @ti.kernel
    def rest_product(u: arr, u_ref: arr, tets: arr, B: arr, vol: arr, mu: arr, lam: arr, rot: arr, scale: ti.f64,
                     out_e: arr, out_g: arr):
        # y_e = s Q K⁰_e Qᵀ d_e with K⁰_e = V Bᵀ D⁰ B (D⁰ = ∂P/∂F at F = I, the rest Hessian's
        # arithmetic), applied without forming K⁰: G = Σ_a (Rᵀ d_a) ⊗ B_a, P = D⁰ : G,
        # y_a = V R P B_a; energy ½ s d_eᵀ y_e / s
        for e in range(tets.shape[0] // 4):
            t = element_nodes(tets, e)
            R = rot[e]
            Bm = shape_gradients(B, e)
            G = ti.Matrix.zero(float, 3, 3)
            for a in ti.static(range(4)):
                da = R.transpose() @ (node_vector(u, t[a]) - node_vector(u_ref, t[a]))
                for i, j in ti.static(ti.ndrange(3, 3)):
                    G[i, j] += da[i] * Bm[a, j]
            D = model.stress_derivative(ti.Matrix.identity(float, 3), mu[e], lam[e])
            P = ti.Matrix.zero(float, 3, 3)
            for i, j in ti.static(ti.ndrange(3, 3)):
                acc = 0.0
                for k, l in ti.static(ti.ndrange(3, 3)):
                    acc += D[3 * i + j, 3 * k + l] * G[k, l]
                P[i, j] = acc
            V = vol[e]
            energy = 0.0
            for i, j in ti.static(ti.ndrange(3, 3)):
                energy += P[i, j] * G[i, j]
            scatter_gradient(R @ P, Bm, scale * V, out_g, e)
            out_e[e] = 0.5 * scale * V * energy

    kernels = dict(energy=energy, det=det, gradient=gradient, hessian=hessian, corotate=corotate,
                   energy_gradient=energy_gradient, rest_product=rest_product)
    _KERNEL_CACHE[key] = kernels
    return kernels


def _rotation_kernels() -> dict:
    """Model-independent kernels of linear tets: element polar rotations, the corotated rest
    stiffness from given rotations, node rotations (one thread per element or node, each
    writing its own slots: bit-reproducible whatever the number of threads)."""
    arr = ti.types.ndarray()

    @ti.kernel
    def rotations(x: arr, tets: arr, B: arr, out: arr):
        for e in range(tets.shape[0] // 4):
            out[e] = rotation_of(deformation_gradient(x, tets, B, e))

    @ti.kernel
    def corotate_with(tets: arr, rot: arr, rest: arr, out: arr):
        # out_e = Q K⁰_e Qᵀ, Q = diag(R, R, R, R) with R = rot[e]
        for e in range(tets.shape[0] // 4):
            turn_rest_block(rot[e], rest, out, e)

    @ti.kernel
    def nodal(u: arr, ptr: arr, cols: arr, G: arr, out: arr):
        # R_v = polar(F_v), F_v = Σ_e∋v V_e F_e / Σ_e∋v V_e = I + Σ_w u_w ⊗ G_vw over the node's
        # neighbours w in a fixed order (LinearTet.node_gradient_operator); identity if near singular
        for v in range(ptr.shape[0] - 1):
            F = ti.Matrix.identity(float, 3)
            for p in range(ptr[v], ptr[v + 1]):
                uw = node_vector(u, cols[p])
                for i, j in ti.static(ti.ndrange(3, 3)):
                    F[i, j] += uw[i] * G[p, j]
            R = ti.Matrix.identity(float, 3)
            if ti.abs(F.determinant()) > 1e-8:
                R = polar_rotation(F)
            for i, j in ti.static(ti.ndrange(3, 3)):
                out[v, i, j] = R[i, j]

    return dict(rotations=rotations, corotate_with=corotate_with, nodal=nodal)


ROTATION_KERNELS = _rotation_kernels()
