"""Soft attachments: springs that pull chosen vertices towards targets (SOFA's
RestShapeSpringsForceField).

    E(x) = ½ k Σ_v |x_v − t_v|²,   ∂E/∂x_v = k (x_v − t_v),   ∂²E/∂x_v² = k I

with the stiffness ``k`` in N/m per vertex and targets ``t`` (m) that default to the vertices'
rest positions. Unlike a :class:`~softsim.constraints.fixed.FixedRegion` the vertices may move
away from their targets under load (by f / k), which is how a SOFA user holds a body softly, or
a measured marker pulls a model (calibration).
"""
import numpy as np

from ..terms.pattern import DiagonalPattern
from .base import PotentialForce
from .fixed import selected_vertices


class RestShapeSprings(PotentialForce):
    """Zero-length springs of stiffness ``stiffness`` (N/m) from ``vertices`` to their targets.

    Parameters
    ----------
    vertices : array of int, optional
        Vertex indices.
    box : (lo, hi), optional
        Or the vertices whose rest position lies in this box (m, inclusive).
    stiffness : float or (k,) array
        Spring stiffness per vertex, N/m (> 0).
    targets : (k, 3) array, optional
        Target positions (m); default: the rest positions of the vertices.
    name : str
    """

    def __init__(self, vertices=None, box=None, stiffness=1e3, targets=None, name="springs"):
        if (vertices is None) == (box is None):
            raise ValueError(f"{name}: give exactly one of vertices= or box=")
        self._given = None if vertices is None else np.unique(np.asarray(vertices, dtype=np.int64))
        self.box = box
        self._stiffness = np.asarray(stiffness, float)
        self._targets_given = None if targets is None else np.asarray(targets, float)
        self.name = name

    def attach(self, body):
        super().attach(body)
        self.vertices = selected_vertices(body, self._given, self.box, f"{self.name}: the set of springs")
        k = np.broadcast_to(self._stiffness, (len(self.vertices),)).astype(float)
        if not np.all(np.isfinite(k)) or np.any(k <= 0):
            raise ValueError(f"{self.name}: stiffness must be positive and finite (N/m), got {self._stiffness}")
        self.stiffness = k.copy()
        targets = body.rest_positions[self.vertices] if self._targets_given is None else self._targets_given
        self.targets = self._checked(targets)
        self._committed = self._requested = self.targets.copy()
        self._dofs = (3 * self.vertices[:, None] + np.arange(3)).ravel()
        self._diagonal = None

    def _checked(self, targets):
        t = np.asarray(targets, float)
        if t.shape != (len(self.vertices), 3) or not np.all(np.isfinite(t)):
            raise ValueError(f"{self.name}: targets must be finite, shape ({len(self.vertices)}, 3) m, got {t.shape}")
        return t.copy()

    def set_targets(self, targets):
        """Move the targets (k, 3) m at the next solve (a load-stepped solve ramps them)."""
        self._requested = self._checked(targets)
        self.targets = self._requested.copy()

    def energy(self, x):
        d = x[self.vertices] - self.targets
        return 0.5 * float(np.sum(self.stiffness[:, None] * d * d))

    def gradient(self, x):
        return self._dofs, (self.stiffness[:, None] * (x[self.vertices] - self.targets)).ravel()

    def forces(self, x) -> np.ndarray:
        """(k, 3) N: the springs' forces on their vertices, k (t − x)."""
        return self.stiffness[:, None] * (self.targets - x[self.vertices])

    def pattern(self):
        """The Hessian k I is diagonal: one value per dof (no dense block)."""
        if self._diagonal is None:
            self._diagonal = DiagonalPattern(self._dofs)
        return self._diagonal

    def hessian(self, x, project=False):
        return np.repeat(self.stiffness, 3)

    def control_values(self, which="applied"):
        t = {"applied": self.targets, "requested": self._requested, "committed": self._committed}[which]
        return {"targets": np.array(t, float)}

    def set_control_values(self, values, which="requested"):
        t = self._checked(values["targets"])
        if which == "requested":
            self._requested = t.copy()
        self.targets = t

    def commit(self):
        self._committed = self._requested = self.targets.copy()
