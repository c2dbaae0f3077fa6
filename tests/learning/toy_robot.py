"""Synthetic systems with known dynamics for the learning tests.

The toy robot moves like the paper's inchworm: the inputs (l1, l2) set a forward step and a turn,
``dx = R(theta) g(l1, l2)`` with g smooth, so f(l1, l2, theta) is known exactly.
"""
import numpy as np
from learning.data import Trajectory, wrap_degrees


def toy_increment(l1, l2, theta_deg):
    """Known dynamics: (dy1, dy2, dtheta) in (mm, mm, deg) for inputs in mm."""
    l1, l2, th = np.asarray(l1, float), np.asarray(l2, float), np.deg2rad(theta_deg)
    forward = 0.4 * (l1 + l2) + 0.01 * l1 * l2
    side = 0.05 * (l1 - l2)
    dy1 = np.cos(th) * forward - np.sin(th) * side
    dy2 = np.sin(th) * forward + np.cos(th) * side
    dtheta = 1.5 * (l1 - l2) + 0.02 * (l1 - l2) * (l1 + l2)
    return np.stack([dy1, dy2, dtheta], axis=-1)


def simulate(inputs, x0=(0.0, 0.0, 0.0)):
    """States of the toy robot under ``inputs`` (K, 2): a Trajectory, theta wrapped."""
    inputs = np.asarray(inputs, float)
    X = np.empty((len(inputs) + 1, 3))
    X[0] = x0
    for k, (l1, l2) in enumerate(inputs):
        X[k + 1] = X[k] + toy_increment(l1, l2, X[k, 2])
        X[k + 1, 2] = wrap_degrees(X[k + 1, 2])
    return Trajectory(inputs, X, {"source": "toy"})


def run_policy(policy, n_steps, x0=(0.0, 0.0, 0.0)):
    """Drive the toy robot with ``policy(state, history)`` for ``n_steps`` steps."""
    U = np.zeros((0, 2))
    X = np.array([x0], float)
    for _ in range(n_steps):
        u = policy(X[-1], Trajectory(U, X))
        x = X[-1] + toy_increment(u[0], u[1], X[-1, 2])
        x[2] = wrap_degrees(x[2])
        U = np.vstack([U, u])
        X = np.vstack([X, x])
    return Trajectory(U, X, {"source": "toy"})


def orbit_inputs(n_steps, phase=0.0, centre=15.0, amplitude=10.0):
    """Periodic inputs whose theta stays bounded: a recurrent orbit in (l1, l2, theta)."""
    k = np.arange(n_steps)
    l1 = centre + amplitude * np.sin(2 * np.pi * k / 50 + phase)
    l2 = centre + amplitude * np.sin(2 * np.pi * k / 50 + phase + 0.9)
    return np.column_stack([l1, l2])

