"""Inertia of a backward-Euler step, with mass-proportional Rayleigh damping, as a term."""
import numpy as np

from .base import Term
from .pattern import DiagonalPattern


class InertiaTerm(Term):
    """1/(2h²) ‖x − x̃‖²_M + α/(2h) ‖x − xₙ‖²_M, J (x̃ = xₙ + h vₙ, M the lumped masses).

    Diagonal Hessian M (1/h² + α/h), N/m. Zero until :meth:`set_step` gives xₙ, vₙ, h and α.

    Parameters
    ----------
    masses : (n,) array
        Lumped vertex masses, kg.
    """

    def __init__(self, masses):
        self.m = np.repeat(np.asarray(masses, float), 3)
        self.dofs = np.arange(len(self.m))
        self.x_n = self.x_pred = None
        self.c_inertia = self.c_damping = 0.0
        self._pattern = DiagonalPattern(self.dofs)

    def set_step(self, x_n, v_n, dt, alpha):
        """Start a step from positions ``x_n`` (m) with velocities ``v_n`` (m/s), length ``dt`` (s),
        mass damping ``alpha`` (1/s)."""
        self.x_n = x_n.ravel().copy()
        self.x_pred = (x_n + dt * v_n).ravel()
        self.c_inertia, self.c_damping = 1.0 / dt ** 2, alpha / dt

    def energy(self, x):
        if self.x_n is None:
            return 0.0
        a, b = x.ravel() - self.x_pred, x.ravel() - self.x_n
        return 0.5 * float(self.c_inertia * np.dot(self.m * a, a) + self.c_damping * np.dot(self.m * b, b))

    def gradient(self, x):
        if self.x_n is None:
            return self.dofs, np.zeros(len(self.m))
        a, b = x.ravel() - self.x_pred, x.ravel() - self.x_n
        return self.dofs, self.m * (self.c_inertia * a + self.c_damping * b)

    def pattern(self):
        return self._pattern

    def hessian(self, x, project=False):
        return self.m * (self.c_inertia + self.c_damping)
