"""`Scene`: a body with its attached components and its solver — what a SOFA user calls a scene
graph, flattened.

    scene = Scene(SoftBody(mesh, Material(600e3, 0.45)), gravity=(0, 0, -9.81))
    scene.add(FixedBox(lo, hi))
    result = scene.solve_static()
    scene.save_vtu("out.vtu")
"""
import numpy as np

from .constraints.base import Component
from .forces import Gravity


class Scene:
    """A body, its components (fixed regions, forces, actuators) and its solvers.

    Parameters
    ----------
    body : SoftBody
    gravity : (3,) array or None
        Gravity acceleration in m/s² (None: no gravity).
    solver_options : dict
        Keyword arguments of :class:`~softsim.solver.StaticSolver` (tolerance, linear_solver, ...).
    """

    def __init__(self, body, gravity=None, **solver_options):
        self.body = body
        self.components: list = []
        self.gravity = None
        self.solver_options = solver_options
        self._static = None
        if gravity is not None:
            self.gravity = self.add(Gravity(gravity))

    def add(self, component: Component) -> Component:
        """Attach a component to the body and return it."""
        if not isinstance(component, Component):
            raise TypeError(f"expected a softsim component, got {type(component).__name__}")
        component.attach(self.body)
        self.components.append(component)
        return component

    def remove(self, component: Component):
        self.components.remove(component)

    @property
    def static_solver(self):
        if self._static is None:
            from .solver.static import StaticSolver
            self._static = StaticSolver(self, **self.solver_options)
        return self._static

    def solve_static(self, where: str = ""):
        """Static equilibrium at the current settings (warm-started from the current positions)."""
        return self.static_solver.solve(where)

    @property
    def positions(self) -> np.ndarray:
        return self.body.positions

    @property
    def displacements(self) -> np.ndarray:
        """Current minus rest positions, (n, 3) m."""
        return self.body.positions - self.body.rest_positions
