"""Small tensor helpers for 3×3 deformation gradients, used inside Taichi kernels."""
import itertools

import taichi as ti


def _levi_civita(i, j, k):
    return (i - j) * (j - k) * (k - i) // 2


# Non-zero terms of ∂²J/∂F_ij ∂F_kl = ε_ikm ε_jln F_mn, as (a = 3i+j, b = 3k+l, m, n, sign).
DET_HESSIAN_TERMS = tuple(
    (3 * i + j, 3 * k + l, m, n, _levi_civita(i, k, m) * _levi_civita(j, l, n))
    for i, j, k, l, m, n in itertools.product(range(3), repeat=6)
    if _levi_civita(i, k, m) * _levi_civita(j, l, n) != 0
)


@ti.func
def cofactor(F):
    """cof F = ∂(det F)/∂F = det(F) F⁻ᵀ, computed without dividing by det F."""
    c0 = ti.Vector([F[0, 0], F[1, 0], F[2, 0]])
    c1 = ti.Vector([F[0, 1], F[1, 1], F[2, 1]])
    c2 = ti.Vector([F[0, 2], F[1, 2], F[2, 2]])
    d0 = c1.cross(c2)
    d1 = c2.cross(c0)
    d2 = c0.cross(c1)
    return ti.Matrix.cols([d0, d1, d2])


@ti.func
def det_hessian_add(D, F, scale):
    """Return ``D + scale * ∂²(det F)/∂F²`` (9×9, row-major flattening)."""
    for t in ti.static(DET_HESSIAN_TERMS):
        D[t[0], t[1]] += scale * t[4] * F[t[2], t[3]]
    return D


@ti.func
def polar_rotation(F):
    """Rotation R of the polar decomposition F = R S (det F > 0), by Newton iteration
    R ← (γ R + R⁻ᵀ/γ)/2 (Higham 1986), scaled (γ = (‖R⁻¹‖/‖R‖)^½) while a change exceeds 1e-2
    and unscaled after, where it converges quadratically all the same (the scaling only speeds up
    the first iterations of a strongly stretched F; two square roots fewer per iteration).
    Converges to machine precision: it stops after the first change below 1e-9 in norm, when
    the error left is about its square. Depends only on F, hence not on the vertex order of the
    element."""
    R = F
    scaled = True
    for _ in range(40):
        # R⁻ᵀ = cof R / det R and γ from the cofactors: one division per iteration
        C = cofactor(R)
        det = R[0, 0] * C[0, 0] + R[0, 1] * C[0, 1] + R[0, 2] * C[0, 2]
        g = 1.0
        if scaled:
            g = ti.sqrt(ti.sqrt(C.norm_sqr() / (det * det * R.norm_sqr())))
        Rn = 0.5 * (g * R + (1.0 / (det * g)) * C)
        diff = (Rn - R).norm_sqr()
        R = Rn
        if diff < 1e-18:   # quadratic convergence: a change of 1e-9 leaves an error of ~1e-18
            break
        if diff < 1e-4:
            scaled = False
    return R
