"""Per-column affine normalisation to the RBF lattice's box (paper VI-B: all data to [-1.2, 1.2]).

A :class:`Normalizer` maps column c by ``z = (x - low[c]) * scale[c] + target_low`` with
``scale[c] = (target_high - target_low) / (high[c] - low[c])``. ``low``/``high`` are either fitted
(data min/max) or given as physical bounds (e.g. l in [0, 30] mm, theta in [-180, 180] deg, as in the
paper). Increments (differences of states) transform with the scale only:
``dz = dx * scale`` (:meth:`Normalizer.transform_increment`).
"""
from __future__ import annotations

import numpy as np

DEFAULT_RANGE = (-1.2, 1.2)


class Normalizer:
    """Fitted, storable min/max normalisation to ``feature_range`` (default [-1.2, 1.2]).

    Parameters
    ----------
    feature_range : (float, float)
        Target interval.
    low, high : array-like, optional
        Fixed physical bounds per column. When both are given, :meth:`fit` keeps them (it only
        checks the column count); otherwise :meth:`fit` takes the data min/max.

    Notes
    -----
    A column with zero range (constant data) gets scale 1 and is centred on the middle of the
    target interval, rather than dividing by zero.
    """

    def __init__(self, feature_range=DEFAULT_RANGE, low=None, high=None):
        self.feature_range = (float(feature_range[0]), float(feature_range[1]))
        if not self.feature_range[0] < self.feature_range[1]:
            raise ValueError(f"feature_range must be increasing, got {feature_range}")
        self.low = None if low is None else np.atleast_1d(np.asarray(low, dtype=float))
        self.high = None if high is None else np.atleast_1d(np.asarray(high, dtype=float))
        if (self.low is None) != (self.high is None):
            raise ValueError("give both low and high, or neither")
        if self.low is not None:
            self._check_bounds()

    @classmethod
    def from_bounds(cls, low, high, feature_range=DEFAULT_RANGE) -> "Normalizer":
        """A normaliser with fixed physical bounds (no fitting needed)."""
        return cls(feature_range, low, high)

    def _check_bounds(self):
        if self.low.shape != self.high.shape:
            raise ValueError(f"low {self.low.shape} and high {self.high.shape} differ in shape")
        if not (np.all(np.isfinite(self.low)) and np.all(np.isfinite(self.high))):
            raise ValueError("normalisation bounds must be finite")
        if np.any(self.high < self.low):
            raise ValueError(f"high {self.high} below low {self.low}")

    @property
    def is_fitted(self) -> bool:
        return self.low is not None

    def fit(self, X) -> "Normalizer":
        """Take low/high = column min/max of ``X`` (n, d), unless fixed bounds were given."""
        X = _as_2d(X)
        if not np.all(np.isfinite(X)):
            raise ValueError("cannot fit a normaliser on non-finite data")
        if X.shape[0] == 0:
            raise ValueError("cannot fit a normaliser on zero samples")
        if self.is_fitted:
            if X.shape[1] != self.low.size:
                raise ValueError(f"data has {X.shape[1]} columns, bounds have {self.low.size}")
            return self
        self.low, self.high = X.min(axis=0), X.max(axis=0)
        return self

    def _require(self, X):
        if not self.is_fitted:
            raise RuntimeError("Normalizer is not fitted; call fit() or use from_bounds()")
        X = _as_2d(X)
        if X.shape[1] != self.low.size:
            raise ValueError(f"data has {X.shape[1]} columns, normaliser has {self.low.size}")
        return X

    @property
    def scale(self) -> np.ndarray:
        """Target units per physical unit, per column."""
        span = self.high - self.low
        width = self.feature_range[1] - self.feature_range[0]
        return np.where(span > 0, width / np.where(span > 0, span, 1.0), 1.0)

    @property
    def offset(self) -> np.ndarray:
        """``z = x * scale + offset``."""
        span = self.high - self.low
        mid_t = 0.5 * (self.feature_range[0] + self.feature_range[1])
        return np.where(span > 0, self.feature_range[0] - self.low * self.scale,
                        mid_t - self.low * self.scale)

    def transform(self, X) -> np.ndarray:
        """Physical -> normalised, shape preserved."""
        Xa = self._require(X)
        return (Xa * self.scale + self.offset).reshape(np.shape(X))

    def inverse_transform(self, Z) -> np.ndarray:
        """Normalised -> physical."""
        Za = self._require(Z)
        return ((Za - self.offset) / self.scale).reshape(np.shape(Z))

    def transform_increment(self, dX) -> np.ndarray:
        """Scale differences of physical values to normalised units (no offset)."""
        return (self._require(dX) * self.scale).reshape(np.shape(dX))

    def inverse_transform_increment(self, dZ) -> np.ndarray:
        """Normalised differences -> physical differences."""
        return (self._require(dZ) / self.scale).reshape(np.shape(dZ))

    def fit_transform(self, X) -> np.ndarray:
        return self.fit(X).transform(X)

    def to_dict(self) -> dict:
        """JSON-serialisable settings (inverse of :meth:`from_dict`)."""
        return {"feature_range": list(self.feature_range),
                "low": None if self.low is None else self.low.tolist(),
                "high": None if self.high is None else self.high.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "Normalizer":
        return cls(tuple(d.get("feature_range", DEFAULT_RANGE)), d.get("low"), d.get("high"))

    def __eq__(self, other):
        return isinstance(other, Normalizer) and self.to_dict() == other.to_dict()

    def __repr__(self):
        return (f"Normalizer(feature_range={self.feature_range}, low={None if self.low is None else self.low.tolist()}, "
                f"high={None if self.high is None else self.high.tolist()})")


def _as_2d(X) -> np.ndarray:
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        return X.reshape(1, -1)
    if X.ndim != 2:
        raise ValueError(f"expected a 1-D or 2-D array, got shape {X.shape}")
    return X


def paper_input_normalizer(low_mm=0.0, high_mm=30.0) -> Normalizer:
    """Bounds of the paper's inputs Z = (l1, l2, theta): l in [low_mm, high_mm], theta in [-180, 180]."""
    return Normalizer.from_bounds([low_mm, low_mm, -180.0], [high_mm, high_mm, 180.0])


def fit_state_normalizer(trajectories, theta_bounds=(-180.0, 180.0)) -> Normalizer:
    """State normaliser (y1, y2, theta): y1, y2 from the data min/max, theta from fixed bounds.

    Used to express increments dX in normalised units (the paper's error E is on normalised data).
    """
    states = np.concatenate([t.states for t in trajectories])
    low = [states[:, 0].min(), states[:, 1].min(), theta_bounds[0]]
    high = [states[:, 0].max(), states[:, 1].max(), theta_bounds[1]]
    return Normalizer.from_bounds(low, high)
