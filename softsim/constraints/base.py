"""The protocol between a body's attachments and the solvers.

A *component* is anything attached to a body that enters its equations. There are three kinds:

- :class:`PotentialForce` adds an energy ``energy(x)`` with gradient and (optional) Hessian —
  gravity, point loads, a force-controlled cable, later contact; it is a
  :class:`softsim.terms.Term` (the protocol of every part of the potential the solvers minimise)
  that is also a component;
- :class:`Constraint` is a scalar condition ``c(x) = 0`` (or ``c(x) ≤ 0`` if ``unilateral``)
  enforced exactly with a Lagrange multiplier — a displacement-controlled cable;
- :class:`Dirichlet` fixes vertices at target positions — fixed boxes.

Positions ``x`` are always the (n, 3) array of current vertex positions in metres. Sparse
derivatives are returned as ``(dofs, values)`` with ``dofs = 3 * vertex + axis``.

Load stepping: when a solve fails, the solver retries in increments and calls
``set_load_fraction(s)`` with s in (0, 1] on every component, which interpolates between the
state committed by the last converged solve (s = 0) and the requested one (s = 1). After a
converged solve the solver calls ``commit()``. Loads (gravity, point loads, cable tensions) start
from zero when a component is created, so the first solve ramps them from no load; prescribed
quantities (cable shortening, fixed-region targets) ramp from their committed values.

Control: a component's settings are returned by ``control_values(which)`` and set by
``set_control_values(values, which)`` (the entries of :class:`softsim.state.Control`); the base
class's ``set_load_fraction`` interpolates them with the one ramp
:func:`softsim.state.lerp_values`, so components only say what their settings are.

Solver state: what a solve writes into a component besides the positions (a constraint's
multiplier and active flag) is returned by ``solver_state()`` and put back by
``set_solver_state(state)``; :meth:`softsim.scene.Scene.snapshot` collects it for every component,
so a failed solve attempt can be undone completely.
"""
import numpy as np

from ..state import lerp_values
from ..terms.base import Term
from ..terms.pattern import BlockPattern


class Component:
    """Base class of everything attached to a body (see module docstring)."""

    body = None

    def attach(self, body):
        """Called once when the component is added to a scene with this body."""
        self.body = body

    def set_load_fraction(self, fraction: float):
        """Apply ``fraction`` of the change requested since the last commit (load stepping): the
        one ramp :func:`softsim.state.lerp_values` between :meth:`control_values` ``"committed"``
        and ``"requested"``."""
        requested = self.control_values("requested")
        if requested is not None:
            self.set_control_values(lerp_values(self.control_values("committed"), requested, fraction), "applied")

    def control_values(self, which: str = "applied"):
        """The component's settings as a dict of numbers / arrays / switches (its entry of
        :class:`softsim.state.Control`): ``"applied"`` (what the solver uses now), ``"requested"``
        (asked for since the last commit) or ``"committed"`` (at the last converged solve);
        None for a component without settings."""
        return None

    def set_control_values(self, values: dict, which: str = "requested"):
        """Set the values returned by :meth:`control_values`: ``"requested"`` as the component's
        setters do (a load-stepped solve ramps there from the committed values), ``"applied"``
        only what the solver uses now (load stepping)."""

    def commit(self):
        """Record the current settings as converged."""

    def solver_state(self):
        """What a solve writes into this component (besides the positions), as a value that
        :meth:`set_solver_state` accepts; None for components the solver does not write."""
        return None

    def set_solver_state(self, state):
        """Put back a value returned by :meth:`solver_state`."""

    def parts(self):
        """The primitive components (PotentialForce / Constraint / Dirichlet) this one stands
        for right now; a compound component such as a cable returns the part of its current
        control mode."""
        return [self]

    def output_geometry(self, x) -> list:
        """What this component draws in a frame of the output files at body positions ``x``
        (n, 3) m: a list of :class:`softsim.io.parts.OutputPiece` (a cable's polyline, a cavity's
        wall, a contact's obstacles); none by default."""
        return []

    def output_body_fields(self, x) -> dict:
        """Fields this component adds to the body's frame at positions ``x``:
        ``{name: ("point" | "cell", values)}`` with units in the names (a contact's
        ``contact_pressure_Pa``); none by default."""
        return {}


class PotentialForce(Component, Term):
    """A scene component that is a :class:`~softsim.terms.base.Term` of the potential: energy,
    gradient and Hessian in SI units (J, N, N/m) — gravity, point loads, a force-controlled cable.

    The Hessian may be given the simple way, as a dense block on a few dofs: define
    :meth:`hessian_dofs` (and optionally :meth:`hessian_structure`) and return the (k, k) block from
    ``hessian(x)``; the default :meth:`pattern` turns them into a
    :class:`~softsim.terms.pattern.BlockPattern`. Or override :meth:`pattern` with any pattern of
    :mod:`softsim.terms.pattern`. Load stepping and commits come from :class:`Component`.
    """

    _block_pattern = None

    def energy(self, x: np.ndarray) -> float:
        raise NotImplementedError(f"{type(self).__name__}.energy")

    def gradient(self, x: np.ndarray):
        """``(dofs, values)``: ∂energy/∂x on the listed dofs."""
        raise NotImplementedError(f"{type(self).__name__}.gradient")

    def hessian_dofs(self):
        """Dofs of the (dense) Hessian block, fixed for the life of the component, or None
        if the Hessian is zero."""
        return None

    def hessian_structure(self):
        """Boolean (k, k) mask of the block entries that can be non-zero (default: all)."""
        return None

    def pattern(self):
        """:class:`~softsim.terms.pattern.BlockPattern` of :meth:`hessian_dofs` (built once)."""
        return _block_pattern(self)

    def hessian(self, x: np.ndarray, project: bool = False):
        """Dense (k, k) Hessian block on ``hessian_dofs()``, or None."""
        return None


class Constraint(Component):
    """A scalar constraint c(x) = 0 enforced with a Lagrange multiplier (the ``multiplier``
    attribute after a solve). If ``unilateral`` is True the constraint is c(x) ≤ 0 with
    multiplier ≥ 0 (a cable may go slack but cannot push)."""

    unilateral = False
    name = None    #: how the solve result names the multiplier (``constraint<i>`` when None)
    multiplier = 0.0
    active = True  #: whether the constraint was active at the last solution
    dynamic = False  #: whether :meth:`pattern` may change between solves
    _block_pattern = None

    def solver_state(self):
        return (float(self.multiplier), bool(self.active))

    def set_solver_state(self, state):
        self.multiplier, self.active = state

    def value(self, x: np.ndarray) -> float:
        raise NotImplementedError

    def jacobian(self, x: np.ndarray):
        """``(dofs, values)``: ∂c/∂x."""
        raise NotImplementedError

    def hessian_dofs(self):
        return None

    def hessian_structure(self):
        """Boolean (k, k) mask of the block entries that can be non-zero (default: all)."""
        return None

    def hessian(self, x: np.ndarray):
        """Dense ∂²c/∂x² on ``hessian_dofs()`` (the solver adds multiplier × this)."""
        return None

    def pattern(self):
        """:class:`~softsim.terms.pattern.BlockPattern` of :meth:`hessian_dofs` (built once), or
        None when ∂²c is zero."""
        return _block_pattern(self)

    def scale(self) -> float:
        """A magnitude of c used for the convergence test (metres for length constraints)."""
        return 1.0


class Dirichlet(Component):
    """Fixes the ``axes`` components of ``vertices`` at ``targets`` (n_fixed, 3) while ``enabled``
    (all three by default; a roller or a symmetry plane fixes one, the others stay free and the
    targets' other columns are ignored)."""

    enabled = True
    vertices = np.zeros(0, dtype=np.int64)
    targets = np.zeros((0, 3))
    axes = (0, 1, 2)

    def fixed_dofs(self) -> np.ndarray:
        """The dofs ``3 * vertex + axis`` this part holds, vertex-major."""
        return (3 * np.asarray(self.vertices)[:, None] + np.asarray(self.axes)).ravel()

    def apply_to(self, x: np.ndarray, rest: np.ndarray = None) -> None:
        """Write the targets into the fixed components of the (n, 3) positions ``x`` (in place);
        with ``rest`` (the rest positions), ``x`` holds displacements and gets targets − rest."""
        axes, v = np.asarray(self.axes), np.asarray(self.vertices)[:, None]
        values = np.asarray(self.targets)[:, axes]
        x[v, axes] = values if rest is None else values - rest[v, axes]


def _block_pattern(part):
    """The :class:`BlockPattern` of ``part.hessian_dofs()`` / ``hessian_structure()``, built once
    and kept on the part; None when the part has no Hessian block."""
    if part._block_pattern is None:
        dofs = part.hessian_dofs()
        if dofs is None:
            return None
        part._block_pattern = BlockPattern(dofs, part.hessian_structure())
    return part._block_pattern
