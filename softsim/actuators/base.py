"""The one actuator base: a scalar measure of the body, driven by a force or held by a constraint.

An actuator such as a cable or a pressurised cavity acts on the body through one scalar *measure*
m(x) of the vertex positions x (a cable's length in m, a cavity's volume in m³). A
:class:`ScalarActuator` says only how to compute the measure and its derivatives; the base holds
everything else once:

- the **sign** σ = ±1 says which way a positive actuation force f drives the measure: −σ (a
  cable's tension shortens it, σ = +1; a cavity's pressure grows it, σ = −1);
- **force mode** (``force_mode``): a prescribed force f adds the energy σ f (m(x) − m_e) (J), with
  m_e the :meth:`~ScalarActuator.energy_origin` (a constant: it changes no force). It is a load:
  it ramps with the load fraction from zero and does not depend on any time step;
- **constraint mode** (``constraint_mode``): a prescribed *stroke* s, how far the measure moved
  from its rest value m₀ in the direction the force drives it, s = −σ (m − m₀) (a cable's
  shortening, a cavity's volume growth), is imposed exactly as the constraint
  c(x) = σ (m(x) − m*) = 0 with m* = m₀ − σ s (``≤ 0`` if ``unilateral``: a cable may go slack
  but cannot push). Its Lagrange multiplier is the actuation force f (the Lagrangian
  E + f c is the force mode's energy), so after a solve :attr:`~ScalarActuator.force` reports it;
- one **settings record** (:class:`ActuatorSetting`: applied, requested, committed) per mode's
  setting, as load stepping and :class:`softsim.state.Control` use them;
- the **mode switch**: switching to the constraint mode seeds the multiplier with the force
  applied so far (a solve then depends only on the present state: bit-reproducible resumes);
  switching to the force mode commits the force the constraint held, so load stepping ramps from
  there.

Adding an actuator: subclass :class:`ScalarActuator`, name the modes and settings, implement
:meth:`~ScalarActuator.attach_measure`, :attr:`~ScalarActuator.rest_measure`,
:meth:`~ScalarActuator.measure`, :meth:`~ScalarActuator.measure_gradient`,
:meth:`~ScalarActuator.measure_pattern` and :meth:`~ScalarActuator.measure_hessian` (see
``docs/recipes/actuator.md`` and its toy in ``tests/softsim/actuators/test_toy_actuator.py``).
"""
from dataclasses import dataclass

import numpy as np

from ..constraints.base import Component, Constraint, PotentialForce
from ..errors import ActuationError


@dataclass
class ActuatorSetting:
    """One setting of an actuator (a force in N or Pa, a stroke in m or m³) in its three states.

    Attributes
    ----------
    applied : float
        What the solver uses now (load stepping moves it between the other two).
    requested : float
        What was asked for since the last commit.
    committed : float
        The value at the last converged solve.
    """

    applied: float = 0.0
    requested: float = 0.0
    committed: float = 0.0

    def get(self, which: str) -> float:
        """The value ``which`` (``"applied"``, ``"requested"`` or ``"committed"``)."""
        return {"applied": self.applied, "requested": self.requested, "committed": self.committed}[which]

    def request(self, value: float):
        """Ask for ``value`` (applied at once; a load-stepped solve ramps to it from the committed one)."""
        self.requested = self.applied = value

    def commit(self):
        """Record the applied value as converged."""
        self.committed = self.requested = self.applied


def renamed(name: str, doc: str) -> property:
    """A read-only property that is the base's ``name`` under an actuator's own name (``Cable.tension``
    is ``force``), documented by ``doc``."""
    return property(lambda self: getattr(self, name), doc=doc)


class ActuatorForceTerm(PotentialForce):
    """The force mode's term of a :class:`ScalarActuator`: energy σ f (m(x) − m_e) (J), gradient
    σ f ∂m/∂x (N), Hessian σ f ∂²m/∂x² (N/m) in the measure's pattern."""

    def __init__(self, actuator):
        self.actuator = actuator
        self.name = actuator.name
        self._pattern = None

    def _weight(self):
        a = self.actuator
        return a.sign * a._force_setting.applied

    def energy(self, x):
        a = self.actuator
        return self._weight() * (a.measure(x) - a.energy_origin())

    def gradient(self, x):
        dofs, values = self.actuator.measure_gradient(x)
        return dofs, self._weight() * values

    def pattern(self):
        if self._pattern is None:
            self._pattern = self.actuator.measure_pattern()
        return self._pattern

    def hessian(self, x, project=False):
        return self.actuator.measure_hessian(x, self._weight(), project)


class ActuatorConstraint(Constraint):
    """The constraint mode's part of a :class:`ScalarActuator`: c(x) = σ (m(x) − m*) (units of the
    measure), Jacobian σ ∂m/∂x, ∂²c = σ ∂²m/∂x² in the measure's pattern; its multiplier is the
    actuation force (N for a length, Pa for a volume)."""

    def __init__(self, actuator):
        self.actuator = actuator
        self.name = actuator.name
        self.unilateral = actuator.unilateral
        self._pattern = None

    def value(self, x):
        a = self.actuator
        m, target = a.measure(x), a.target_measure()
        return m - target if a.sign > 0 else target - m

    def jacobian(self, x):
        dofs, values = self.actuator.measure_gradient(x)
        return dofs, values if self.actuator.sign > 0 else -values

    def pattern(self):
        if self._pattern is None:
            self._pattern = self.actuator.measure_pattern()
        return self._pattern

    def hessian(self, x):
        return self.actuator.measure_hessian(x, self.actuator.sign)

    def scale(self):
        return self.actuator.measure_scale()


class ScalarActuator(Component):
    """Base of the actuators that act through one scalar measure m(x) (see the module docstring).

    Subclasses set the class attributes and implement the measure; the base provides both modes,
    the settings, the mode switch, load stepping and the solver state.

    Attributes
    ----------
    sign : float
        σ = +1 if the actuation force decreases the measure (a cable's tension its length), −1 if
        it increases it (a cavity's pressure its volume).
    unilateral : bool
        Whether the constraint mode only holds the measure from one side (c ≤ 0, force ≥ 0).
    force_mode, constraint_mode : str
        The names of the two control modes (``mode`` is one of them).
    initial_mode : str
        The mode of a new actuator (its setting 0).
    force_name, stroke_name : str
        The keys of the two settings in :meth:`control_values` (e.g. ``"tension"``, ``"shortening"``).
    force_term, constraint_part : type
        The classes of the two parts (subclasses of :class:`ActuatorForceTerm` and
        :class:`ActuatorConstraint` that name them, e.g. for error messages and the contract test).
    """

    sign = 1.0
    unilateral = False
    force_mode = "force"
    constraint_mode = "displacement"
    initial_mode = "force"
    force_name = "force"
    stroke_name = "stroke"
    force_term = ActuatorForceTerm
    constraint_part = ActuatorConstraint

    def __init__(self, name: str):
        if self.sign not in (1.0, -1.0):
            raise ActuationError(f"{type(self).__name__}.sign must be +1.0 or -1.0, got {self.sign!r}")
        self.name = name
        self.mode = self.initial_mode
        self._force_setting = ActuatorSetting()
        self._stroke_setting = ActuatorSetting()

    # ------------------------------------------------------------------ the measure (subclasses)
    def attach_measure(self, body):
        """Build the measure's geometry on ``body`` (called once by :meth:`attach`, after
        ``self.body`` is set and before the parts are made); raise on bad geometry."""
        raise NotImplementedError(f"{type(self).__name__}.attach_measure")

    @property
    def rest_measure(self) -> float:
        """m₀: the measure at the body's rest positions."""
        raise NotImplementedError(f"{type(self).__name__}.rest_measure")

    def measure(self, x: np.ndarray) -> float:
        """m(x) at vertex positions ``x`` (n, 3) m."""
        raise NotImplementedError(f"{type(self).__name__}.measure")

    def measure_gradient(self, x: np.ndarray):
        """``(dofs, values)``: ∂m/∂x on the listed dofs (``dofs = 3 * vertex + axis``)."""
        raise NotImplementedError(f"{type(self).__name__}.measure_gradient")

    def measure_pattern(self):
        """A new :mod:`softsim.terms.pattern` object for ∂²m/∂x² (each part keeps its own), or None
        when the measure is linear in x."""
        raise NotImplementedError(f"{type(self).__name__}.measure_pattern")

    def measure_hessian(self, x: np.ndarray, scale: float, project: bool = False):
        """``scale`` × ∂²m/∂x² in the form of :meth:`measure_pattern`. ``project`` (asked only when
        the force term has ``needs_projection``): the nearest positive semi-definite values."""
        raise NotImplementedError(f"{type(self).__name__}.measure_hessian")

    def measure_scale(self) -> float:
        """A magnitude of the measure for the constraint's convergence test (default |m₀|, or 1
        when m₀ is 0)."""
        return abs(self.rest_measure) or 1.0

    def energy_origin(self) -> float:
        """m_e, where the force mode's energy σ f (m − m_e) is zero (default m₀)."""
        return self.rest_measure

    def check_force(self, value) -> float:
        """``value`` as a float if it is a valid force setting, else raise
        :class:`~softsim.errors.ActuationError` (default: finite, and ≥ 0 if ``unilateral``)."""
        value = float(value)
        if not np.isfinite(value) or (self.unilateral and value < 0):
            bound = " >= 0" if self.unilateral else ""
            raise ActuationError(f"{self.name}: {self.force_name} must be a finite number{bound}, got {value}")
        return value

    def check_stroke(self, value) -> float:
        """``value`` as a float if it is a valid stroke setting, else raise
        :class:`~softsim.errors.ActuationError` (default: finite)."""
        value = float(value)
        if not np.isfinite(value):
            raise ActuationError(f"{self.name}: {self.stroke_name} must be a finite number, got {value}")
        return value

    # ------------------------------------------------------------------ component
    def attach(self, body):
        super().attach(body)
        self.attach_measure(body)
        self._constraint = self.constraint_part(self)
        self._force = self.force_term(self)
        self._constraint.attach(body)
        self._force.attach(body)

    def parts(self):
        """The primitive component in effect: the constraint or the force term."""
        return [self._constraint] if self.mode == self.constraint_mode else [self._force]

    def solver_state(self):
        """The constraint's multiplier and active flag (kept in both control modes)."""
        return self._constraint.solver_state()

    def set_solver_state(self, state):
        self._constraint.set_solver_state(state)

    # ------------------------------------------------------------------ control
    @property
    def modes(self) -> tuple:
        """The two control modes, the initial one first."""
        other = self.force_mode if self.initial_mode == self.constraint_mode else self.constraint_mode
        return (self.initial_mode, other)

    def set_force(self, value: float):
        """Force mode: apply the actuation force ``value`` at the next solve."""
        value = self.check_force(value)
        if self.mode != self.force_mode:
            self._force_setting.committed = self.force
            self.mode = self.force_mode
        self._force_setting.request(value)

    def set_stroke(self, value: float):
        """Constraint mode: impose the stroke s = −σ (m − m₀) = ``value`` at the next solve."""
        value = self.check_stroke(value)
        if self.mode != self.constraint_mode:
            self._stroke_setting.committed = self.stroke
            self.mode = self.constraint_mode
            # the multiplier starts from the current force, not from an earlier hold, so a solve
            # depends only on the present state (bit-reproducible resumes)
            self._constraint.multiplier, self._constraint.active = self._force_setting.applied, True
        self._stroke_setting.request(value)

    def control_values(self, which="applied"):
        """``mode`` and the setting of that mode (``force_name`` or ``stroke_name``)."""
        if self.mode == self.constraint_mode:
            return {"mode": self.mode, self.stroke_name: self._stroke_setting.get(which)}
        return {"mode": self.mode, self.force_name: self._force_setting.get(which)}

    def set_control_values(self, values, which="requested"):
        mode = values["mode"]
        if mode not in self.modes:
            raise ActuationError(f"{self.name}: unknown control mode {mode!r} ({self.modes[0]} or {self.modes[1]})")
        if which == "requested":
            if mode == self.constraint_mode:
                self.set_stroke(values[self.stroke_name])
            else:
                self.set_force(values[self.force_name])
        elif mode != self.mode:
            raise ActuationError(f"{self.name}: load stepping cannot switch the control mode")
        elif mode == self.constraint_mode:
            self._stroke_setting.applied = float(values[self.stroke_name])
        else:
            self._force_setting.applied = float(values[self.force_name])

    def commit(self):
        self._stroke_setting.commit()
        self._force_setting.commit()

    # ------------------------------------------------------------------ state
    def target_measure(self) -> float:
        """m* = m₀ − σ s: the measure the constraint mode holds for the applied stroke s."""
        return self.rest_measure - self.sign * self._stroke_setting.applied

    @property
    def current_measure(self) -> float:
        """m at the body's current positions."""
        return self.measure(self.body.positions)

    @property
    def stroke(self) -> float:
        """The current stroke −σ (m − m₀) (units of the measure)."""
        return -self.sign * (self.current_measure - self.rest_measure)

    @property
    def force(self) -> float:
        """The current actuation force: the multiplier in the constraint mode (0 while a unilateral
        constraint is slack), the applied setting in the force mode."""
        if self.mode == self.constraint_mode:
            c = self._constraint
            return float(c.multiplier) if (c.active or not self.unilateral) else 0.0
        return self._force_setting.applied

    @property
    def target_stroke(self) -> float:
        """The stroke the constraint mode applies now (load stepping ramps it)."""
        return self._stroke_setting.applied
