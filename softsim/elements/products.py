"""Matrix-free Hessian-vector products of linear tets (Taichi kernels).

A conjugate-gradient solve needs K v, not K. For linear tets every stiffness in softsim acts on
an element through its displacement gradient: the elastic Hessian of a linear tet
(:class:`~softsim.elements.linear.LinearTet`) is H_(a,i),(b,k) = V Σ_jl B_aj D_(ij),(kl) B_bl with
D = ∂P/∂F at the element's F, so

    dF = Σ_b v_b ⊗ B_b,    dP = C : dF,    (K v)_(a,i) = Σ_j dP_ij B_aj,

with C = V D, a symmetric 9×9 matrix per element (row 3i+j: P_ij, column 3k+l: F_kl). The
corotated rest stiffness of Rayleigh damping, Q K⁰ Qᵀ (Q = diag(R, ..., R)), has the same form
with C = V (R⊗) D⁰ (R⊗)ᵀ, C_(ij),(nl) = V Σ_mk R_im D⁰_(mj),(kl) R_nk, D⁰ = ∂P/∂F at F = I.
So a sum of such terms is one C per element (:func:`combine`), and each product reads 45 numbers
per element (the upper triangle of C, packed row by row) instead of the 78 of an element block,
and gathers nothing into a sparse matrix.

Element results go to an (m·12,) buffer and are summed into the dofs by :func:`gather`, over
each dof's element slots in a fixed order (bit-reproducible whatever the number of threads).
Vectors are flat (3 n,) arrays in dof order (dof = 3 vertex + axis); ``tets`` (4 m,) and ``B`` (12 m,)
are flat too (:mod:`softsim.elements.kinematics`).
"""
import taichi as ti

from ..material import get_model
from .kinematics import deformation_gradient, element_nodes, shape_gradients

#: values per element of a packed symmetric 9×9 C
PACKED = 45
_CACHE: dict = {}


def _slot(r, c):
    """Index of C_rc in the packed upper triangle (row by row), any r, c."""
    r, c = min(r, c), max(r, c)
    return r * 9 - r * (r - 1) // 2 + (c - r)


#: SLOT[r][c]: index of C_rc in the packed values (a compile-time table of the kernels)
SLOT = [[_slot(r, c) for c in range(9)] for r in range(9)]


@ti.func
def _dof_sum(values: ti.template(), src: ti.template(), ptr: ti.template(), d):
    """Σ_(p in ptr[d]..ptr[d+1]) values[src[p]] in float64, in the order of ``src``."""
    acc = ti.cast(0.0, ti.f64)
    for p in range(ptr[d], ptr[d + 1]):
        acc += ti.cast(values[src[p]], ti.f64)
    return acc


@ti.kernel
def gather(values: ti.types.ndarray(), src: ti.types.ndarray(), ptr: ti.types.ndarray(), out: ti.types.ndarray()):
    """out[d] = Σ_(p in ptr[d]..ptr[d+1]) values[src[p]], each sum in the order of ``src``."""
    for d in range(out.shape[0]):
        out[d] = _dof_sum(values, src, ptr, d)


@ti.kernel
def combine(a: ti.f64, first: ti.types.ndarray(), b: ti.f64, second: ti.types.ndarray(), out: ti.types.ndarray()):
    """out = a · first + b · second (packed C of two terms; ``out`` may be ``first``)."""
    for s in range(out.shape[0]):
        out[s] = a * first[s] + b * second[s]


@ti.kernel
def stress_product(v: ti.types.ndarray(), tets: ti.types.ndarray(), B: ti.types.ndarray(), C: ti.types.ndarray(),
                   out: ti.types.ndarray(), src: ti.types.ndarray(), ptr: ti.types.ndarray(),
                   result: ti.types.ndarray()):
    """out_(e,a,i) = Σ_j (C_e : dF)_ij B_aj, dF = Σ_b v_b ⊗ B_b (element e's K_e v_e), then
    result = their fixed-order gather (as :func:`gather`; one launch)."""
    for e in range(tets.shape[0] // 4):
        t = element_nodes(tets, e)
        Bm = shape_gradients(B, e)
        dF = ti.Matrix.zero(float, 3, 3)
        for b in ti.static(range(4)):
            for k, l in ti.static(ti.ndrange(3, 3)):
                dF[k, l] += v[3 * t[b] + k] * Bm[b, l]
        dP = ti.Matrix.zero(float, 3, 3)
        for i, j in ti.static(ti.ndrange(3, 3)):
            acc = 0.0
            for k, l in ti.static(ti.ndrange(3, 3)):
                acc += C[e * PACKED + ti.static(SLOT[3 * i + j][3 * k + l])] * dF[k, l]
            dP[i, j] = acc
        for a, i in ti.static(ti.ndrange(4, 3)):
            g = 0.0
            for j in ti.static(range(3)):
                g += dP[i, j] * Bm[a, j]
            out[e * 12 + 3 * a + i] = g
    for d in range(result.shape[0]):   # runs after the element loop has finished
        result[d] = _dof_sum(out, src, ptr, d)


def kernels_for(model_name: str) -> dict:
    """The kernels that compute C for a material model (compiled once per model)."""
    model = get_model(model_name)
    key = (model_name, id(model))
    if key in _CACHE:
        return _CACHE[key]
    arr = ti.types.ndarray()

    @ti.func
    def elastic(u: ti.template(), tets: ti.template(), B: ti.template(), vol: ti.template(), mu: ti.template(),
                lam: ti.template(), e, out: ti.template(), scale, other: ti.template(), other_scale,
                add: ti.template()):
        # C_e = V_e ∂P/∂F (F_e), upper triangle, times scale (plus other_scale times other's with add)
        D = model.stress_derivative(deformation_gradient(u, tets, B, e), mu[e], lam[e])
        V = vol[e]
        for r in ti.static(range(9)):
            for c in ti.static(range(r, 9)):
                s = e * PACKED + ti.static(SLOT[r][c])
                if ti.static(add):
                    out[s] = scale * (V * D[r, c]) + other_scale * other[s]
                else:
                    out[s] = scale * (V * D[r, c])

    @ti.func
    def rotated(tets: ti.template(), vol: ti.template(), mu: ti.template(), lam: ti.template(), rot: ti.template(), e,
                out: ti.template()):
        # C_e = V (R⊗) D⁰ (R⊗)ᵀ: C_(ij),(nl) = V Σ_k (Σ_m R_im D⁰_(mj),(kl)) R_nk, upper triangle
        R = rot[e]
        D = model.stress_derivative(ti.Matrix.identity(float, 3), mu[e], lam[e])
        V = vol[e]
        T = ti.Matrix.zero(float, 9, 9)   # T_(ij),(kl) = Σ_m R_im D⁰_(mj),(kl): (R⊗) D⁰ in two stages
        for i, j in ti.static(ti.ndrange(3, 3)):
            for k, l in ti.static(ti.ndrange(3, 3)):
                for m in ti.static(range(3)):
                    T[3 * i + j, 3 * k + l] += R[i, m] * D[3 * m + j, 3 * k + l]
        for i, j in ti.static(ti.ndrange(3, 3)):
            for n, l in ti.static(ti.ndrange(3, 3)):
                if ti.static(3 * i + j <= 3 * n + l):
                    acc = 0.0
                    for k in ti.static(range(3)):
                        acc += T[3 * i + j, 3 * k + l] * R[n, k]
                    out[e * PACKED + ti.static(SLOT[3 * i + j][3 * n + l])] = V * acc

    @ti.kernel
    def stress_derivatives(u: arr, tets: arr, B: arr, vol: arr, mu: arr, lam: arr, out: arr):
        for e in range(tets.shape[0] // 4):
            elastic(u, tets, B, vol, mu, lam, e, out, 1.0, out, 0.0, False)

    @ti.kernel
    def rotated_rest(tets: arr, vol: arr, mu: arr, lam: arr, rot: arr, out: arr):
        for e in range(tets.shape[0] // 4):
            rotated(tets, vol, mu, lam, rot, e, out)

    @ti.kernel
    def stiffness_sum(u: arr, tets: arr, B: arr, vol: arr, mu: arr, lam: arr, a: ti.f64, other: arr, b: ti.f64,
                      out: arr):
        # a C_elastic + b C_other, element by element (no C_elastic stored on its own)
        for e in range(tets.shape[0] // 4):
            elastic(u, tets, B, vol, mu, lam, e, out, a, other, b, True)

    kernels = dict(stress_derivatives=stress_derivatives, rotated_rest=rotated_rest, stiffness_sum=stiffness_sum)
    _CACHE[key] = kernels
    return kernels
