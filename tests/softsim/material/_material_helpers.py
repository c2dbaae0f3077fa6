"""Evaluate a constitutive model's Taichi functions on stacks of deformation gradients, and
random test inputs."""
import numpy as np
import taichi as ti

import softsim
from softsim.material import MODELS

_CACHE = {}


def model_evaluator(model_name):
    """``evaluate(F (k,3,3), mu, lam) -> (psi (k,), P (k,3,3), D (k,9,9))`` in float64."""
    softsim.backend.ensure_initialized()
    if model_name not in _CACHE:
        model = MODELS[model_name]
        arr = ti.types.ndarray()

        @ti.kernel
        def kernel(F: arr, mu: ti.f64, lam: ti.f64, psi: arr, P: arr, D: arr):
            for e in range(F.shape[0]):
                psi[e] = model.energy_density(F[e], mu, lam)
                P[e] = model.first_piola(F[e], mu, lam)
                D[e] = model.stress_derivative(F[e], mu, lam)

        def evaluate(F, mu, lam):
            F = np.asarray(F, dtype=np.float64).reshape(-1, 3, 3)
            k = len(F)
            F_nd = ti.Matrix.ndarray(3, 3, ti.f64, shape=k)
            psi = ti.ndarray(ti.f64, shape=k)
            P = ti.Matrix.ndarray(3, 3, ti.f64, shape=k)
            D = ti.Matrix.ndarray(9, 9, ti.f64, shape=k)
            F_nd.from_numpy(F)
            kernel(F_nd, float(mu), float(lam), psi, P, D)
            return psi.to_numpy(), P.to_numpy(), D.to_numpy()

        _CACHE[model_name] = evaluate
    return _CACHE[model_name]


def random_rotations(rng, k):
    q = rng.standard_normal((k, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                     np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                     np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], 1)


def random_deformation_gradients(rng, k, strain=0.3):
    """Well-conditioned F with det F > 0: rotation times a random stretch near identity."""
    S = np.eye(3) + strain * rng.uniform(-1, 1, (k, 3, 3))
    S = 0.5 * (S + np.transpose(S, (0, 2, 1)))
    w, V = np.linalg.eigh(S)
    w = np.clip(w, 0.4, None)
    S = np.einsum("kij,kj,klj->kil", V, w, V)
    return random_rotations(rng, k) @ S
