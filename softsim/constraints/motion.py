"""Prescribed motion of a region: its vertices follow a rigid motion along a path in time (a
finger's attachment to a moving gripper base, a clamp that turns).

A :class:`RigidPath` is keyframes of a translation and a rotation (rotation vectors, radians),
interpolated linearly in time (the rotation by spherical interpolation), held constant outside
its times. A :class:`PrescribedMotion` is a :class:`~softsim.constraints.FixedRegion` whose
targets are the region's positions when it was attached, moved rigidly by the path:

    target_i(t) = p + T(t) + R(t) (X_i − p),

with p the ``pivot`` (default the region's centroid at attachment). :meth:`PrescribedMotion.move_to`
sets the targets of time t; a static solve ramps to them in load increments like any fixed
region's, an implicit-Euler step applies them at its start (``ImplicitEuler.step``).
"""
import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from .fixed import FixedRegion


class RigidPath:
    """A rigid motion in time: keyframes (times s, translations m, rotation vectors rad).

    Parameters
    ----------
    times : (k,) array
        Increasing times, s.
    translations : (k, 3) array, optional
        Translation at each time, m (default zero).
    rotations : (k, 3) array, optional
        Rotation vector (axis × angle, rad) at each time (default none).

    Examples
    --------
    >>> path = RigidPath([0.0, 1.0], translations=[[0, 0, 0], [0, 0, 0.01]])
    >>> path.translation(0.25).tolist()
    [0.0, 0.0, 0.0025]
    """

    def __init__(self, times, translations=None, rotations=None):
        self.times = np.atleast_1d(np.asarray(times, float))
        k = len(self.times)
        if k == 0 or not np.all(np.isfinite(self.times)) or np.any(np.diff(self.times) <= 0):
            raise ValueError(f"a path needs increasing finite times (s), got {times!r}")
        self.translations = self._keys(translations, k, "translations")
        self.rotations = self._keys(rotations, k, "rotations")
        self._slerp = Slerp(self.times, Rotation.from_rotvec(self.rotations)) if k > 1 else None

    @staticmethod
    def _keys(values, k, what):
        if values is None:
            return np.zeros((k, 3))
        v = np.asarray(values, float)
        if v.shape != (k, 3) or not np.all(np.isfinite(v)):
            raise ValueError(f"path {what}: need ({k}, 3) finite values, got shape {v.shape}")
        return v

    def _clamped(self, t):
        t = float(t)
        if not np.isfinite(t):
            raise ValueError(f"path time must be finite, got {t!r}")
        return min(max(t, self.times[0]), self.times[-1])

    def translation(self, t) -> np.ndarray:
        """T(t), m."""
        t = self._clamped(t)
        return np.array([np.interp(t, self.times, self.translations[:, a]) for a in range(3)])

    def rotation(self, t) -> np.ndarray:
        """R(t), (3, 3)."""
        if self._slerp is None:
            return Rotation.from_rotvec(self.rotations[0]).as_matrix()
        return self._slerp([self._clamped(t)]).as_matrix()[0]


class PrescribedMotion(FixedRegion):
    """A region of a body moved rigidly along a :class:`RigidPath`.

    Parameters
    ----------
    path : RigidPath
    vertices, box : as :class:`~softsim.constraints.FixedRegion` (one of them)
    pivot : (3,) array, optional
        Centre of the rotation, m (default the region's centroid when attached).
    name : str

    Examples
    --------
    >>> from softsim import Material, Scene, SoftBody, box_mesh
    >>> scene = Scene(SoftBody(box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1)), Material(1e5, 0.45)))
    >>> lift = scene.add(PrescribedMotion(RigidPath([0, 1], [[0, 0, 0], [0, 0, 0.002]]),
    ...                                   box=((-1e-3, -1, -1), (1e-3, 1, 1))))
    >>> lift.move_to(0.5)
    >>> scene.solve_static().converged
    True
    >>> print(f"{scene.displacements[lift.vertices, 2].mean() * 1e3:.3f} mm")
    1.000 mm
    """

    def __init__(self, path, vertices=None, box=None, pivot=None, name="motion"):
        if not isinstance(path, RigidPath):
            raise TypeError(f"prescribed motion needs a softsim RigidPath, got {type(path).__name__}")
        super().__init__(vertices=vertices, box=box, enabled=True, name=name)
        self.path = path
        self._pivot = None if pivot is None else np.asarray(pivot, float).reshape(3)
        self.time = None

    def attach(self, body):
        super().attach(body)
        self.reference = self.targets.copy()       # the region where it was attached
        self.pivot = self.reference.mean(axis=0) if self._pivot is None else self._pivot

    def targets_at(self, t) -> np.ndarray:
        """The region's positions at time t, (k, 3) m."""
        R = self.path.rotation(t)
        return self.pivot + self.path.translation(t) + (self.reference - self.pivot) @ R.T

    def move_to(self, t):
        """Request the targets of time t (s) for the next solve or step."""
        self.time = float(t)
        self.set_targets(self.targets_at(t))
