"""The cable-driven inchworm soft robot of the reference paper, and its gait.

Model (SI inside; millimetres only in :class:`InchwormBodyParams`):

- body: the procedural mesh of :mod:`softsim.apps.inchworm.body` with two materials, a stiffer
  diamond grid (E = 600 kPa) and softer end blocks (E = 150 kPa); ν = 0.45 and ρ = 1070 kg/m³
  (platinum-cure silicones such as Ecoflex 00-50 / Dragon Skin 10 span 0.1-0.6 MPa; the paper
  only says the ends are softer than the grid);
- two cables, left (+y) and right (−y), in the bottom plate from the rear block (anchor) to the
  front block (pull point, where the motors sit);
- two fixed boxes, front and rear, under the end blocks: the friction-switching legs.

One gait step ``step(l1, l2)`` runs the paper's four phases:

1. fix the front box (rear free);
2. shorten the left and right cables by l1 and l2 (quasi-static equilibrium);
3. move the fix to the rear: the rear box is fixed where it is now, the front released (with no
   external load the body stays in equilibrium, so nothing moves);
4. release the cables (equilibrium again): the body recovers its rest shape, up to a rigid motion.

There is no floor contact yet (a later issue). The bottom cables bend the body vertically as
well as shortening it, so after the pull the free rear foot is pitched and slightly deformed. In
phase 3 the rear legs set the rear foot down *flat* where it is: the rear box fixes its vertices
at the rest shape of the foot, placed with the yaw of the foot's best rigid fit and the planar
position of its centroid (the foot does not slide), on the floor (z as at rest). The release then
returns the body exactly to its rest shape, on the floor, so the motion stays planar over any
number of steps. The state (y1, y2, θ) — the planar mass centre and the heading of the
rear-to-front axis, θ in (−π, π] — is read at the start of each step as in the paper.
"""
import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from ...actuators import Cable
from ...body import SoftBody
from ...constraints import FixedBox
from ...errors import ActuationError, SolverDivergedError
from ...material import Material
from .body import (InchwormBodyParams, cable_path_mm, front_box_mm, make_inchworm_mesh,
                                  quadratic_inchworm_mesh, rear_box_mm)
from ...scene import Scene
from ...solver.checkpoint import memory_from_arrays, memory_to_arrays
from ...state import Control, SimState
from ...units import MM, wrap_radians
from . import warm_start
from .pose import rigid_fit, yaw_of, yaw_rotation

PHASES = ("fix_front", "pull", "switch", "release")
#: Largest cable shortening (mm) accepted with the corotational model (see ``material_model``).
COROTATIONAL_MAX_SHORTENING_MM = 15.0


@dataclass
class InchwormParams:
    """Settings of the simulated inchworm (SI units unless the name says otherwise).

    Parameters
    ----------
    body : InchwormBodyParams
        Geometry in mm (about 120 × 36 × 20 mm).
    target_tets : int
        Size of the tetrahedral mesh (default 3,000).
    grid_youngs_modulus, end_youngs_modulus : float
        Young's moduli of the diamond grid and of the end blocks, Pa.
    poisson_ratio, density : float
        Shared by both regions (ν, kg/m³).
    max_shortening_mm : float
        Largest cable shortening accepted (the paper's inputs are 0-30 mm).
    eyelet_radius_mm, anchor_radius_mm : float
        Each cable point is the average of the material in a ball of this radius
        (:class:`~softsim.embedding.EmbeddedPoints`: the same footprint on every mesh). 2.5 mm:
        the eyelets are 5 mm apart along the channel, so each ball covers its own 5 mm of channel
        wall, and it fits in the 7 mm bottom plate around the channel (z 2.0-7.0 mm, 5 mm from
        the side). The end points, which carry the whole tension, act on the larger radius (the
        motor mount and the anchor plate). Point eyelets crush single elements of fine meshes at
        large pulls and make the gait mesh-dependent.
    mode : {"quasi-static", "dynamic"}
        Quasi-static solves each phase to equilibrium; dynamic integrates each phase with
        implicit Euler for ``phase_duration`` seconds.
    tolerance : float
        Relative residual of every equilibrium solve.
    warm_start : bool
        Start the pull phase from shapes interpolated in a library of pulled shapes solved once
        at start-up, and the release phase from the rest shape placed on the rear foot.
    warm_start_grid : int
        Library size per cable (a ``warm_start_grid``² grid over [0, max_shortening]²).
    linear_solver : str
        See :func:`softsim.solver.make_linear_solver`.
    hessian : str
        Treatment of indefinite Hessians, see :class:`softsim.solver.Newton`.
    material_model : str
        Constitutive model of both regions (default ``"stable_neo_hookean"``, which reaches the
        full 0-30 mm input range). ``"corotational"`` is refused with ``max_shortening_mm`` above
        :data:`COROTATIONAL_MAX_SHORTENING_MM`: it has no volume barrier, so elements at the cable
        eyelets collapse (det F = 0.13 at 22.7 mm on the default 3,344-tet mesh, against 0.64 for
        the stable neo-Hookean model) and larger pulls would need inverted elements, which it
        cannot represent (the solves stall at 63-91 % of 25-30 mm pulls).
    gravity : bool
        Gravity along −z. Off by default: without floor contact it would make the free end hang.
    element_order : {1, 2}
        1: linear tets (default); 2: quadratic 10-node tets on the same mesh
        (:func:`~softsim.apps.inchworm.body.quadratic_inchworm_mesh`), free of the linear
        element's shear locking (``benchmarks/bench_convergence.py`` measures both).
    dt, phase_duration, rayleigh_mass, rayleigh_stiffness : float
        Dynamic mode only: time step and duration of each phase (s), Rayleigh damping.
    """

    body: InchwormBodyParams = field(default_factory=InchwormBodyParams)
    target_tets: int = 3000
    grid_youngs_modulus: float = 600e3
    end_youngs_modulus: float = 150e3
    poisson_ratio: float = 0.45
    density: float = 1070.0
    max_shortening_mm: float = 30.0
    eyelet_radius_mm: float = 2.5
    anchor_radius_mm: float = 7.0
    mode: str = "quasi-static"
    tolerance: float = 1e-6
    warm_start: bool = True
    warm_start_grid: int = 7
    linear_solver: str = "auto"
    hessian: str = "shift"
    material_model: str = "stable_neo_hookean"
    gravity: bool = False
    dt: float = 0.01
    phase_duration: float = 0.3
    rayleigh_mass: float = 1.0
    rayleigh_stiffness: float = 0.01
    element_order: int = 1

    def __post_init__(self):
        if self.element_order not in (1, 2):
            raise ValueError(f"element_order must be 1 (linear tets) or 2 (quadratic tets), got {self.element_order!r}")
        if self.mode not in ("quasi-static", "dynamic"):
            raise ValueError(f"mode must be 'quasi-static' or 'dynamic', got {self.mode!r}")
        if self.material_model == "corotational" and self.max_shortening_mm > COROTATIONAL_MAX_SHORTENING_MM:
            raise ValueError(
                f"the corotational model cannot reach the inchworm's input range 0-{self.max_shortening_mm:g} mm: "
                "without a volume barrier the elements at the cable eyelets collapse and pulls beyond about "
                "19-23 mm would need inverted elements, which it cannot represent; use "
                "material_model='stable_neo_hookean' (reaches 0-30 mm) or max_shortening_mm <= "
                f"{COROTATIONAL_MAX_SHORTENING_MM:g}")

    def replace(self, **overrides) -> "InchwormParams":
        return dataclasses.replace(self, **overrides)


@dataclass
class StepResult:
    """Outcome of one gait step: ``state`` after it (m, m, rad) and per-phase diagnostics."""

    state: np.ndarray
    info: dict


class Inchworm:
    """The simulated inchworm robot: a :class:`softsim.apps.robot.Robot` (``reset``, ``state``,
    ``step``, ``get_checkpoint``, ``set_checkpoint``; SI units).

    Parameters
    ----------
    params : InchwormParams, optional
    mesh : TetMesh, optional
        Use this mesh instead of the default one (its regions must be 0 front, 1 grid, 2 rear).
        By default the mesh comes from :func:`~softsim.apps.inchworm.body.make_inchworm_mesh`:
        the file shipped with softsim for the default body at the shipped sizes (3,000 tets and
        others, see :mod:`softsim.apps.inchworm.rebuild`), so the robot is the same on every machine;
        :attr:`mesh_info` says which mesh it runs on.
    """

    def __init__(self, params: InchwormParams = None, mesh=None, **overrides):
        self.params = p = (params or InchwormParams()).replace(**overrides) if overrides else (params or InchwormParams())
        self.mesh = mesh if mesh is not None else make_inchworm_mesh(p.body, target_tets=p.target_tets,
                                                                     order=p.element_order)
        if getattr(self.mesh, "order", 1) != p.element_order:
            if p.element_order == 1:
                raise ValueError("the mesh has quadratic (10-node) tets but element_order is 1; pass element_order=2")
            self.mesh = quadratic_inchworm_mesh(self.mesh)
        end = Material(p.end_youngs_modulus, p.poisson_ratio, p.density, model=p.material_model)
        grid = Material(p.grid_youngs_modulus, p.poisson_ratio, p.density, model=p.material_model)
        self.body = SoftBody(self.mesh, {0: end, 1: grid, 2: end})
        self.scene = Scene(self.body, gravity=(0.0, 0.0, -9.81) if p.gravity else None,
                           tolerance=p.tolerance, linear_solver=p.linear_solver, hessian=p.hessian)
        self.front = self.scene.add(self._foot_region("front"))
        self.rear = self.scene.add(self._foot_region("rear"))
        max_short = p.max_shortening_mm * MM
        self.cables = []
        for side in ("left", "right"):
            path = cable_path_mm(p.body, side)[::-1] * MM
            radius = np.full(len(path), p.eyelet_radius_mm * MM)
            radius[[0, -1]] = p.anchor_radius_mm * MM  # the motor mount and the anchor plate
            self.cables.append(self.scene.add(Cable(path, max_shortening=max_short, eyelet_radius=radius,
                                                    name=f"{side}_cable")))
        for c in self.cables:
            c.release()
        rest = self.mesh.vertices
        self._weights = self.body.masses / self.body.masses.sum()
        self._rest_centre = self._weights @ rest
        self._front_rest = self._weights[self.front.vertices] @ rest[self.front.vertices] / \
            self._weights[self.front.vertices].sum()
        self._rear_rest = self._weights[self.rear.vertices] @ rest[self.rear.vertices] / \
            self._weights[self.rear.vertices].sum()
        self._dynamics = None
        self._library = None
        #: Where the warm-start library came from: a file path, "built", or None (not yet needed).
        self.library_source = None
        self.reset()

    def _foot_region(self, foot):
        """The fixed region of a foot's legs ("front": enabled at the start, "rear": not): the
        bottom ``foot_box_height_mm`` of its end block (:func:`front_box_mm`)."""
        lo, hi = (front_box_mm if foot == "front" else rear_box_mm)(self.params.body)
        return FixedBox(lo * MM, hi * MM, enabled=foot == "front", name=f"{foot}_box")

    @property
    def mesh_info(self) -> dict:
        """Which mesh the robot runs on: ``source`` ("shipped" with softsim, "generated" by the
        installed mesher, "cache", or "user" for a mesh passed in), ``file`` (the shipped file),
        ``sha256`` (content hash, :func:`softsim.apps.inchworm.shipped.content_hash`), ``n_tets``,
        ``n_vertices``, ``target_tets`` and the mesher ``versions`` that made it. The full record
        is ``robot.mesh.provenance``."""
        from .shipped import mesh_hash
        prov = getattr(self.mesh, "provenance", None) or {}
        info = {"source": prov.get("source", "user"), "file": prov.get("file"), "sha256": mesh_hash(self.mesh),
                "n_tets": int(self.mesh.n_tets), "n_vertices": int(self.mesh.n_vertices),
                "target_tets": (prov.get("settings") or {}).get("target_tets"), "versions": prov.get("versions")}
        return info

    # ------------------------------------------------------------------ pose
    def reset(self, y1: float = 0.0, y2: float = 0.0, theta: float = 0.0):
        """Put the body, in its rest shape, at planar position (y1, y2) m and heading θ rad."""
        R = yaw_rotation(theta)
        rest = self.mesh.vertices
        c = self._rest_centre
        self.body.positions = (rest - [c[0], c[1], 0.0]) @ R.T + [y1, y2, 0.0]
        self.front.enable()
        self.rear.disable()
        for cable in self.cables:
            cable.release()
            cable.commit()

    def state(self) -> np.ndarray:
        """(y1, y2, θ): planar mass centre (m) and heading of the rear→front axis (rad)."""
        x = self.body.positions
        centre = self._weights @ x
        w_f, w_r = self._weights[self.front.vertices], self._weights[self.rear.vertices]
        axis = w_f @ x[self.front.vertices] / w_f.sum() - w_r @ x[self.rear.vertices] / w_r.sum()
        rest_axis = self._front_rest - self._rear_rest
        theta = np.arctan2(axis[1], axis[0]) - np.arctan2(rest_axis[1], rest_axis[0])
        return np.array([centre[0], centre[1], wrap_radians(theta)])

    def _flat_placement(self, foot):
        """Rigid placement of the body, flat on the floor, that puts ``foot`` in its rest shape
        where it is now: the yaw of the foot's best rigid fit and the planar position of its
        centroid (the legs set the foot down without sliding). Returns (R, t)."""
        x, rest = self.body.positions, self.mesh.vertices
        v = foot.vertices
        w = self._weights[v]
        R, _ = rigid_fit(rest[v], x[v], w)
        Rz = yaw_rotation(yaw_of(R))
        t = w @ x[v] / w.sum() - Rz @ (w @ rest[v] / w.sum())
        t[2] = 0.0
        return Rz, t

    # ------------------------------------------------------------------ gait
    def _pull_library(self):
        """Pulled shapes on a regular (l1, l2) grid, front fixed at the rest placement, solved once
        by continuation along the grid. A step's pull phase starts from the bilinear
        interpolation of the four surrounding shapes (moved rigidly to the current pose), which
        leaves Newton a few iterations. The warm start depends only on (l1, l2), so a run that
        resumes from a checkpoint repeats the uninterrupted one bit for bit. The library is
        looked up by its key (:meth:`_library_key`) in the package (the default robot's ships
        with softsim, next to its mesh), then in the disk cache (:meth:`_library_path`); only if
        both miss is it built (and cached), so later robots and every worker start at once."""
        if self._library is None:
            self._library = self._load_library()
        if self._library is None:
            self._library = self._build_library()
            self._store_library()
        return self._library

    def _build_library(self):
        """Solve the library's ``warm_start_grid``² pulled shapes; returns ``(grid m, shapes m)``."""
        saved = self._save()
        n = max(2, int(self.params.warm_start_grid))
        grid = np.linspace(0.0, self.params.max_shortening_mm * MM, n)
        shapes = np.zeros((n, n) + self.mesh.vertices.shape)
        self.reset()
        for i in range(n):
            row = range(n) if i % 2 == 0 else range(n - 1, -1, -1)  # serpentine continuation
            for j in row:
                self.cables[0].set_shortening(grid[i])
                self.cables[1].set_shortening(grid[j])
                self.scene.solve_static(f"warm-start library ({grid[i] / MM:.1f}, {grid[j] / MM:.1f}) mm: ")
                shapes[i, j] = self.body.positions
        self._load(saved)  # the scene's state and control as they were
        return grid, shapes

    def _library_key(self) -> str:
        """The warm-start library's key (:func:`softsim.apps.inchworm.warm_start.library_key`)."""
        return warm_start.library_key(self.mesh, self.params)

    def _library_path(self):
        """Cache file of the warm-start library (:func:`softsim.apps.inchworm.warm_start.cache_path`)."""
        return warm_start.cache_path(self._library_key())

    def _load_library(self):
        """The library from the package, else from the disk cache, else ``None``."""
        found = warm_start.load(self._library_key(), self.mesh.vertices.shape)
        if found is None:
            return None
        grid, shapes, path = found
        self.library_source = str(path)
        return grid, shapes

    def _store_library(self):
        self.library_source = "built"
        warm_start.store(self._library_key(), *self._library)

    def _pull_guess(self, l1, l2):
        """Bilinear interpolation of the library at (l1, l2), in the rest placement."""
        return warm_start.interpolate(*self._pull_library(), l1, l2)

    def step(self, l1: float, l2: float, record: bool = False) -> StepResult:
        """One gait step with cable shortenings l1 (left) and l2 (right), in metres.

        With ``record=True``, ``info["frames"]`` holds the positions at the end of each phase
        (dict phase -> (n, 3) array), for pictures and animations, and ``info["parts"]`` what
        the components draw there (dict phase -> list of :class:`~softsim.io.parts.OutputPiece`:
        the cables with that phase's tension, the floor), for the output files.

        Raises
        ------
        ActuationError
            If a shortening is outside [0, max] or the body cannot reach it (the solve fails);
            the robot is left as it was before the step.
        """
        for name, value in (("l1", l1), ("l2", l2)):
            if not np.isfinite(value) or value < 0 or value > self.cables[0].max_shortening:
                raise ActuationError(f"{name} = {value / MM:.4g} mm outside [0, {self.params.max_shortening_mm}] mm")
        before = self._save()
        info = {"phases": {}, "frames": {} if record else None}
        t_step = time.perf_counter()
        try:
            self._gait(float(l1), float(l2), info)
        except SolverDivergedError as exc:
            self._load(before)
            raise ActuationError(f"the body cannot reach cable shortenings l1 = {l1 / MM:.3f} mm, "
                                 f"l2 = {l2 / MM:.3f} mm: {exc}") from exc
        except BaseException:
            self._load(before)
            raise
        info["time"] = time.perf_counter() - t_step
        return StepResult(self.state(), info)

    def _solve(self, phase, info, options=None):
        """One phase's solve (``options``: a dict of :class:`~softsim.solver.options.SolveOptions`
        fields for a quasi-static solve)."""
        t0 = time.perf_counter()
        if self.params.mode == "dynamic":
            result = self._integrate(phase)
            if phase == "release":
                self._integrator().set_velocities(np.zeros((self.body.n_vertices, 3)))
        else:
            result = self.scene.solve_static(f"{phase} phase: ", options)
        info["phases"][phase] = {"iterations": result.iterations, "time": time.perf_counter() - t0,
                                 "load_steps": result.load_steps, "projected": result.projected_iterations}
        self._record(info, phase)
        return result

    def _record(self, info, phase):
        """With ``record=True``: the positions at the end of ``phase`` in ``info["frames"]``, and
        what the scene's components draw there (the cables with their tension at that phase:
        :mod:`softsim.io.parts`) in ``info["parts"]``."""
        if info["frames"] is not None:
            from ...io.parts import component_pieces
            x = info["frames"][phase] = self.body.positions
            info.setdefault("parts", {})[phase] = component_pieces(self.scene.components, x)

    def _gait(self, l1, l2, info):
        p = self.params
        # 1. fix the front (rear legs extended: free)
        self.front.enable()
        self.rear.disable()
        self._record(info, "fix_front")
        # 2. pull
        if p.warm_start and p.mode == "quasi-static" and (l1 > 0 or l2 > 0):
            # the body is in its rest shape at a rigid placement (R, t): move the guess there
            rest = self.mesh.vertices
            R, t = rigid_fit(rest, self.body.positions)
            self.body.positions = self._pull_guess(l1, l2) @ R.T + t
        self.cables[0].set_shortening(l1)
        self.cables[1].set_shortening(l2)
        # the interpolated guess is off equilibrium and its Hessian (almost always) indefinite
        self._solve("pull", info, {"regularize_first_iteration": p.warm_start and p.mode == "quasi-static"})
        info["tensions"] = [c.tension for c in self.cables]
        info["shortenings"] = [c.shortening for c in self.cables]
        info["lowest_point_mm"] = float(self.body.positions[:, 2].min() / MM)   # the floor (implied) is z = 0
        # 3. move the fix to the rear: the rear legs set the rear foot down flat where it is
        t0 = time.perf_counter()
        R, t = self._flat_placement(self.rear)
        self.rear.enable()
        self.rear.set_targets(self.mesh.vertices[self.rear.vertices] @ R.T + t)
        self.front.disable()
        if p.gravity or p.mode == "dynamic":
            self._solve("switch", info)
        else:  # no external load: the body is in equilibrium, the foot moves with the release
            info["phases"]["switch"] = {"iterations": 0, "time": time.perf_counter() - t0}
            self._record(info, "switch")
        # 4. release the cables: back to the rest shape, held by the rear foot
        for cable in self.cables:
            cable.release()
        if p.warm_start and p.mode == "quasi-static":
            self.body.positions = self.mesh.vertices @ R.T + t
        self._solve("release", info)
        info["rest_shape_error"] = self._rest_shape_error()
        info["newton_iterations"] = sum(ph.get("iterations", 0) for ph in info["phases"].values())

    def _rest_shape_error(self) -> float:
        """Largest distance (m) of a vertex from the best rigid image of the rest shape."""
        x, rest = self.body.positions, self.mesh.vertices
        R, t = rigid_fit(rest, x)
        return float(np.linalg.norm(x - (rest @ R.T + t), axis=1).max())

    def _integrator(self):
        if self._dynamics is None:
            from ...solver.implicit import ImplicitEuler
            p = self.params
            self._dynamics = ImplicitEuler(self.scene, dt=p.dt, rayleigh_mass=p.rayleigh_mass,
                                           rayleigh_stiffness=p.rayleigh_stiffness, newton_iterations=5,
                                           tolerance=p.tolerance, linear_solver=p.linear_solver,
                                           hessian=p.hessian)
        return self._dynamics

    def _integrate(self, phase):
        """Dynamic mode: integrate the phase for ``phase_duration`` s, then let the body come to
        rest (velocities zeroed) so that the state read at the next step is a resting one."""
        p = self.params
        dyn = self._integrator()
        total = None
        for _ in range(max(1, int(round(p.phase_duration / p.dt)))):
            r = dyn.step()
            if total is None:
                total = r
            else:
                total.iterations += r.iterations
                total.projected_iterations += r.projected_iterations
        return total

    # ------------------------------------------------------------------ checkpoints
    def _save(self):
        """The scene's :class:`~softsim.state.SimState` and :class:`~softsim.state.Control`, and
        what the integrator's step strategy remembers (dynamic mode; else {})."""
        memory = {} if self._dynamics is None else self._dynamics.memory()
        return self.scene.state(), self.scene.control(), memory

    def _load(self, saved):
        """Put back a value of :meth:`_save`: the control (requested and committed, as after a
        converged solve), then the state (positions, velocities, multipliers, time) and the
        integrator's memory."""
        state, control, memory = saved
        if state.velocities is not None:
            self._integrator()  # created first: a new integrator starts the scene at rest
        self.scene.set_control(control)
        self.scene.commit()
        self.scene.set_state(state)
        if self._dynamics is not None:
            self._dynamics.set_memory(memory)

    def get_checkpoint(self) -> dict:
        """Everything needed to continue bit-exactly, as plain arrays (an NPZ loads it without
        pickle): the scene's :class:`~softsim.state.SimState` (``state__*``: positions, velocities
        in dynamic mode, the cables' multipliers, time) and :class:`~softsim.state.Control`
        (``control__*``: cable modes and settings, the fixed boxes' switches and targets, gravity),
        and the gait's own bookkeeping (``gait__integrator_steps`` in dynamic mode). Between
        steps every setting is committed, so this is the robot's whole state; the warm-start
        library is a function of the parameters."""
        state, control, memory = self._save()
        ck = {**state.to_arrays("state__"), **memory_to_arrays(memory, "state__"), **control.to_arrays("control__")}
        if self._dynamics is not None:
            ck["gait__integrator_steps"] = np.array(self._dynamics.steps)
        return ck

    def set_checkpoint(self, checkpoint: dict):
        """Restore a checkpoint of :meth:`get_checkpoint`: afterwards ``scene.state()`` and
        ``scene.control()`` equal the saved values and ``get_checkpoint()`` the saved arrays.

        Raises
        ------
        ValueError
            If the checkpoint holds no simulation state (``state__positions``) or does not fit
            this robot's scene.
        """
        if "state__positions" not in checkpoint:
            raise ValueError(f"not an inchworm checkpoint: no simulation state (state__positions) among "
                             f"{sorted(checkpoint)}")
        self._load((SimState.from_arrays(checkpoint, "state__"), Control.from_arrays(checkpoint, "control__"),
                    memory_from_arrays(checkpoint, "state__")))
        if "gait__integrator_steps" in checkpoint:
            self._integrator().steps = int(checkpoint["gait__integrator_steps"])
