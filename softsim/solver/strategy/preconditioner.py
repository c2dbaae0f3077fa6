"""Preconditioners of the reuse strategies: a stored factorisation, optionally turned by node
rotations (SOFA's ``WarpPreconditioner``).

On a slender body in motion most of the change of K between steps is rotation: an element turned
by R has the stiffness Q K Qᵀ (Q = diag(R, ...)), and a turn of a few milliradians mixes the axial
stiffness into the soft bending directions, so an unrotated stored matrix soon serves poorly.
A warped :class:`StoredFactorization` keeps the node rotations R⁰_v of the configuration it
factorised (:meth:`ElasticTerm.node_rotations <softsim.terms.elastic.ElasticTerm.node_rotations>`)
and solves with W K⁰⁻¹ Wᵀ, W = diag(R_v R⁰_vᵀ) over the free nodes: the stored factor turned by
the rotation since (:class:`WarpedFactorization`). Where a fixed set leaves part of a node free
the stored factorisation is used unturned.
"""
import numpy as np

from ..linear.base import Factorization


def node_rotations(problem):
    """The node rotations (n, 3, 3) at the problem's current positions, from its elastic term."""
    return problem.scene.elastic_term.node_rotations()


def direct_solver(base, precision="double"):
    """The direct solver that factorises: ``base`` itself, or (None) PARDISO where MKL loads (in
    ``precision``), else SuperLU (the preference of ``"auto"``; always double precision)."""
    if base is not None:
        if not callable(getattr(base, "factorize", None)):
            raise TypeError(f"base must be a linear solver with factorize(), got {type(base).__name__}")
        return base
    from ..linear.pardiso import PardisoSolver
    from ..linear.splu import ScipySolver
    try:
        return PardisoSolver(precision=precision)
    except (ImportError, OSError):
        return ScipySolver()


def read_only(a) -> np.ndarray:
    """``a`` itself if it is a read-only array (shared: memories replace arrays, never write them),
    else a read-only copy."""
    if isinstance(a, np.ndarray) and not a.flags.writeable:
        return a
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


class StoredFactorization:
    """A factorisation of an earlier matrix kept for reuse while ``rule`` allows it, turned by the
    node rotations since it was made where ``warp``.

    Parameters
    ----------
    base : linear solver or None
        The direct solver that factorises (None: PARDISO where MKL loads, in ``precision``, else
        SuperLU).
    rule : ReuseRule
        When the stored factorisation may be reused.
    warp : bool
        Turn the stored factorisation by the node rotations since it was made.
    precision : {"double", "single"}
        Precision of the default base.
    """

    def __init__(self, base, rule, warp=False, precision="double"):
        self.base = direct_solver(base, precision)
        self.rule = rule
        self.warp = bool(warp)
        self.reference = None   # node rotations (n, 3, 3) of the stored factorisation

    def record(self, rotations, copy=False):
        """The node rotations (n, 3, 3) of the configuration just factorised (None: unknown)."""
        if rotations is None:
            self.reference = None
        else:
            self.reference = np.array(rotations, dtype=np.float64, copy=True) if copy else read_only(rotations)

    def turned(self, fact, rotations, free):
        """``fact`` turned by ``rotations`` (the node rotations now) relative to the recorded
        ones, where this preconditioner warps and ``free`` (the pattern's free dofs) are whole
        nodes; else ``fact`` itself."""
        if not self.warp or rotations is None or self.reference is None or free is None or not whole_nodes(free):
            return fact
        return WarpedFactorization(fact, relative_turn(rotations, self.reference), free)


class WarpedFactorization(Factorization):
    """A stored factorisation of K⁰ turned by node rotations: solve(b) = W K⁰⁻¹ Wᵀ b with
    W = diag(ΔR_v) over the free nodes (ΔR_v = R_v R⁰_vᵀ, the rotation of node v since K⁰ was
    factorised). Positive definite where K⁰ is."""

    negative_eigenvalues = 0

    def __init__(self, factorization, rotations, free):
        self._fact = factorization
        self._R = rotations[np.asarray(free)[::3] // 3]     # (free nodes, 3, 3)

    def solve(self, b):
        b = np.asarray(b, dtype=np.float64)
        n = b.shape[0]
        y = self._fact.solve(turn(self._R, b.reshape(n // 3, 3, -1), transpose=True).reshape(b.shape))
        return turn(self._R, np.asarray(y, dtype=np.float64).reshape(n // 3, 3, -1)).reshape(b.shape)


def turn(R, v, transpose=False):
    """R_v v_v (or R_vᵀ v_v) for every node: R (nodes, 3, 3), v (nodes, 3, k) -> (nodes, 3, k)
    (einsum: several times faster than a batched matmul of 3×3 blocks)."""
    return np.einsum("nji,njk->nik" if transpose else "nij,njk->nik", R, v)


def relative_turn(rotations, reference):
    """ΔR_v = R_v R⁰_vᵀ for every node, (n, 3, 3): nine sums of three column products (3-4×
    faster than a batched matmul or einsum of 3×3 blocks)."""
    out = np.empty_like(rotations)
    for i in range(3):
        for k in range(3):
            out[:, i, k] = rotations[:, i, 0] * reference[:, k, 0] + rotations[:, i, 1] * reference[:, k, 1] + \
                rotations[:, i, 2] * reference[:, k, 2]
    return out


def whole_nodes(free) -> bool:
    """Whether the free dofs are whole nodes (3 v, 3 v + 1, 3 v + 2 in order): warping needs it."""
    free = np.asarray(free)
    if len(free) % 3:
        return False
    triples = free.reshape(-1, 3)
    return bool(np.all(triples[:, 0] % 3 == 0) and np.all(triples - triples[:, :1] == np.arange(3)))


class StoresFactorization:
    """What a reuse strategy that keeps a :class:`StoredFactorization` (``self.stored``) shows of
    it: the direct solver that factorises, the reuse rule, whether it is warped."""

    stored: "StoredFactorization"

    @property
    def base(self):
        return self.stored.base

    @property
    def rule(self):
        """The :class:`~softsim.solver.strategy.rule.ReuseRule` that decides when to refactorise."""
        return self.stored.rule

    @property
    def warp(self) -> bool:
        return self.stored.warp
