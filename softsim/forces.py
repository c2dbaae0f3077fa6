"""External conservative forces: gravity and point loads.

Both take part in load stepping like every component: a new force starts from no load (the
committed state of a body that has not been solved under it), so ``set_load_fraction(s)``
gives s × the full force on the first solve, and s × the change since the last converged solve
after :meth:`Gravity.set` / :meth:`PointLoad.set`.
"""
import numpy as np

from .constraints.base import PotentialForce
from .terms.base import ALL_DOFS


class Gravity(PotentialForce):
    """Uniform gravity: energy −Σ m_v g·x_v with the body's consistent body-force weights m_v
    (``body.body_force_masses``: the lumped masses for linear tets, ∫ ρ N_v dV for quadratic ones).

    Parameters
    ----------
    acceleration : (3,) array
        m/s², default (0, 0, −9.81).
    """

    def __init__(self, acceleration=(0.0, 0.0, -9.81)):
        self.acceleration = _vector(acceleration, "gravity acceleration")
        self._committed = np.zeros(3)  # no solve has been made under this gravity yet
        self._target = self.acceleration.copy()

    def attach(self, body):
        super().attach(body)
        self._cached = None   # (acceleration, −force) of the last evaluation

    def _minus_force(self):
        """−m_v g over every dof (computed again only when the acceleration changes)."""
        c = self._cached
        if c is None or not np.array_equal(c[0], self.acceleration):
            minus = -(self.body.body_force_masses[:, None] * self.acceleration[None, :]).ravel()
            minus.setflags(write=False)
            c = self._cached = (self.acceleration.copy(), minus)
        return c[1]

    def energy(self, x):
        return float(np.dot(self._minus_force(), x.ravel()))

    def gradient(self, x):
        return ALL_DOFS, self._minus_force()

    def control_values(self, which="applied"):
        return {"acceleration": {"applied": self.acceleration, "requested": self._target,
                                 "committed": self._committed}[which].copy()}

    def set_control_values(self, values, which="requested"):
        if which == "requested":
            self.set(values["acceleration"])
        else:
            self.acceleration = _vector(values["acceleration"], "gravity acceleration")

    def commit(self):
        self._committed = self.acceleration.copy()
        self._target = self.acceleration.copy()

    def set(self, acceleration):
        """Request a new gravity vector for the next solve."""
        self._target = _vector(acceleration, "gravity acceleration")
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
        self.force = self._forces(force)
        self._committed = np.zeros_like(self.force)  # the body has not been solved under it yet
        self._target = self.force.copy()

    def _forces(self, force):
        f = np.asarray(force, float)
        try:
            f = np.broadcast_to(f, (len(self.vertices), 3)).copy()
        except ValueError:
            raise ValueError(f"point load: force must be (3,) or ({len(self.vertices)}, 3) N, got shape "
                             f"{f.shape}") from None
        if not np.all(np.isfinite(f)):
            raise ValueError("point load: force must be finite")
        return f

    def attach(self, body):
        super().attach(body)
        self._dofs = (3 * self.vertices[:, None] + np.arange(3)).ravel()

    def energy(self, x):
        return -float(np.sum(self.force * x[self.vertices]))

    def gradient(self, x):
        return self._dofs, -self.force.ravel()

    def control_values(self, which="applied"):
        return {"force": {"applied": self.force, "requested": self._target, "committed": self._committed}[which].copy()}

    def set_control_values(self, values, which="requested"):
        if which == "requested":
            self.set(values["force"])
        else:
            self.force = self._forces(values["force"])

    def commit(self):
        self._committed = self.force.copy()
        self._target = self.force.copy()

    def set(self, force):
        """Request new forces ((3,) or (k, 3) N) for the next solve."""
        self._target = self._forces(force)
        self.force = self._target.copy()


def _vector(value, what):
    v = np.asarray(value, float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{what} must be 3 finite numbers (m/s²), got {value!r}")
    return v
