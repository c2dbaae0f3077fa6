"""The inchworm on a floor: gravity, IPC contact with the floor z = 0 (and optionally self-contact
in the lattice), smoothed Coulomb friction — in two modes of the four-phase gait.

- ``"fixed-box"`` (the paper's legs): the front box holds the front foot during the pull, the
  rear foot drags on the floor with the low ("up") friction; at the switch the rear box fixes the
  rear foot *where it stands on the floor* (no kinematic set-down: the floor carries it), the
  front is released and the cables are released.
- ``"friction"`` (the real robot's legs): no fixed boxes at all. A foot whose legs are "down"
  has the high friction ``mu_down`` with the floor, a foot whose legs are "up" the low
  ``mu_up``: front down / rear up during the pull (the rear slides forward), then rear down /
  front up for the release (the front slides forward). The body stands on the floor under its
  weight in every phase.

Both are quasi-static (each phase solved to equilibrium; friction acts over each solve's
displacement from the committed state, :mod:`softsim.contact.friction`). The state (y1, y2, θ)
is read as in :class:`~softsim.apps.inchworm.robot.Inchworm`.
"""
import time
from dataclasses import dataclass

import numpy as np

from ...contact import Contact, Friction, Plane
from ...errors import InvertedElementError, SolverDivergedError
from ...units import MM
from .robot import Inchworm, InchwormParams

CONTACT_MODES = ("fixed-box", "friction")
FRONT, GRID, REAR = 0, 1, 2        # region labels of the inchworm mesh


@dataclass
class FloorParams:
    """Floor contact settings of :class:`FloorInchworm`.

    Parameters
    ----------
    contact_mode : {"fixed-box", "friction"}
    mu_down, mu_up : float
        Foot–floor friction with the legs down (gripping) and up (sliding).
    mu_grid : float
        Friction of the lattice's underside with the floor.
    activation_distance_mm : float, optional
        Barrier d̂ in mm (default: the contact's rule, 1e-3 × the bounding-box diagonal).
    self_contact : bool
        Keep the lattice's struts off each other as well.
    slip_displacement_mm : float, optional
        Friction's ε in mm. Default: 1e-3 × the largest cable shortening (0.03 mm), chosen
        from the step's expected displacement: a gripping foot whose tangential load F_t is
        below μλ creeps y = ε(1 − √(1 − F_t/μλ)) ≤ ε per phase, so at most 0.1 % of the
        largest stride (0.3 % of a 10 mm pull's). A smaller ε stiffens the static friction
        (2μλ/ε: 3e4 N/m for half the robot's weight at 0.03 mm, already 25× a boundary
        element's E ℓ̄) and costs Newton iterations.
    lagged_iterations : int
        Most solves per phase: the first lags λ and T at the phase's start, each further one at
        the previous solution (the slip always from the phase's start).
    lag_tolerance : float
        No further lagged iteration once the lagged friction bounds μλ would change by less
        than this (relative, :meth:`~softsim.contact.Friction.lag_change`).
    lagged_phases : tuple of str
        The phases that get lagged iterations (default the pull, where the gripping foot's
        load moves to its edge as it pitches).
    lag_newton_iterations : int
        Newton iterations a lagged iteration may take; one that does not converge in them is
        dropped (the phase keeps the previous lag's equilibrium, ``lag_failed`` in the step's
        phase record).
    """

    contact_mode: str = "friction"
    mu_down: float = 1.0
    mu_up: float = 0.05
    mu_grid: float = 0.05
    activation_distance_mm: float = None
    self_contact: bool = False
    slip_displacement_mm: float = None
    lagged_iterations: int = 3
    lag_tolerance: float = 0.05
    lagged_phases: tuple = ("pull",)
    lag_newton_iterations: int = 12

    def __post_init__(self):
        if self.contact_mode not in CONTACT_MODES:
            raise ValueError(f"contact_mode must be one of {CONTACT_MODES}, got {self.contact_mode!r}")
        for name in ("mu_down", "mu_up", "mu_grid"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")


class FloorInchworm(Inchworm):
    """The inchworm standing on the floor z = 0 with gravity (see the module docstring).

    Parameters
    ----------
    params : InchwormParams, optional
        Robot settings; gravity is switched on and the no-floor warm-start library off.
    floor : FloorParams, optional
    mesh : TetMesh, optional
    """

    def __init__(self, params: InchwormParams = None, floor: FloorParams = None, mesh=None, **overrides):
        overrides.setdefault("hessian", "auto")   # exact Newton; "shift" stalls the friction-mode pulls (1e-5)
        params = (params or InchwormParams()).replace(gravity=True, warm_start=False, **overrides)
        self.floor_params = f = floor or FloorParams()
        self._ready = False
        super().__init__(params, mesh=mesh)
        dhat = None if f.activation_distance_mm is None else f.activation_distance_mm * MM
        self.floor = Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), name="floor")
        self.contact = self.scene.add(Contact([self.floor], self_contact=f.self_contact, activation_distance=dhat))
        eps = (1e-3 * params.max_shortening_mm if f.slip_displacement_mm is None else f.slip_displacement_mm) * MM
        self.friction = self.scene.add(Friction(self.contact, mu=f.mu_grid, slip_displacement=eps,
                                                pairs={(FRONT, "floor"): f.mu_down, (REAR, "floor"): f.mu_up}))
        self._ready = True
        self.reset()

    def _solve(self, phase, info):
        """A phase: the quasi-static solve, then up to ``lagged_iterations − 1`` more with the
        normal forces and tangent bases lagged at the last solution (IPC's lagged iterations),
        until they change by less than ``lag_tolerance``. The slip of every solve of the phase
        (its load increments included) is measured from the phase's start."""
        if self.params.mode != "quasi-static":
            return super()._solve(phase, info)
        f = self.floor_params
        start = self.body.positions
        self.friction.hold_reference(start)
        try:
            result = super()._solve(phase, info)
            record = info["phases"][phase]
            record["lagged_iterations"] = 1
            for _ in range(f.lagged_iterations - 1 if phase in f.lagged_phases else 0):
                change = self.friction.lag_change(self.body.positions)
                record["lag_change"] = change
                if change <= f.lag_tolerance:
                    break
                t0 = time.perf_counter()
                solved = self.scene.snapshot()
                self.body.positions = self._slid_back(self.body.positions, start)
                newton = self.scene.static_solver.newton
                most, newton.max_iterations = newton.max_iterations, f.lag_newton_iterations
                try:     # one Newton solve: nothing to ramp (the settings are those just solved)
                    extra = newton.minimize(f"{phase} phase (lagged friction): ")
                    self.scene.commit()
                except (SolverDivergedError, InvertedElementError):   # keep the last lag's equilibrium
                    self.scene.restore(solved)
                    record["lag_failed"] = True
                    record["time"] += time.perf_counter() - t0
                    break
                finally:
                    newton.max_iterations = most
                record["iterations"] += extra.iterations
                record["time"] += time.perf_counter() - t0
                record["lagged_iterations"] += 1
            else:
                if f.lagged_iterations > 1 and phase in f.lagged_phases:
                    record["lag_change"] = self.friction.lag_change(self.body.positions)
        finally:
            self.friction.release_reference()
        if info["frames"] is not None:
            info["frames"][phase] = self.body.positions
        return result

    def _slid_back(self, x, start):
        """The start of a lagged iteration: x slid rigidly along the floor so that the contact
        with the largest friction bound μλ at x is back where the phase started, if it slid
        (slip ≥ ε). The last lag's small normal force let that contact slide (a foot's edge that
        takes the load as the foot pitches); with λ lagged at x it sticks, and the body's
        equilibrium is then close to x moved back by that slip (every other contact still
        slides the same way, gravity and the floor are invariant under the slide). From x
        itself Newton needs tens of iterations to undo the slide."""
        bound = self.friction._plane_weights(x)[0]
        if not np.any(bound > 0):
            return x
        vertex = self.contact.surface.vertices[int(np.argmax(bound))]
        slip = x[vertex, :2] - start[vertex, :2]
        if np.linalg.norm(slip) < self.friction.slip_displacement:
            return x
        moved = x.copy()
        moved[:, :2] -= slip
        return moved

    def _legs(self, front_down: bool):
        f = self.floor_params
        self.friction.set_mu(FRONT, "floor", f.mu_down if front_down else f.mu_up)
        self.friction.set_mu(REAR, "floor", f.mu_up if front_down else f.mu_down)

    def reset(self, y1: float = 0.0, y2: float = 0.0, theta: float = 0.0):
        """The rest shape at (y1, y2, θ), lifted 0.9 d̂ off the floor, then settled on it under its
        weight (front foot down)."""
        super().reset(y1, y2, theta)
        if not self._ready:
            return
        x = self.body.positions
        x[:, 2] += 0.9 * self.contact.activation_distance - x[:, 2].min()
        self.body.positions = x
        self._legs(front_down=True)
        if self.floor_params.contact_mode == "friction":
            self.front.disable()
        else:
            self.front.enable()       # held where it is now, clear of the floor
        self.scene.solve_static("settle on the floor: ")

    def _gait(self, l1, l2, info):
        friction_mode = self.floor_params.contact_mode == "friction"
        # 1. front down: legs (friction) or the front box
        self._legs(front_down=True)
        self.rear.disable()
        if friction_mode:
            self.front.disable()
            self._solve("fix_front", info)
        else:
            self.front.enable()
            info["phases"]["fix_front"] = {"iterations": 0, "time": 0.0}
            if info["frames"] is not None:
                info["frames"]["fix_front"] = self.body.positions
        # 2. pull
        self.cables[0].set_shortening(l1)
        self.cables[1].set_shortening(l2)
        self._solve("pull", info)
        info["tensions"] = [c.tension for c in self.cables]
        info["shortenings"] = [c.shortening for c in self.cables]
        info["lowest_point_mm"] = float(self.body.positions[:, 2].min() / MM)
        # 3. switch: rear down, front up (the rear box fixes the rear foot where it stands)
        self._legs(front_down=False)
        if not friction_mode:
            self.rear.enable()
            self.front.disable()
        self._solve("switch", info)
        # 4. release the cables
        for cable in self.cables:
            cable.release()
        self._solve("release", info)
        info["rest_shape_error"] = self._rest_shape_error()
        info["newton_iterations"] = sum(ph.get("iterations", 0) for ph in info["phases"].values())
        info["contact"] = dict(self.contact.stats)
