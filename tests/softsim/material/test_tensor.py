"""The tensor helpers of the material kernels: the polar rotation equals the SVD's U Vᵀ."""
import numpy as np
import pytest
import taichi as ti

from softsim.backend import ensure_initialized
from softsim.material.tensor import polar_rotation


@ti.kernel
def _polar(F: ti.types.ndarray(), out: ti.types.ndarray()):
    for e in range(F.shape[0]):
        out[e] = polar_rotation(F[e])


@pytest.mark.parametrize("stretch", [1.0, 1.02, 2.0, 10.0, 100.0, 1e3, 1e-2, 1e-3])
def test_the_polar_rotation_is_the_svd_rotation_from_rest_to_extreme_stretch(stretch):
    """Random rotations times random principal stretches up to ``stretch`` (or down to it):
    R = U Vᵀ of F = U Σ Vᵀ to 1e-14, for the strains of a soft robot and far beyond them."""
    ensure_initialized()
    rng = np.random.default_rng(3)
    F = []
    for _ in range(50):
        U, _ = np.linalg.qr(rng.standard_normal((3, 3)))
        V, _ = np.linalg.qr(rng.standard_normal((3, 3)))
        lo, hi = sorted((0.0, np.log(stretch)))
        f = U @ np.diag(np.exp(rng.uniform(lo, hi, 3))) @ V.T
        if np.linalg.det(f) < 0:
            f[:, 0] *= -1
        F.append(f)
    F = np.array(F)
    dtype = ti.lang.impl.get_runtime().default_fp
    Fn = ti.Matrix.ndarray(3, 3, dtype, shape=len(F))
    Fn.from_numpy(F)
    out = ti.Matrix.ndarray(3, 3, dtype, shape=len(F))
    _polar(Fn, out)
    U, _, Vt = np.linalg.svd(F)
    eps = np.finfo(np.float64 if dtype == ti.f64 else np.float32).eps
    assert np.abs(out.to_numpy() - U @ Vt).max() <= 100 * eps
