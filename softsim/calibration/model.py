"""Predicted marker positions of a setup over a set of actuations, and their Jacobian in the
fitted parameters: one static solve and one sensitivity solve per actuation."""
import time

import numpy as np

from ..embedding import EmbeddedPoints
from ..errors import ConfigError, InvertedElementError, SolverDivergedError
from ..sensitivity import equilibrium_kkt, keep_last_factorization
from .parameters import set_parameters


class MarkerModel:
    """The forward model of a calibration.

    Parameters
    ----------
    setup : CalibrationSetup
    parameters : list of MaterialParameter
    markers : list of str
        Marker ids (keys of ``setup.markers``), in the order of the predictions.
    settings : list of list of (actuator, method, value SI)
        Each actuation's settings (:meth:`Measurements.actuation_settings`).

    Each actuation's solve starts from its own last equilibrium (:attr:`states`), so a fit's
    later evaluations cost a few Newton iterations each.
    """

    def __init__(self, setup, parameters, markers, settings):
        self.setup, self.parameters = setup, list(parameters)
        self.scene = setup.scene
        for p in self.parameters:
            p.check(self.scene.body)
        unknown = [m for m in markers if m not in setup.markers]
        if unknown:
            raise ConfigError(f"unknown marker(s) {unknown}; the setup has {', '.join(setup.markers)}")
        for row in settings:
            for actuator, method, _ in row:
                if actuator not in setup.actuators:
                    raise ConfigError(f"unknown actuator {actuator!r}; the setup has {', '.join(setup.actuators)}")
                if not callable(getattr(setup.actuators[actuator], method, None)):
                    raise ConfigError(f"actuator {actuator!r} ({type(setup.actuators[actuator]).__name__}) has no "
                                      f"{method}()")
        self.markers = list(markers)
        self.points = EmbeddedPoints(self.scene.body.mesh, np.array([setup.markers[m] for m in markers]),
                                     what="marker")
        self.G = self.points.jacobian()
        self.rest = self.points.positions(self.scene.body.rest_positions)
        self.settings = settings
        self.states = [None] * len(settings)
        #: start each solve from the first-order prediction of its equilibrium at the new parameters
        self.predict = True
        #: sensitivities with the last Newton factorisation, refined to the exact Hessian
        #: (:func:`softsim.sensitivity.equilibrium_kkt`); False: a fresh factorisation each
        self.reuse = True
        keep_last_factorization(self.scene)
        #: counters: static solves, Newton iterations, sensitivity factorisations, seconds in each
        self.stats = dict(solves=0, newton_iterations=0, sensitivity_solves=0, solve_time=0.0, sensitivity_time=0.0)

    def values(self) -> np.ndarray:
        return np.array([p.value(self.scene.body) for p in self.parameters])

    def evaluate(self, values, jacobian=True, commit=True):
        """Predicted marker positions (a, k, 3) m at parameter ``values`` and, with ``jacobian``,
        their derivatives (a, k, 3, q) in m per unit of each parameter.

        ``commit``: keep the equilibria as the next evaluation's starting points (a rejected
        trial of the optimiser passes False)."""
        scene, body = self.scene, self.scene.body
        set_parameters(body, self.parameters, values)
        k, q = len(self.markers), len(self.parameters)
        pred = np.zeros((len(self.settings), k, 3))
        jac = np.zeros((len(self.settings), k, 3, q)) if jacobian else None
        theta = np.array([p.to_theta(v) for p, v in zip(self.parameters, values)])
        dvalue = np.array([p.dvalue_dtheta(v) for p, v in zip(self.parameters, values)])
        states = list(self.states)
        for i, row in enumerate(self.settings):
            result = self._solve(i, row, states[i], theta)
            x = body.positions
            pred[i] = self.points.positions(x)
            tangent = None
            if jacobian:
                t0 = time.perf_counter()
                sens = equilibrium_kkt(scene, reuse=self.reuse)
                b = np.column_stack([p.force_derivative(body) for p in self.parameters])
                dx, _ = sens.solve(b)
                jac[i] = (self.G @ dx).reshape(k, 3, q)
                tangent = dx * dvalue          # dx/dθ: the next evaluation's first-order predictor
                self.stats["sensitivity_time"] += time.perf_counter() - t0
                self.stats["sensitivity_solves"] += 1
            states[i] = {"state": scene.state(), "theta": theta, "tangent": tangent}
            self.stats["newton_iterations"] += result.iterations
        self.pending_states = states
        self.last_prediction = pred
        if commit:
            self.states = states
        return pred, jac

    def _actuate(self, row):
        for actuator, method, value in row:
            getattr(self.setup.actuators[actuator], method)(value)

    def _solve(self, i, row, start, theta):
        """Equilibrium of actuation ``i`` (settings ``row``) from ``start`` (None: the rest
        configuration; else its last equilibrium, moved by the tangent predictor x + dx/dθ Δθ
        where it has one, and from the equilibrium itself should that solve fail)."""
        scene = self.scene
        where = f"calibration, actuation {i + 1}: "
        t0 = time.perf_counter()
        try:
            if start is None:
                self.setup.reset()
                self._actuate(row)
                return scene.solve_static(where)
            scene.set_state(start["state"])
            self._actuate(row)
            if start["tangent"] is not None and self.predict:
                step = (start["tangent"] @ (theta - start["theta"])).reshape(-1, 3)
                scene.body.displacements = scene.body.displacements + step
                try:
                    return scene.solve_static(where)
                except (SolverDivergedError, InvertedElementError):
                    scene.set_state(start["state"])
                    self._actuate(row)
            return scene.solve_static(where)
        finally:
            self.stats["solve_time"] += time.perf_counter() - t0
            self.stats["solves"] += 1

    def accept(self):
        """Keep the equilibria of the last evaluation (made with ``commit=False``) as starting points."""
        self.states = self.pending_states
