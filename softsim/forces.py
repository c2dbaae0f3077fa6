"""External conservative forces: gravity and point loads."""
import numpy as np

from .constraints.base import PotentialForce


class Gravity(PotentialForce):
    """Uniform gravity on the lumped masses: energy −Σ m_v g·x_v.

    Parameters
    ----------
    acceleration : (3,) array
        m/s², default (0, 0, −9.81).
    """

    def __init__(self, acceleration=(0.0, 0.0, -9.81)):
        self.acceleration = np.asarray(acceleration, float)
        self._committed = self.acceleration.copy()
        self._target = self.acceleration.copy()

    def attach(self, body):
        super().attach(body)
        self._dofs = np.arange(body.n_dofs)

    def _force(self):
        return (self.body.masses[:, None] * self.acceleration[None, :]).ravel()

    def energy(self, x):
        return -float(np.dot(self._force(), x.ravel()))

    def gradient(self, x):
        return self._dofs, -self._force()

    def set_load_fraction(self, fraction):
        self.acceleration = self._committed + fraction * (self._target - self._committed)

    def commit(self):
        self._committed = self.acceleration.copy()
        self._target = self.acceleration.copy()

    def set(self, acceleration):
        """Request a new gravity vector for the next solve."""
        self._target = np.asarray(acceleration, float)
        self.acceleration = self._target.copy()


class PointLoad(PotentialForce):
    """Constant forces (N) on given vertices: energy −Σ f_v·x_v.

    Parameters
    ----------
    vertices : array of int
    force : (3,) or (k, 3) array in N (per vertex)
    """

    def __init__(self, vertices, force):
        self.vertices = np.atleast_1d(np.asarray(vertices, dtype=np.int64))
        f = np.asarray(force, float)
        self.force = np.broadcast_to(f, (len(self.vertices), 3)).copy()
        self._committed = self.force.copy()
        self._target = self.force.copy()

    def attach(self, body):
        super().attach(body)
        self._dofs = (3 * self.vertices[:, None] + np.arange(3)).ravel()

    def energy(self, x):
        return -float(np.sum(self.force * x[self.vertices]))

    def gradient(self, x):
        return self._dofs, -self.force.ravel()

    def set_load_fraction(self, fraction):
        self.force = self._committed + fraction * (self._target - self._committed)

    def commit(self):
        self._committed = self.force.copy()
        self._target = self.force.copy()
