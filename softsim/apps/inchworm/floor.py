"""The inchworm on a floor: gravity, IPC contact with the floor z = 0 (and optionally self-contact
in the lattice), smoothed Coulomb friction — in two modes of the four-phase gait.

- ``"fixed-box"`` (the paper's legs): a box grips a foot's sole (the nodes of its bottom face,
  :func:`~softsim.apps.inchworm.body.sole_vertices`: the same patch of surface on every mesh).
  The front box sets the front sole down flat (:meth:`FloorInchworm._set_down`: in the shape it
  has standing settled on the floor, at the yaw and planar position it has now) and holds it
  during the pull, while the rear foot slides on the floor; at the switch the rear box sets the
  rear sole down flat in the same way (however the pull pitched it), the front is released and
  the cables are released. The foot that is not held slides without friction by default
  (``mu_up = mu_grid = 0``, the paper's free foot): every step then ends in the settled shape,
  up to a planar rigid motion, so the gait is a function of (l1, l2) alone. With friction on the
  sliding foot (``mu_up > 0``) the release stops short of it, compressed by the friction, and the
  next step remembers it (measured on the 2,076-tet robot, μ 0.05: 0.18 mm from the settled
  shape after an (18, 27) mm step; that step turns 18.09-18.40° depending on the step before it,
  (10, 10) turns 0.14° after it).
- ``"friction"`` (the real robot's legs): no fixed boxes at all. A foot whose legs are "down"
  has the high friction ``mu_down`` with the floor, a foot whose legs are "up" the low
  ``mu_up``: front down / rear up during the pull (the rear slides forward), then rear down /
  front up for the release (the front slides forward). The body stands on the floor under its
  weight in every phase.

Both are quasi-static (each phase solved to equilibrium; friction acts over the phase's
displacement, :mod:`softsim.contact.friction`, its slip measured from the phase's start in every
solve of the phase). The pull is re-solved with the normal forces lagged at its solution
(``lagged_iterations``): as the front foot pitches nose-down its load moves to its front edge,
which carried almost nothing at the flat start, so with the start's λ that edge slid 0.44 mm;
re-lagged, it stays within the friction's ε (0.3 µm measured on the 2,076-tet robot; on the
3,344-tet one the edge's middle vertex, half the foot's load, moves 8 µm while its two corners,
pulled back by the cables, slip 1.1 mm: partial slip). A re-lagged solve that does not converge
in ``lag_newton_iterations`` is dropped (``lag_failed``; measured at (18, 27) and (25, 5) mm). ``warm_start`` starts every phase
from a library of solved steps (see :class:`FloorParams`). The state (y1, y2, θ) is read as in
:class:`~softsim.apps.inchworm.robot.Inchworm`.
"""
import time
from dataclasses import dataclass

import numpy as np

from ...constraints import FixedRegion
from ...contact import Contact, Friction, Plane
from ...errors import InvertedElementError, SolverDivergedError
from ...units import MM
from . import warm_start
from .body import sole_vertices
from .pose import rigid_fit, yaw_of, yaw_rotation
from .robot import Inchworm, InchwormParams

CONTACT_MODES = ("fixed-box", "friction")
#: The phases whose solutions the floor warm-start library holds.
FLOOR_LIBRARY_PHASES = ("pull", "switch", "release")
#: The phases a warm-started step starts from the library, per contact mode (the others start
#: where the last phase ended). The friction legs' switch changes only μ: the pull's end is closer
#: than any interpolation.
GUESSED_PHASES = {"fixed-box": ("pull", "switch"), "friction": ("pull", "release")}
#: The fixed boxes' release starts from the settled body placed on the rear box instead (its
#: solution, when the sliding foot has no friction: 1 Newton iteration instead of 14 from the
#: switch's end, 2,076 tets, (18, 27) mm).
#: How the guesses are interpolated in the library, per contact mode. Cubic for the fixed boxes
#: (13.5 → 11.7 Newton iterations a step, 2,076 tets, ``bench_contact.py --quick --steps 6``);
#: bilinear for the friction legs, whose pulls took more iterations from the cubic guess
#: (14.8 → 21.2: they converge to the equilibrium of friction lagged at the guess).
INTERPOLATION = {"fixed-box": "cubic", "friction": "bilinear"}
FRONT, GRID, REAR = 0, 1, 2        # region labels of the inchworm mesh
#: The recipe of the floor library, part of its key: bump it when the gait's solves change what
#: a library built from scratch holds (an old cache or shipped file is then missed, not used).
FLOOR_LIBRARY_RECIPE = "floor-library-4"


@dataclass
class FloorParams:
    """Floor contact settings of :class:`FloorInchworm`.

    Parameters
    ----------
    contact_mode : {"fixed-box", "friction"}
    mu_down, mu_up : float
        Foot–floor friction with the legs down (gripping) and up (sliding). ``mu_up`` default:
        0.05 with the friction legs, 0 with the fixed boxes (see the module docstring: with
        friction on the sliding foot the fixed-box gait remembers the step before).
    mu_grid : float
        Friction of the lattice's underside with the floor (default as ``mu_up``).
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
    warm_start : bool
        Start the pull, switch (fixed boxes only: with the friction legs only μ changes) and
        release (friction legs only: the fixed boxes' release always starts from the settled body
        on the rear box, :data:`GUESSED_PHASES`) phases from the interpolation
        (:data:`INTERPOLATION`) of a library
        of those phases' solutions, from rest, on a ``warm_start_grid``² grid of (l1, l2) over
        [0, max_shortening]² (placed at the step's start by the yaw and planar position of the
        settled body). A step from rest on the floor is a function of (l1, l2) alone up to that
        rigid motion, so the guess is close and Newton takes a few iterations; the friction is
        lagged at the guess (near the phase's end: the gripping foot's normal forces are those of
        the pitched foot) and its slip still measured from the phase's start. The library is
        solved once (``warm_start_grid``² cold steps) and cached on disk
        (:mod:`softsim.apps.inchworm.warm_start`); the default robot's, for both contact modes,
        ships with softsim (:mod:`softsim.apps.inchworm.rebuild`), so it starts at once. A guess
        the contact rejects is dropped (cold start).
    warm_start_grid : int
    warm_start_hessian : str, optional
        The Hessian regularisation of a phase started from its guess (see
        :class:`softsim.solver.Newton`; its first iteration's Hessian is indefinite). Default:
        ``"shift"`` with the fixed boxes (cheaper than projecting every element: 2.4 → 0.9 s a
        step on the 2,076-tet robot), ``"exact"`` with the friction legs (the shift stalls their
        pulls: 94 Newton iterations; the projection of ``"auto"`` crept: where λ lagged at the
        guess leaves two contacts carrying friction, its exact Hessian is indefinite and the
        projected elasticity stiffens the body's rigid drift, 18 of a pull's 25 iterations moving
        it ~17 µm each; exact, 2,076 tets, 6 steps: 1595 → 795 ms a step, pull 13.3 → 10.2
        iterations, the same states to 0.3 µm but for one input, (20.3, 22.8) mm, that ends at
        another equilibrium 0.36 mm and 0.6° away).
    """

    contact_mode: str = "friction"
    mu_down: float = 1.0
    mu_up: float = None
    mu_grid: float = None
    activation_distance_mm: float = None
    self_contact: bool = False
    slip_displacement_mm: float = None
    lagged_iterations: int = 3
    lag_tolerance: float = 0.05
    lagged_phases: tuple = ("pull",)
    lag_newton_iterations: int = 12
    warm_start: bool = False
    warm_start_grid: int = 5
    warm_start_hessian: str = None

    def __post_init__(self):
        if self.contact_mode not in CONTACT_MODES:
            raise ValueError(f"contact_mode must be one of {CONTACT_MODES}, got {self.contact_mode!r}")
        if self.warm_start_hessian not in (None, "auto", "exact", "projected", "shift"):
            raise ValueError(f"warm_start_hessian must be None, 'auto', 'exact', 'projected' or 'shift', "
                             f"got {self.warm_start_hessian!r}")
        for name in ("mu_up", "mu_grid"):
            if getattr(self, name) is None:
                setattr(self, name, 0.05 if self.contact_mode == "friction" else 0.0)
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
        self._floor_library = None
        self._guesses = {}
        self.reset()
        self._settled = self.body.positions   # the library's start (rest, settled at the origin)
        #: Each sole as it stands on the floor, settled under the robot's weight (m): what a fixed
        #: box sets down (:meth:`_set_down`).
        self._soles = {box.name: self._settled[box.vertices] for box in (self.front, self.rear)}

    def _foot_region(self, foot):
        """A foot's legs grip its sole: the nodes of the bottom face of its end block
        (:func:`~softsim.apps.inchworm.body.sole_vertices`), a fixed patch of the surface on every
        mesh, quadratic mid-edge nodes included."""
        return FixedRegion(vertices=sole_vertices(self.mesh, self.params.body, foot),
                           enabled=foot == "front", name=f"{foot}_box")

    def _set_down(self, box):
        """Fix ``box``'s sole flat on the floor, in the shape it has standing settled on the floor
        (rest shape, pressed into the barrier's gap by the robot's weight), placed where the foot
        is now: the yaw of the sole's best rigid fit and the planar position of its centroid (the
        legs set the foot down without sliding). Whatever the foot's pitch or deformation now, the
        clamp is the same up to a planar rigid motion, so every step starts from the same shape.
        Returns that motion (Rz, t): the settled body placed by it, ``settled @ Rz.T + t``, holds
        the sole where the box does."""
        v, settled = box.vertices, self._soles[box.name]
        x, w = self.body.positions[v], self._weights[v]
        R, _ = rigid_fit(settled, x, w)
        Rz = yaw_rotation(yaw_of(R))
        t = w @ x / w.sum() - Rz @ (w @ settled / w.sum())
        t[2] = 0.0
        box.enable()
        box.set_targets(settled @ Rz.T + t)
        return Rz, t

    def _solve(self, phase, info, options=None):
        """A phase: the quasi-static solve, then up to ``lagged_iterations − 1`` more with the
        normal forces and tangent bases lagged at the last solution (IPC's lagged iterations),
        until they change by less than ``lag_tolerance`` (``options``: a dict of
        :class:`~softsim.solver.options.SolveOptions` fields for its solves). The slip of every solve of the phase
        (its load increments included) is measured from the phase's start."""
        if self.params.mode != "quasi-static":
            return super()._solve(phase, info, options)
        f = self.floor_params
        start = self.body.positions
        self.friction.hold_reference(start)
        try:
            result = self._solve_from_guess(phase, info, start, options)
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
                lagged = dict(options or {}, max_iterations=f.lag_newton_iterations, load_stepping=False)
                try:     # one Newton solve: nothing to ramp (the settings are those just solved)
                    extra = self.scene.solve_static(f"{phase} phase (lagged friction): ", lagged)
                except (SolverDivergedError, InvertedElementError):   # keep the last lag's equilibrium
                    self.scene.restore(solved)
                    record["lag_failed"] = True
                    record["time"] += time.perf_counter() - t0
                    break
                record["iterations"] += extra.iterations
                record["time"] += time.perf_counter() - t0
                record["lagged_iterations"] += 1
            else:
                if f.lagged_iterations > 1 and phase in f.lagged_phases:
                    record["lag_change"] = self.friction.lag_change(self.body.positions)
        finally:
            self.friction.release_reference()
        self._record(info, phase)
        return result

    def _solve_from_guess(self, phase, info, start, options=None):
        """The phase's solve, from its library guess when there is one (a guess that a term
        rejects, or that Newton cannot finish from, is dropped: the phase is solved from its
        start)."""
        guess = self._guesses.pop(phase, None)
        if guess is None:
            return super()._solve(phase, info, options)
        saved = self.scene.snapshot()
        self.body.positions = guess
        try:
            if not all(t.is_valid(guess) for t in self.scene.energy_terms()):
                raise InvertedElementError("the warm-start guess is not a valid state")
            wanted = self.floor_params.warm_start_hessian or \
                ("shift" if self.floor_params.contact_mode == "fixed-box" else "exact")
            # the guess is off equilibrium: its Hessian is (almost always) indefinite
            result = super()._solve(phase, info, dict(options or {}, hessian=wanted, regularize_first_iteration=True))
            info["phases"][phase]["warm_start"] = True
            return result
        except (SolverDivergedError, InvertedElementError):
            self.scene.restore(saved)
            self.body.positions = start
            result = super()._solve(phase, info)
            info["phases"][phase]["warm_start"] = "dropped"
            return result

    # ------------------------------------------------------------------ warm-start library
    def _library_key(self) -> str:
        """The floor library's key: ``"floor-"`` and the SHA-256 of the no-floor library's key
        (mesh, materials, solver settings, version, eyelets), :data:`FLOOR_LIBRARY_RECIPE` and the
        floor settings that decide its shapes (the ``floor-`` prefix tells the shipped floor
        libraries from the no-floor one, :mod:`softsim.apps.inchworm.rebuild`)."""
        import hashlib
        f = self.floor_params
        h = hashlib.sha256(warm_start.library_key(self.mesh, self.params).encode())
        h.update(repr((FLOOR_LIBRARY_RECIPE, f.contact_mode, f.mu_down, f.mu_up, f.mu_grid, f.activation_distance_mm,
                       f.self_contact, self.friction.slip_displacement, f.lagged_iterations, f.lag_tolerance,
                       tuple(f.lagged_phases), f.lag_newton_iterations, f.warm_start_grid)).encode())
        return "floor-" + h.hexdigest()

    def _floor_shapes(self):
        """``(grid m, shapes (n, n, 3, vertices, 3) m)``: the pull, switch and release solutions of
        a step from rest at the origin for every grid point, from the package or the disk cache
        (:func:`softsim.apps.inchworm.warm_start.load`), else solved and cached. They are held as
        float32 displacements from the settled rest shape (:func:`warm_start.quantize`), the form
        the files store, so a built, a cached and a shipped library give the same guesses."""
        if self._floor_library is None:
            shape = (len(FLOOR_LIBRARY_PHASES),) + self.mesh.vertices.shape
            found = warm_start.load(self._library_key(), shape)
            if found is not None:
                grid, stored, source = found
                self.library_source = str(source)
            else:
                grid, shapes = self._build_floor_library()
                stored = warm_start.quantize(shapes, self._settled)
                self.library_source = "built"
                warm_start.store(self._library_key(), grid, stored)
            self._floor_stored = grid, stored
            self._floor_library = grid, warm_start.dequantize(stored, self._settled)
        return self._floor_library

    def floor_library(self):
        """The floor warm-start library as it is stored: ``(grid m, float32 displacements
        (n, n, 3, vertices, 3) m from the settled rest shape)`` (loaded or built; what
        :mod:`softsim.apps.inchworm.rebuild` ships)."""
        self._floor_shapes()
        return self._floor_stored

    def _build_floor_library(self):
        saved = self._save()
        n = max(2, int(self.floor_params.warm_start_grid))
        grid = np.linspace(0.0, self.params.max_shortening_mm * MM, n)
        shapes = np.zeros((n, n, len(FLOOR_LIBRARY_PHASES)) + self.mesh.vertices.shape)
        for i in range(n):
            for j in range(n):
                self.body.positions = self._settled
                self.reset()
                info = {"phases": {}, "frames": {}}
                self._gait(float(grid[i]), float(grid[j]), info, guesses=False)
                for k, phase in enumerate(FLOOR_LIBRARY_PHASES):
                    shapes[i, j, k] = info["frames"][phase]
        self._load(saved)
        return grid, shapes

    def _prepare_guesses(self, l1, l2):
        """The library's phase solutions at (l1, l2) (interpolated as :data:`INTERPOLATION` says:
        from the bilinear guess the fixed-box phases took 3–5 Newton iterations, from the cubic
        one 2–4, on the 2,076-tet robot), moved to the body's placement now: the yaw and planar
        position of the front foot's best rigid fit (the foot that stands in the pull; from the
        whole body's, a walking fixed-box step on 3,344 tets took 340 instead of 278 ms, median
        of 4, the same states to 1e-4 mm; from rest both are the identity)."""
        grid, shapes = self._floor_shapes()
        rest = self._settled
        x = self.body.positions
        v = self.front.vertices            # placed by the front foot: it stands (or is held) in the pull
        rest, x, w = rest[v], x[v], self._weights[v] / self._weights[v].sum()
        R, _ = rigid_fit(rest, x, w)
        Rz = yaw_rotation(yaw_of(R))
        t = w @ x - Rz @ (w @ rest)
        t[2] = 0.0
        mode = self.floor_params.contact_mode
        interpolate = warm_start.interpolate_cubic if INTERPOLATION[mode] == "cubic" else warm_start.interpolate
        self._guesses = {}
        for k, phase in enumerate(FLOOR_LIBRARY_PHASES):
            if phase in GUESSED_PHASES[mode]:
                self._guesses[phase] = interpolate(grid, shapes[:, :, k], l1, l2) @ Rz.T + t

    def _slid_back(self, x, start):
        """The start of a lagged iteration: x slid rigidly along the floor so that the contact
        with the largest friction bound μλ at x is back where the phase started, if it slid
        (slip ≥ ε). The last lag's small normal force let that contact slide (a foot's edge that
        takes the load as the foot pitches); with λ lagged at x it sticks, and the body's
        equilibrium is then close to x moved back by that slip (every other contact still
        slides the same way, gravity and the floor are invariant under the slide). From x
        itself Newton needs tens of iterations to undo the slide. Not while a box holds a foot:
        the body is then not free to slide (the held foot stays, the rest is distorted: on the
        walking 3,344-tet robot such a start took the re-lagged pull from a residual of 1e-8 to
        1, and it failed in 12 iterations), and the largest bound is the dragged foot's,
        which is meant to slide."""
        if self.front.enabled or self.rear.enabled:
            return x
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

    def _legs(self, front_down: bool, grip: bool = None):
        """The feet's friction: the foot whose legs are down ``mu_down``, the other ``mu_up``.
        With the fixed boxes (``grip`` False by default) the foot that is down is held by its box
        and gets ``mu_up`` as well: ``mu_down`` would act only on the nodes of its region's tets
        outside the sole, a set that changes with the mesh."""
        f = self.floor_params
        down = f.mu_down if (self.floor_params.contact_mode == "friction" if grip is None else grip) else f.mu_up
        self.friction.set_mu(FRONT, "floor", down if front_down else f.mu_up)
        self.friction.set_mu(REAR, "floor", f.mu_up if front_down else down)

    def reset(self, y1: float = 0.0, y2: float = 0.0, theta: float = 0.0):
        """The rest shape at (y1, y2, θ), lifted 0.9 d̂ off the floor, then settled on it under its
        weight, free (front legs down). With the fixed boxes the rear box then holds the rear sole
        where it stands (it carries nothing: the floor carries the weight) and the body settles
        again with the front legs up, as at the end of every step."""
        super().reset(y1, y2, theta)
        if not self._ready:
            return
        x = self.body.positions
        x[:, 2] += 0.9 * self.contact.activation_distance - x[:, 2].min()
        self.body.positions = x
        self._legs(front_down=True, grip=True)     # the front legs' friction holds the free body
        self.front.disable()
        self.rear.disable()
        self.scene.solve_static("settle on the floor: ")
        if self.floor_params.contact_mode == "fixed-box":
            self.rear.enable()
            self._legs(front_down=False)
            self.scene.solve_static("settle on the floor, rear box: ")

    def _gait(self, l1, l2, info, guesses=True):
        friction_mode = self.floor_params.contact_mode == "friction"
        self._guesses = {}
        if guesses and self.floor_params.warm_start and self.params.mode == "quasi-static":
            self._prepare_guesses(l1, l2)
        # 1. front down: legs (friction) or the front box
        self._legs(front_down=True)
        self.rear.disable()
        if friction_mode:
            self.front.disable()
            self._solve("fix_front", info)
        else:
            self._set_down(self.front)
            info["phases"]["fix_front"] = {"iterations": 0, "time": 0.0}
            self._record(info, "fix_front")
        # 2. pull
        self.cables[0].set_shortening(l1)
        self.cables[1].set_shortening(l2)
        self._solve("pull", info)
        info["tensions"] = [c.tension for c in self.cables]
        info["shortenings"] = [c.shortening for c in self.cables]
        info["lowest_point_mm"] = float(self.body.positions[:, 2].min() / MM)
        # 3. switch: rear down, front up (the rear box sets the rear sole down flat where it stands)
        self._legs(front_down=False)
        if not friction_mode:
            placement = self._set_down(self.rear)
            self.front.disable()
        self._solve("switch", info)
        # 4. release the cables
        for cable in self.cables:
            cable.release()
        if not friction_mode and self.params.mode == "quasi-static":
            Rz, t = placement
            self._guesses["release"] = self._settled @ Rz.T + t
        self._solve("release", info)
        info["rest_shape_error"] = self._rest_shape_error()
        info["newton_iterations"] = sum(ph.get("iterations", 0) for ph in info["phases"].values())
        info["contact"] = dict(self.contact.stats)
        self._guesses = {}
