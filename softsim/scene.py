"""`Scene`: a body with its attached components and its solver — what a SOFA user calls a scene
graph, flattened.

    scene = Scene(SoftBody(mesh, Material(600e3, 0.45)), gravity=(0, 0, -9.81))
    scene.add(FixedBox(lo, hi))
    result = scene.solve_static()
    scene.save_vtu("out.vtu")

Several bodies share one solve: ``Scene([finger, block])`` (a :class:`~softsim.multibody.BodySet`
of concatenated vertices); ``scene.add(component, body=finger)`` attaches a component to one body
(a cable, a fixed box), ``scene.add(component)`` to the whole set (gravity, contact between the
bodies and with obstacles, friction). See ``docs/multibody.md``.
"""
import numpy as np

from .constraints.base import Component, Constraint, Dirichlet, PotentialForce
from .forces import Gravity
from .multibody.adapters import on_body
from .multibody.bodyset import BodySet
from .multibody.stacked import BodySetTerm
from .terms.damping import RayleighDampingTerm
from .terms.elastic import ElasticTerm
from .state import Control, component_name, scene_control, scene_state, set_scene_control, set_scene_state


class Scene:
    """A body, its components (fixed regions, forces, actuators) and its solvers.

    Parameters
    ----------
    body : SoftBody, BodySet or sequence of SoftBody
        The body; several bodies (a list, or a :class:`~softsim.multibody.BodySet` to name them)
        are solved together, their vertices concatenated in the order given; ``names=[...]``
        names them (default ``"body"``, ``"body-2"``, ...).
    gravity : (3,) array or None
        Gravity acceleration in m/s² (None: no gravity).
    solver_options : dict
        Keyword arguments of :class:`~softsim.solver.StaticSolver` (tolerance, linear_solver, ...).

    Examples
    --------
    A 20 mm × 10 mm × 10 mm silicone block (E = 100 kPa) clamped at x = 0 sags under its weight:

    >>> from softsim import FixedBox, Material, Scene, SoftBody, box_mesh
    >>> mesh = box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1))
    >>> scene = Scene(SoftBody(mesh, Material(1e5, 0.45)), gravity=(0, 0, -9.81))
    >>> clamp = scene.add(FixedBox((-1e-3, -1e-3, -1e-3), (1e-3, 0.011, 0.011)))
    >>> scene.solve_static().converged
    True
    >>> print(f"largest sag {-scene.displacements[:, 2].min() * 1e3:.3f} mm")
    largest sag 0.097 mm
    """

    _elastic_term = None
    _elastic_term_of = None

    def __init__(self, body, gravity=None, **solver_options):
        if isinstance(body, (list, tuple)):
            body = BodySet(body, names=solver_options.pop("names", None))
        elif "names" in solver_options:
            raise TypeError("names= names the bodies of a list of bodies (Scene([a, b], names=[...]))")
        self.body = body
        self._placed = {}        # id(component) -> index of the one body of a set it is attached to
        self._adapters = {}      # id(part) -> (part, its adapter into the set's dofs)
        self.components: list = []
        self.gravity = None
        self.solver_options = solver_options
        self._static = None
        self._keys = {}          # id(component) -> its key in states and controls (see key_of)
        self._given = set()      # every key given in this scene (never given again)
        #: Vertex velocities (n, 3) m/s set by an integrator (None: quasi-static), and the
        #: simulated time in s: with the positions and multipliers they make :meth:`state`.
        self.velocities = None
        self.time = 0.0
        if gravity is not None:
            self.gravity = self.add(Gravity(gravity))

    @property
    def bodies(self) -> list:
        """The scene's bodies (one, or those of its :class:`~softsim.multibody.BodySet`)."""
        return list(self.body.bodies) if isinstance(self.body, BodySet) else [self.body]

    def add(self, component: Component, body=None) -> Component:
        """Attach a component to the body and return it.

        ``body``: in a scene of several bodies, the one body (a SoftBody of the scene, or its
        name) the component belongs to (a cable, a fixed box, a moving region); None (default)
        attaches it to every body at once (gravity, contact, friction)."""
        if not isinstance(component, Component):
            raise TypeError(f"expected a softsim component, got {type(component).__name__}")
        if body is None or body is self.body:
            component.attach(self.body)
        else:
            if not isinstance(self.body, BodySet):
                raise ValueError("body= names one body of a scene of several bodies; this scene has one body")
            k = self.body.index_of(body)
            component.attach(self.body.bodies[k])
            self._placed[id(component)] = k
        self.components.append(component)
        name = key = component_name(component)
        k = 1
        while key in self._given:
            k += 1
            key = f"{name}-{k}"
        self._given.add(key)
        self._keys[id(component)] = key
        return component

    def remove(self, component: Component):
        """Detach a component; the keys of the others stay as they were (see :meth:`key_of`)."""
        self.components.remove(component)
        self._keys.pop(id(component), None)
        self._placed.pop(id(component), None)

    def key_of(self, component) -> str:
        """The key of ``component`` in this scene's states and controls: its ``name`` (or class
        name) when added, with ``"-2"``, ``"-3"``, ... where that was given already. Stable: removing
        a component renames no other, and a scene built alike gives the same keys."""
        try:
            return self._keys[id(component)]
        except KeyError:
            raise ValueError(f"{type(component).__name__} {component_name(component)!r} is not a component "
                             f"of this scene") from None

    # ------------------------------------------------------------------ the one walk
    def parts(self):
        """Every primitive component in effect now (:class:`PotentialForce`, :class:`Constraint`,
        :class:`Dirichlet`), compound components (a cable) expanded to the part of their current
        control mode, in the order they were added. This is the only walk over the scene's
        components; the solvers and integrators use it and the filters below."""
        if not self._placed:
            return [p for c in self.components for p in c.parts()]
        out = []
        for c in self.components:
            k = self._placed.get(id(c))
            out += c.parts() if k is None else [self._adapter(p, k) for p in c.parts()]
        return out

    def _adapter(self, part, k):
        """The one adapter of ``part`` (of body k) into the set's dofs (kept, so that the solver's
        pattern cache, keyed by identity, sees the same part every time)."""
        entry = self._adapters.get(id(part))
        if entry is None or entry[0] is not part:
            entry = self._adapters[id(part)] = (part, on_body(part, self.body, k))
        return entry[1]

    def energy_terms(self):
        """Every component that adds to the potential energy: gravity, point loads, cables under
        force control, ... (the :class:`PotentialForce` parts in effect)."""
        return [p for p in self.parts() if isinstance(p, PotentialForce)]

    @property
    def elastic_term(self):
        """The body's elasticity as a :class:`~softsim.terms.ElasticTerm` (one per scene; several
        bodies: a :class:`~softsim.multibody.BodySetTerm` of their elastic terms)."""
        if self._elastic_term is None or self._elastic_term_of is not self.body:
            if isinstance(self.body, BodySet):
                self._elastic_term = BodySetTerm([ElasticTerm(b) for b in self.body.bodies], self.body)
            else:
                self._elastic_term = ElasticTerm(self.body)
            self._elastic_term_of = self.body
        return self._elastic_term

    def stiffness_damping_term(self):
        """A fresh stiffness-proportional Rayleigh damping term of the scene's body (an
        integrator's: :class:`~softsim.terms.RayleighDampingTerm`; several bodies: one per body,
        as a :class:`~softsim.multibody.BodySetTerm`)."""
        if isinstance(self.body, BodySet):
            return BodySetTerm([RayleighDampingTerm(b) for b in self.body.bodies], self.body)
        return RayleighDampingTerm(self.body)

    def terms(self):
        """Every :class:`~softsim.terms.Term` of the potential the solvers minimise: the body's
        elasticity first, then :meth:`energy_terms` in the order they were added."""
        return [self.elastic_term] + self.energy_terms()

    def constraints(self):
        """The Lagrange-multiplier constraints in effect (displacement-controlled cables)."""
        return [p for p in self.parts() if isinstance(p, Constraint)]

    def fixed_regions(self):
        """The enabled Dirichlet parts (fixed regions)."""
        return [p for p in self.parts() if isinstance(p, Dirichlet) and p.enabled]

    def external_energy(self, x=None) -> float:
        """Σ of the energies of :meth:`energy_terms` at positions ``x`` (default: current), J."""
        x = self.body.positions if x is None else x
        return float(sum(t.energy(x) for t in self.energy_terms()))

    def potential_energy(self) -> float:
        """Elastic plus external potential energy at the current positions, J: the objective the
        static solver minimises (constraints add no energy at a feasible point)."""
        return self.body.elastic_energy() + self.external_energy()

    # ------------------------------------------------------------------ load stepping, state
    def set_load_fraction(self, fraction: float):
        """Apply ``fraction`` in [0, 1] of every change requested since the last commit:
        ``Control.lerp(committed, requested, fraction)`` applied (:mod:`softsim.state`)."""
        self.set_control(Control.lerp(self.control("committed"), self.control("requested"), fraction), "applied")

    def state(self):
        """Everything a solve or a time step changes, as a :class:`~softsim.state.SimState`:
        positions, velocities, every constraint's multiplier and active flag, time (an integrator's
        :meth:`~softsim.solver.ImplicitEuler.checkpoint` adds what its step strategy remembers)."""
        return scene_state(self)

    def set_state(self, state):
        """Put back a :class:`~softsim.state.SimState` (from :meth:`state` or a checkpoint)."""
        set_scene_state(self, state)

    def control(self, which: str = "applied"):
        """Every actuation as a :class:`~softsim.state.Control`: ``"applied"`` (what the solver
        uses now), ``"requested"`` (asked for since the last commit) or ``"committed"``."""
        return scene_control(self, which)

    def set_control(self, control, which: str = "requested"):
        """Request a :class:`~softsim.state.Control` for the next solve (``"applied"``: change
        only what the solver uses now, as load stepping does)."""
        set_scene_control(self, control, which)

    def commit(self):
        """Record every component's current settings as converged."""
        for c in self.components:
            c.commit()

    def snapshot(self):
        """Everything a solve changes (the solvers' name for :meth:`state`): a
        :class:`~softsim.state.SimState`. :meth:`restore` puts it back."""
        return self.state()

    def restore(self, snapshot):
        """Undo a solve attempt: restore a value returned by :meth:`snapshot` (:meth:`set_state`)."""
        self.set_state(snapshot)

    @property
    def static_solver(self):
        if self._static is None:
            from .solver.static import StaticSolver
            self._static = StaticSolver(self, **self.solver_options)
        return self._static

    def solve_static(self, where: str = "", options=None):
        """Static equilibrium at the current settings (warm-started from the current positions).

        ``options``: this solve's :class:`~softsim.solver.options.SolveOptions` (or a dict of its
        fields, e.g. ``{"max_iterations": 4, "hessian": "shift"}``); the solver's settings
        otherwise."""
        return self.static_solver.solve(where) if options is None else self.static_solver.solve(where, options)

    @property
    def positions(self) -> np.ndarray:
        return self.body.positions

    def show(self, height: int = 480, field: str = "displacement"):
        """The scene now in the 3-D viewer, for Jupyter: an object that displays inline (the body
        coloured by ``field``, its cables, cavity walls, obstacles and floor). See
        :func:`softsim.viewer.show`, which also plays back frames and run folders."""
        from .viewer import show
        return show(self, height=height, field=field)

    @property
    def displacements(self) -> np.ndarray:
        """Current minus rest positions, (n, 3) m."""
        return self.body.positions - self.body.rest_positions
