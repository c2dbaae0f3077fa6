"""Planar poses of a body: rigid fits, and placing a body flat on the floor plane."""
import numpy as np


def rigid_fit(rest, current, weights=None):
    """Least-squares rotation R and translation t with ``current ≈ rest @ R.T + t`` (Kabsch)."""
    w = np.ones(len(rest)) if weights is None else np.asarray(weights, float)
    w = w / w.sum()
    c0, c1 = w @ rest, w @ current
    H = (rest - c0).T @ ((current - c1) * w[:, None])
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    return R, c1 - R @ c0


def yaw_rotation(angle):
    """Rotation by ``angle`` (rad) about +z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def yaw_of(R):
    """Heading (rad) of the rotated x axis projected on the floor plane."""
    return float(np.arctan2(R[1, 0], R[0, 0]))
