"""Cable actuator (parity with SoftRobots' CableConstraint, without its pitfalls).

A cable is a polyline of points embedded in the body (barycentric coordinates in the tet that
contains each point at rest), from the pull point through frictionless sliding eyelets to the
anchor (the last point, fixed in the material). Optionally the pull point is a fixed point in
space (where a motor outside the body winds the cable), as in SoftRobots. Its length is

    L(x) = |p₀ − pull| + Σ_j |p_{j+1}(x) − p_j(x)|,   p_j(x) = Σ_a w_ja x_{t_j a}.

Two control modes:

- **displacement** (``set_shortening``): the shortening δ = L₀ − L(x) is imposed exactly as the
  unilateral constraint c(x) = L(x) − (L₀ − δ) ≤ 0 whose Lagrange multiplier is the tension
  T ≥ 0. If holding the body at that length would need a push, the cable goes slack (T = 0).
- **force** (``set_tension``): a tension T in newtons adds the energy T·L(x); it does not depend
  on any time step.

After every solve ``length``, ``shortening`` and ``tension`` report the cable's state. The modes,
settings and mode switch are :class:`~softsim.actuators.base.ScalarActuator`'s (measure L, σ = +1,
unilateral); this module holds the cable's geometry and names.
"""
import numpy as np

from ..errors import ActuationError
from ..embedding import EmbeddedPoints
from ..terms.pattern import BlockPattern
from .base import ActuatorConstraint, ActuatorForceTerm, ScalarActuator, renamed


class _CableGeometry:
    """Length of the embedded polyline and its first and second derivatives."""

    def __init__(self, mesh, points, pull_point, eyelet_radius=0.0):
        self.embedding = EmbeddedPoints(mesh, points, radius=eyelet_radius, what="cable point")
        # points = A @ vertex positions (A: the embedding's weights)
        self.vertices, self.A, self.dofs = self.embedding.vertices, self.embedding.weights, self.embedding.dofs
        self.pull_point = None if pull_point is None else np.asarray(pull_point, float)
        self._A3 = self.embedding.local_matrix  # (3p, 3k)

    def points(self, x):
        return self.A @ x[self.vertices]

    def _segments(self, x):
        pts = self.points(x)
        if self.pull_point is not None:
            pts = np.vstack([self.pull_point, pts])
        d = np.diff(pts, axis=0)
        length = np.linalg.norm(d, axis=1)
        if np.any(length <= 1e-15):
            raise ActuationError("two consecutive cable points coincide; the cable direction is undefined")
        return pts, d, length

    def length(self, x):
        return float(self._segments(x)[2].sum())

    def gradient(self, x):
        pts, d, length = self._segments(x)
        n = d / length[:, None]
        gp = np.zeros_like(pts)
        gp[1:] += n
        gp[:-1] -= n
        if self.pull_point is not None:
            gp = gp[1:]
        return self.dofs, (self.A.T @ gp).ravel()

    def _segment_hessians(self, x):
        """(I − n nᵀ)/|d| of each segment, (s, 3, 3)."""
        pts, d, length = self._segments(x)
        n = d / length[:, None]
        return (np.eye(3)[None] - n[:, :, None] * n[:, None, :]) / length[:, None, None]

    def _point_hessian(self, h):
        """Block-tridiagonal Hessian over the polyline points (pull point excluded)."""
        q = len(h) + 1
        Hp = np.zeros((q, 3, q, 3))
        j = np.arange(len(h))
        Hp[j, :, j, :] += h
        Hp[j + 1, :, j + 1, :] += h
        Hp[j, :, j + 1, :] -= h
        Hp[j + 1, :, j, :] -= h
        Hp = Hp.reshape(3 * q, 3 * q)
        return Hp[3:, 3:] if self.pull_point is not None else Hp

    def hessian(self, x):
        HA = self._A3.T @ self._point_hessian(self._segment_hessians(x))   # (3k, 3p) dense
        return np.asarray((self._A3.T @ HA.T).T)

    def structure(self):
        """Which entries of the dense vertex Hessian can be non-zero (segments only couple the
        vertices of consecutive cable points), so the stiffness pattern stays sparse."""
        n_seg = len(self.A) - 1 + (self.pull_point is not None)
        S = np.abs(self._point_hessian(np.ones((n_seg, 3, 3))))
        A = abs(self._A3).toarray()
        return (A.T @ S @ A) > 0


class _LengthConstraint(ActuatorConstraint):
    """The displacement mode of a cable: c(x) = L(x) − (L₀ − δ) ≤ 0 (m); its multiplier is the
    tension (N)."""


class CableForceTerm(ActuatorForceTerm):
    """The term of a force-controlled cable: energy T·L(x) (J) for the tension T (N), gradient
    T ∇L, Hessian T ∇²L on the vertices the cable points are embedded in (a
    :class:`~softsim.terms.pattern.BlockPattern` with the sparse structure of consecutive points)."""


_TensionForce = CableForceTerm   # the private name before the Term protocol (kept for pickles)


class Cable(ScalarActuator):
    """A cable embedded in a body.

    Parameters
    ----------
    points : (p, 3) array
        Rest positions of the cable points in metres, from the pull end to the anchor. Every
        point must lie inside the body.
    pull_point : (3,) array, optional
        A point fixed in space from which the cable enters the body at ``points[0]`` (a motor
        outside the body). Default: none, ``points[0]`` is the pull point, fixed in the material.
    max_shortening : float, optional
        Largest shortening allowed, m (default: half the rest length).
    eyelet_radius : float or (p,) array
        0 (default, SoftRobots' semantics): each point moves with the tet that contains it. A
        positive radius (m; one for all points or one per point) spreads a point over the
        material within that radius (a cable channel, an anchor plate) rather than a point
        eyelet, so the pull does not crush single elements of fine meshes.
    name : str

    Examples
    --------
    A straight cable along a 20 mm block clamped at x = 0, pulled 0.1 mm at its free end:

    >>> from softsim import Cable, FixedBox, Material, Scene, SoftBody, box_mesh
    >>> mesh = box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1))
    >>> scene = Scene(SoftBody(mesh, Material(1e5, 0.45)))
    >>> clamp = scene.add(FixedBox((-1e-3, -1e-3, -1e-3), (1e-3, 0.011, 0.011)))
    >>> cable = scene.add(Cable([[0.019, 0.008, 0.005], [0.001, 0.008, 0.005]]))  # pull end, anchor
    >>> print(f"rest length {cable.rest_length * 1e3:.1f} mm")
    rest length 18.0 mm
    >>> cable.set_shortening(1e-4)                                  # displacement control, m
    >>> scene.solve_static().converged
    True
    >>> print(f"shortening {cable.shortening * 1e3:.3f} mm, tension {cable.tension:.4f} N")
    shortening 0.100 mm, tension 0.0627 N
    """

    sign = 1.0                    # the tension shortens the cable
    unilateral = True             # a cable goes slack rather than push
    force_mode, constraint_mode, initial_mode = "force", "displacement", "displacement"
    force_name, stroke_name = "tension", "shortening"
    force_term, constraint_part = CableForceTerm, _LengthConstraint

    def __init__(self, points, pull_point=None, max_shortening=None, eyelet_radius=0.0, name="cable"):
        self._points = np.atleast_2d(np.asarray(points, float))
        if self._points.shape[0] < 2 - (pull_point is not None) or self._points.shape[1] != 3:
            raise ActuationError(f"{name}: a cable needs at least two points of 3 coordinates, got "
                                 f"shape {self._points.shape}")
        self._pull_point = pull_point
        self._max_shortening = max_shortening
        radius = np.asarray(eyelet_radius, float)
        if not (np.all(np.isfinite(radius)) and np.all(radius >= 0) and radius.ndim <= 1
                and (radius.ndim == 0 or len(radius) == len(self._points))):
            raise ActuationError(f"{name}: eyelet_radius must be a radius >= 0 m or one per cable point")
        self.eyelet_radius = radius
        super().__init__(name)

    # ------------------------------------------------------------------ the measure: the length
    def attach_measure(self, body):
        self._geometry = _CableGeometry(body.mesh, self._points, self._pull_point, self.eyelet_radius)
        self.rest_length = self._geometry.length(body.mesh.vertices)
        self.max_shortening = (0.5 * self.rest_length if self._max_shortening is None
                               else float(self._max_shortening))

    @property
    def rest_measure(self) -> float:
        """The rest length L₀, m."""
        return self.rest_length

    def measure(self, x):
        return self._geometry.length(x)

    def measure_gradient(self, x):
        return self._geometry.gradient(x)

    def measure_pattern(self):
        return BlockPattern(self._geometry.dofs, self._geometry.structure())

    def measure_hessian(self, x, scale, project=False):
        """``scale`` × ∇²L as the dense block on the embedding's dofs (∇²L is PSD: ``project`` is moot)."""
        H = self._geometry.hessian(x)
        return H if scale == 1.0 else scale * H

    def measure_scale(self):
        return self.rest_length

    def energy_origin(self):
        """0: the force mode's energy is T·L (a constant T·L₀ apart from T·(L − L₀))."""
        return 0.0

    def check_force(self, tension):
        tension = float(tension)
        if not np.isfinite(tension) or tension < 0:
            raise ActuationError(f"{self.name}: tension must be a finite number >= 0 N, got {tension}")
        return tension

    def check_stroke(self, shortening):
        shortening = float(shortening)
        if not np.isfinite(shortening) or shortening < 0 or shortening > self.max_shortening:
            raise ActuationError(f"{self.name}: shortening {shortening * 1e3:.4g} mm outside the allowed range "
                                 f"[0, {self.max_shortening * 1e3:.4g}] mm")
        return shortening

    # ------------------------------------------------------------------ control
    def set_shortening(self, shortening: float):
        """Displacement control: impose δ = L₀ − L (m) at the next solve."""
        self.set_stroke(shortening)

    def set_tension(self, tension: float):
        """Force control: pull with ``tension`` newtons (≥ 0) at the next solve."""
        self.set_force(tension)

    def release(self):
        """Let the cable go slack: zero tension (force control), so the body recovers its rest
        length without a constraint that sits exactly on its activation boundary."""
        self.set_tension(0.0)

    # ------------------------------------------------------------------ state
    length = renamed("current_measure", "Current length, m.")
    shortening = renamed("stroke", "Current shortening L₀ − L, m.")
    tension = renamed("force", "Current tension, N (the multiplier under displacement control).")
    target_shortening = renamed("target_stroke", "The shortening displacement control applies now, m (load "
                                                 "stepping ramps it).")

    def points(self) -> np.ndarray:
        """Current positions of the embedded cable points, (p, 3) m."""
        return self._geometry.points(self.body.positions)

    def state(self) -> dict:
        return {"length": self.length, "shortening": self.shortening, "tension": self.tension}

    def output_geometry(self, x) -> list:
        """The cable as a polyline in the output files: from its pull point (if it has one) through
        its points at positions ``x``, with cell data ``tension_N``, ``shortening_m`` and
        ``length_m``."""
        from ..io.parts import polyline_piece

        points = self._geometry.points(x)
        if self._geometry.pull_point is not None:
            points = np.vstack([self._geometry.pull_point, points])
        length = self._geometry.length(x)
        return [polyline_piece("cables", self.name, points,
                               {"tension_N": self.tension, "shortening_m": self.rest_length - length,
                                "length_m": length})]
