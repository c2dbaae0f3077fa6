"""A trained motion-dynamics model: lattice + input normalisation + constant weights.

``predict_increment(Z)`` gives dx = Ts W^T S(Z_n) for physical Z = (l1 mm, l2 mm, theta deg),
Z_n being Z normalised to the lattice box; weights are stored in normalised increment units when
a state normaliser is attached (the paper's convention) and converted back to mm / degrees.

Two uses of the model on a test trajectory:

* :meth:`DynamicsModel.estimate` -- the estimator of eq 12,
  ``xbar[k+1] = xbar[k] + Ts B (xbar[k] - x[k]) + Ts W^T S(Z[k])``, driven by the measured states.
  B = b I with b = -0.8 by default. The paper prints ``diag[0.8, 0.8, 0.8]``, but its own
  condition -1/Ts < b < 0 requires a negative b: the estimation error obeys
  ``eps[k+1] = (1 + Ts b) eps[k] + model error``, which with b = +0.8, Ts = 1 grows by 1.8 per
  step, and with b = -0.8 shrinks by 0.2 per step.
* :meth:`DynamicsModel.rollout` -- open-loop prediction from x[0] with the inputs only.

Files (``.npz``, loaded with ``allow_pickle=False``): ``weights`` (N, p) and ``settings`` (a JSON
string with the lattice, normalisers, learning settings and format version).
"""
from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from .data import wrap_degrees
from .errors import DataError
from .normalization import Normalizer
from .rbf import RBFLattice

FORMAT_VERSION = 1
THETA = 2  # column of theta in states and inputs Z


class DynamicsModel:
    """Constant-weight RBF model of x[k+1] - x[k] = Ts f(l1, l2, theta).

    Parameters
    ----------
    lattice : RBFLattice
    weights : ndarray, shape (N, p)
    input_normalizer : Normalizer or None
        Physical Z -> lattice units (None: Z is already normalised).
    state_normalizer : Normalizer or None
        Its scale converts normalised increments back to physical ones (None: weights are in
        physical increment units).
    ts : float
        Sampling period Ts.
    cutoff : float
        Sparse evaluation radius (units of the width).
    settings : dict, optional
        Learning settings, kept for the record.
    """

    def __init__(self, lattice: RBFLattice, weights, input_normalizer: Normalizer | None = None,
                 state_normalizer: Normalizer | None = None, ts: float = 1.0, cutoff: float = 4.0,
                 settings: dict | None = None):
        self.lattice = lattice
        self.weights = np.asarray(weights, dtype=float)
        if self.weights.ndim == 1:
            self.weights = self.weights[:, None]
        if self.weights.shape[0] != lattice.n_nodes:
            raise ValueError(f"weights have {self.weights.shape[0]} rows, lattice has {lattice.n_nodes}")
        self.input_normalizer = input_normalizer
        self.state_normalizer = state_normalizer
        self.ts = float(ts)
        self.cutoff = float(cutoff)
        self.settings = dict(settings or {})

    @property
    def n_outputs(self) -> int:
        return self.weights.shape[1]

    def normalise_inputs(self, Z) -> np.ndarray:
        Z = np.atleast_2d(np.asarray(Z, dtype=float))
        return Z if self.input_normalizer is None else self.input_normalizer.transform(Z)

    def predict_normalised(self, Zn) -> np.ndarray:
        """Ts W^T S(Zn) for normalised inputs, in the weights' units, shape (n, p)."""
        return self.ts * self.lattice.evaluate(self.weights, np.atleast_2d(Zn), self.cutoff)

    def predict_increment(self, Z) -> np.ndarray:
        """One-step increments x[k+1] - x[k] for physical Z (n, q), shape (n, p), physical units."""
        d = self.predict_normalised(self.normalise_inputs(Z))
        return d if self.state_normalizer is None else self.state_normalizer.inverse_transform_increment(d)

    predict = predict_increment

    def _z(self, u, x) -> np.ndarray:
        return np.concatenate([np.asarray(u, float).ravel(), [wrap_degrees(float(x[THETA]))]])

    def rollout(self, x0, inputs) -> np.ndarray:
        """Open-loop states from ``x0`` (3,) under ``inputs`` (K, 2): (K+1, 3), theta wrapped.

        Each step needs the previous prediction, so this is a loop of K sparse evaluations.
        """
        inputs = np.asarray(inputs, dtype=float).reshape(-1, 2)
        X = np.empty((inputs.shape[0] + 1, 3))
        X[0] = np.asarray(x0, dtype=float)
        for k in range(inputs.shape[0]):
            X[k + 1] = X[k] + self.predict_increment(self._z(inputs[k], X[k])[None, :])[0]
            X[k + 1, THETA] = wrap_degrees(X[k + 1, THETA])
        return X

    def estimate(self, states, inputs, b: float = -0.8) -> np.ndarray:
        """The estimator of eq 12 along a measured trajectory.

        Parameters
        ----------
        states : (K+1, 3) measured x[k]; inputs : (K, 2); b : float
            B = b I, stable for -1/Ts < b < 0 (see module docstring on the paper's sign).

        Returns
        -------
        ndarray (K+1, 3)
            xbar[k], with xbar[0] = x[0]; theta wrapped.
        """
        states = np.asarray(states, dtype=float)
        inputs = np.asarray(inputs, dtype=float).reshape(-1, 2)
        if states.shape != (inputs.shape[0] + 1, 3):
            raise ValueError(f"states {states.shape} must be (K+1, 3) for {inputs.shape[0]} inputs")
        if not -1.0 / self.ts < b < 0:
            raise ValueError(f"b = {b} outside the stable range (-1/Ts, 0) = ({-1.0 / self.ts}, 0)")
        Z = np.column_stack([inputs, wrap_degrees(states[:-1, THETA])])
        f = self.predict_increment(Z)            # Ts W^T S(Z[k]), independent of xbar
        Xb = np.empty_like(states)
        Xb[0] = states[0]
        for k in range(inputs.shape[0]):
            diff = Xb[k] - states[k]
            diff[THETA] = wrap_degrees(diff[THETA])
            Xb[k + 1] = Xb[k] + self.ts * b * diff + f[k]
            Xb[k + 1, THETA] = wrap_degrees(Xb[k + 1, THETA])
        return Xb

    # -- storage ------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {"format_version": FORMAT_VERSION, "lattice": self.lattice.to_dict(),
                "input_normalizer": None if self.input_normalizer is None else self.input_normalizer.to_dict(),
                "state_normalizer": None if self.state_normalizer is None else self.state_normalizer.to_dict(),
                "ts": self.ts, "cutoff": self.cutoff, "settings": self.settings}

    def save(self, path) -> Path:
        """Write ``path`` (``.npz``) atomically."""
        path = Path(path)
        buf = io.BytesIO()
        np.savez(buf, weights=self.weights, settings=np.array(json.dumps(self.to_dict())))
        path.parent.mkdir(parents=True, exist_ok=True)
        from tiruntime.atomic import atomic_write
        atomic_write(path, buf.getvalue())
        return path

    @classmethod
    def load(cls, path) -> "DynamicsModel":
        """Read a model written by :meth:`save`; raises DataError on a bad file (naming it, and
        saying it is not a softsim model file and why)."""
        import zipfile
        path = Path(path)
        not_model = f"{path}: not a softsim model file"
        try:
            if not zipfile.is_zipfile(path):  # (np.load would take it for a pickle and say so)
                raise DataError(f"{not_model}: not an .npz archive, it is empty, truncated or another kind of "
                                "file (`softsim train` writes the model files)")
            with np.load(path, allow_pickle=False) as z:
                missing = [k for k in ("weights", "settings") if k not in z.files]
                if missing:
                    raise DataError(f"{not_model}: it lacks the array(s) {missing} (it holds {sorted(z.files)})")
                weights = z["weights"]
                meta = json.loads(str(z["settings"]))
        except DataError:
            raise
        except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise DataError(f"{not_model}: {' '.join(str(exc).split()) or type(exc).__name__}") from None
        if not isinstance(meta, dict):
            raise DataError(f"{not_model}: its settings are not a JSON object")
        if meta.get("format_version") != FORMAT_VERSION:
            raise DataError(f"{path}: unsupported model format version {meta.get('format_version')}")
        norm = lambda d: None if d is None else Normalizer.from_dict(d)  # noqa: E731
        return cls(RBFLattice.from_dict(meta["lattice"]), weights, norm(meta["input_normalizer"]),
                   norm(meta["state_normalizer"]), meta["ts"], meta["cutoff"], meta.get("settings"))


def save_model(model: DynamicsModel, path) -> Path:
    """Save ``model`` to ``path`` (.npz)."""
    return model.save(path)


def load_model(path) -> DynamicsModel:
    """Load a model saved by :func:`save_model`."""
    return DynamicsModel.load(path)
