"""Input policies for data collection: plain callables ``policy(state, history) -> (l1_mm, l2_mm)``.

``state`` is the current state (y1_mm, y2_mm, theta_deg); ``history`` is a
:class:`learning.data.Trajectory` of the steps so far (inputs (k, 2), states (k+1, 3), the last
state being ``state``), or ``None`` at the start. The output is a pure function of the policy's
constructor settings, ``state`` and ``history`` (randomness is drawn from
``numpy.random.default_rng([seed, k])`` with k = number of steps so far), so a collector that
restarts from a partial file reproduces the same inputs bit for bit.
"""
from __future__ import annotations

import numpy as np

from .data import wrap_degrees
from .excitation import max_activation
from .normalization import Normalizer, paper_input_normalizer
from .rbf import RBFLattice


def _n_steps(history) -> int:
    return 0 if history is None else int(np.asarray(history.inputs).shape[0])


class RandomPolicy:
    """Inputs drawn uniformly in ``[low_mm, high_mm]^2``, independently at every step.

    Parameters
    ----------
    low_mm, high_mm : float
        Bounds of both cable shortenings (mm).
    seed : int
        Step k draws from ``default_rng([seed, k])``.
    """

    name = "random"

    def __init__(self, low_mm: float = 0.0, high_mm: float = 30.0, seed: int = 0):
        if not high_mm > low_mm:
            raise ValueError(f"high_mm ({high_mm}) must exceed low_mm ({low_mm})")
        self.low_mm, self.high_mm, self.seed = float(low_mm), float(high_mm), int(seed)

    def __call__(self, state, history=None):
        rng = np.random.default_rng([self.seed, _n_steps(history)])
        l1, l2 = rng.uniform(self.low_mm, self.high_mm, size=2)
        return float(l1), float(l2)

    def to_dict(self) -> dict:
        return {"name": self.name, "low_mm": self.low_mm, "high_mm": self.high_mm, "seed": self.seed}


class MapTrackingPolicy:
    """Greedy map-tracking input (paper VI-A): excite the least-excited part of the lattice.

    At step k the excitation k_j of every node by the history so far is known (each node's maximum
    activation, :func:`learning.excitation.max_activation`). The next input only moves Z within
    the current theta-plane, so candidates are a grid of ``n_grid x n_grid`` inputs over the
    bounds (by default aligned with the lattice nodes along l1, l2), shifted together by one
    random offset of up to half a grid step (from ``default_rng([seed, k])``, so inputs are not
    confined to the grid). Each candidate Z_c = (l1, l2, theta[k]) is scored by the activation it
    would bring to still-unexcited nodes, ``score(c) = sum_j s_j(Z_c) * (1 - k_j)``, and the best
    one is returned (first on ties). The score is separable over the lattice axes, so a step costs
    a few small tensor contractions.

    Planning (``lookahead`` > 0): the greedy step cannot choose the plane it excites next, since
    theta[k+1] = theta[k] + f_theta(l1, l2) follows from the input. The policy then fits the turn
    model f_theta by least squares on the history so far (quadratic in l1, l2: the measured turns
    dtheta[i] against u[i]; once ``model_warmup`` steps are known) and adds to each candidate's
    score ``lookahead`` x the best score available from the plane it leads to,
    ``V(theta') = max_c' sum_j s_j(l1', l2', theta') (1 - k_j)``: a two-step plan towards the
    least-excited region that the current model can reach. ``lookahead = 0`` is the paper's
    greedy policy.

    Parameters
    ----------
    low_mm, high_mm : float
        Input bounds (mm).
    seed : int
        Seed of the grid offset.
    n_grid : int, optional
        Candidates per input axis (default: the lattice's node count along l1).
    lattice : RBFLattice, optional
        Default: the paper's 17^3 lattice.
    normalizer : Normalizer, optional
        Physical Z = (l1, l2, theta) -> lattice units; default
        :func:`learning.normalization.paper_input_normalizer` (l in the bounds, theta in +-180).
    cutoff : float
        Sparse activation radius of the excitation (units of the width).
    lookahead : float
        Weight of the next plane's best score (0: greedy, the paper's policy).
    model_warmup : int
        Steps of history before the turn model is fitted and the plan is used.

    Notes
    -----
    The excitation is cached between calls and extended with the new history rows; a history
    that is not a continuation of the cached one triggers a full recomputation, so the answer is
    the same as a fresh instance's.
    """

    name = "map_tracking"

    def __init__(self, low_mm: float = 0.0, high_mm: float = 30.0, seed: int = 0,
                 n_grid: int | None = None, lattice: RBFLattice | None = None,
                 normalizer: Normalizer | None = None, cutoff: float = 4.0, lookahead: float = 0.0,
                 model_warmup: int = 20):
        if not high_mm > low_mm:
            raise ValueError(f"high_mm ({high_mm}) must exceed low_mm ({low_mm})")
        self.low_mm, self.high_mm, self.seed = float(low_mm), float(high_mm), int(seed)
        self.lattice = lattice or RBFLattice()
        if self.lattice.dim != 3:
            raise ValueError("MapTrackingPolicy needs a 3-D lattice over (l1, l2, theta)")
        self.normalizer = normalizer or paper_input_normalizer(self.low_mm, self.high_mm)
        self.n_grid = int(n_grid or self.lattice.shape[0])
        if self.n_grid < 2:
            raise ValueError("n_grid must be at least 2")
        self.cutoff = float(cutoff)
        if not lookahead >= 0:
            raise ValueError(f"lookahead must be >= 0, got {lookahead}")
        if int(model_warmup) != model_warmup or model_warmup < 6:
            raise ValueError(f"model_warmup must be an integer >= 6 (the turn model's features), got {model_warmup}")
        self.lookahead, self.model_warmup = float(lookahead), int(model_warmup)
        self._reset()

    def _reset(self):
        self._k = np.zeros(self.lattice.n_nodes)
        self._Z = np.zeros((0, 3))

    def _history_Z(self, history) -> np.ndarray:
        n = _n_steps(history)
        if n == 0:
            return np.zeros((0, 3))
        Z = np.column_stack([np.asarray(history.inputs, float)[:n],
                             wrap_degrees(np.asarray(history.states, float)[:n, 2])])
        return self.normalizer.transform(Z)

    def excitation(self, history) -> np.ndarray:
        """Node excitations k_j after ``history`` (N,), using and updating the cache."""
        Z = self._history_Z(history)
        m = self._Z.shape[0]
        if m > Z.shape[0] or not np.array_equal(self._Z, Z[:m]):
            self._reset()
            m = 0
        for row in Z[m:]:                       # one row at a time: same arithmetic as a fresh run
            max_activation(self.lattice, row[None, :], self.cutoff, out=self._k)
        self._Z = Z
        return self._k

    def candidates(self, n_steps: int) -> np.ndarray:
        """Candidate inputs (n_grid, ) per axis for step ``n_steps``, mm."""
        step = (self.high_mm - self.low_mm) / (self.n_grid - 1)
        shift = np.random.default_rng([self.seed, n_steps]).uniform(-0.5, 0.5, size=2) * step
        base = self.low_mm + step * np.arange(self.n_grid)
        return np.clip(base[None, :] + shift[:, None], self.low_mm, self.high_mm)   # (2, n_grid)

    def __call__(self, state, history=None):
        k = self.excitation(history)
        n = _n_steps(history)
        c = self.candidates(n)                                   # (2, G) mm
        theta = wrap_degrees(float(np.asarray(state, float)[2]))
        lat, eta2 = self.lattice, self.lattice.width ** 2
        Zc = self.normalizer.transform(np.column_stack([c[0], c[1], np.full(self.n_grid, theta)]))
        g = [np.exp(-(Zc[:, d, None] - lat.axis_values(d)[None, :]) ** 2 / eta2) for d in range(3)]
        need = (1.0 - np.minimum(k, 1.0)).reshape(lat.shape)
        score = np.einsum("aj,bk,jkl,l->ab", g[0], g[1], need, g[2][0], optimize=True)
        if self.lookahead > 0 and n >= self.model_warmup:
            score = score + self.lookahead * self._next_plane_value(history, c, theta, g[0], g[1], need)
        a, b = np.unravel_index(int(np.argmax(score)), score.shape)
        return float(c[0, a]), float(c[1, b])

    def _features(self, l1, l2):
        mid, half = 0.5 * (self.low_mm + self.high_mm), 0.5 * (self.high_mm - self.low_mm)
        u1, u2 = (np.asarray(l1, float) - mid) / half, (np.asarray(l2, float) - mid) / half
        return np.stack([np.ones_like(u1), u1, u2, u1 * u1, u2 * u2, u1 * u2], axis=-1)

    def turn_model(self, history) -> np.ndarray:
        """Least-squares coefficients of dtheta (deg) on the quadratic features of (l1, l2)."""
        n = _n_steps(history)
        U = np.asarray(history.inputs, float)[:n]
        dtheta = wrap_degrees(np.diff(np.asarray(history.states, float)[:n + 1, 2]))
        F = self._features(U[:, 0], U[:, 1])
        return np.linalg.solve(F.T @ F + 1e-9 * n * np.eye(F.shape[1]), F.T @ dtheta)

    def _next_plane_value(self, history, c, theta, g0, g1, need):
        """``V(theta')`` (G, G) for the plane each candidate leads to (see the class docstring)."""
        lat, eta2 = self.lattice, self.lattice.width ** 2
        coef = self.turn_model(history)
        grid1, grid2 = np.meshgrid(c[0], c[1], indexing="ij")
        theta_next = wrap_degrees(theta + self._features(grid1, grid2) @ coef)          # (G, G)
        z = self.normalizer.transform(np.column_stack([grid1.ravel(), grid2.ravel(), theta_next.ravel()]))[:, 2]
        g2 = np.exp(-(z[:, None] - lat.axis_values(2)[None, :]) ** 2 / eta2)           # (G*G, n2)
        T = np.einsum("aj,bk,jkl->abl", g0, g1, need, optimize=True).reshape(-1, lat.shape[2])
        return np.max(T @ g2.T, axis=0).reshape(grid1.shape)

    def to_dict(self) -> dict:
        return {"name": self.name, "low_mm": self.low_mm, "high_mm": self.high_mm,
                "seed": self.seed, "n_grid": self.n_grid, "lattice": self.lattice.to_dict(),
                "normalizer": self.normalizer.to_dict(), "cutoff": self.cutoff,
                **({"lookahead": self.lookahead, "model_warmup": self.model_warmup} if self.lookahead > 0 else {})}


POLICIES = {"random": RandomPolicy, "map_tracking": MapTrackingPolicy}


def make_policy(name: str, **settings):
    """A policy by name (``"random"`` or ``"map_tracking"``) with keyword settings."""
    try:
        cls = POLICIES[name.replace("-", "_")]
    except KeyError:
        raise ValueError(f"unknown policy {name!r}; expected one of {sorted(POLICIES)}") from None
    return cls(**settings)
