"""`BodySet`: several soft bodies presented to the solvers as one body.

The solvers see a body only through its state (positions, displacements, rest positions, vertex
and dof counts, a mesh, masses, materials, dtype). A :class:`BodySet` concatenates the bodies'
vertices in the order given: body k owns the vertices ``offsets[k] … offsets[k + 1] − 1`` (dofs
``3 v + axis`` as for one body), and every state setter splits the arrays into the bodies' own
setters, so each body's kernels see exactly the bits they would see alone. Its ``mesh`` is the
union of the bodies' meshes (corner tetrahedra only: the geometry contact and boxes need), with
region labels made distinct per body (``region_stride × k + label``, names ``"<body>:<region>"``).

Terms and components of one body act on its slice through the adapters of
:mod:`softsim.multibody.adapters`; scene-wide components (gravity, contact between every body and
the obstacles, friction) attach to the set itself.
"""
import numpy as np

from ..mesh.tetmesh import TetMesh

#: region labels of body k in the set's mesh are ``REGION_STRIDE * k + label``
REGION_STRIDE = 1000


class BodySet:
    """Several :class:`~softsim.body.SoftBody` (each its own mesh, material and element order) as
    one body of concatenated vertices.

    Parameters
    ----------
    bodies : sequence of SoftBody
        At least one; each body may appear once.
    names : sequence of str, optional
        A name per body (default ``"body"``, ``"body-2"``, …: the parts of the run-folder contract).

    Attributes
    ----------
    bodies : list of SoftBody
    names : list of str
    offsets : (k + 1,) int array
        First vertex of each body in the set, and the total.
    """

    def __init__(self, bodies, names=None):
        bodies = list(bodies)
        if not bodies:
            raise ValueError("a body set needs at least one body")
        from ..body import SoftBody
        for b in bodies:
            if not isinstance(b, SoftBody):
                raise TypeError(f"a body set holds softsim SoftBody objects, got {type(b).__name__}")
        if len({id(b) for b in bodies}) != len(bodies):
            raise ValueError("a body appears twice in the body set")
        names = [("body" if k == 0 else f"body-{k + 1}") for k in range(len(bodies))] if names is None else \
            [str(n) for n in names]
        if len(names) != len(bodies) or len(set(names)) != len(names):
            raise ValueError(f"need one distinct name per body, got {names}")
        dtypes = {b.dtype for b in bodies}
        if len(dtypes) != 1:
            raise ValueError(f"the bodies of a set must share a precision, got {sorted(map(str, dtypes))}")
        self.bodies, self.names = bodies, names
        self.dtype = dtypes.pop()
        counts = [b.n_vertices for b in bodies]
        self.offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.n_vertices = int(self.offsets[-1])
        self.n_dofs = 3 * self.n_vertices
        self.n_tets = sum(b.n_tets for b in bodies)
        self.masses = np.concatenate([b.masses for b in bodies])
        self.body_force_masses = np.concatenate([b.body_force_masses for b in bodies])
        self._rest = np.vstack([b.rest_positions for b in bodies])
        self._rest.setflags(write=False)
        self.mesh = self._union_mesh()
        self.materials = {REGION_STRIDE * k + int(r): m for k, b in enumerate(bodies) for r, m in b.materials.items()}
        self.elem_hess = None   # no element blocks of its own: each body's terms gather their own

    def _union_mesh(self) -> TetMesh:
        tets, regions, names = [], [], {}
        for k, (b, off) in enumerate(zip(self.bodies, self.offsets)):
            if b.mesh.regions.max() >= REGION_STRIDE or b.mesh.regions.min() < 0:
                raise ValueError(f"body {self.names[k]!r}: region labels must lie in [0, {REGION_STRIDE})")
            tets.append(b.mesh.corner_tets + off)
            regions.append(REGION_STRIDE * k + b.mesh.regions)
            for r in np.unique(b.mesh.regions):
                names[REGION_STRIDE * k + int(r)] = f"{self.names[k]}:{b.mesh.region_names.get(int(r), int(r))}"
        return TetMesh(self._rest, np.vstack(tets), np.concatenate(regions), names)

    # ------------------------------------------------------------------ which body
    def __len__(self):
        return len(self.bodies)

    def index_of(self, body) -> int:
        """The position of ``body`` (a SoftBody of the set, or its name) in the set."""
        for k, b in enumerate(self.bodies):
            if b is body or (isinstance(body, str) and self.names[k] == body):
                return k
        raise ValueError(f"{body!r} is not a body of this set (bodies: {self.names})")

    def vertex_slice(self, k) -> slice:
        """The set's vertices of body k."""
        return slice(int(self.offsets[k]), int(self.offsets[k + 1]))

    def vertex_body(self) -> np.ndarray:
        """The body index of every vertex of the set, (n,) int."""
        return np.repeat(np.arange(len(self.bodies)), np.diff(self.offsets))

    def body_of(self, k):
        return self.bodies[k]

    # ------------------------------------------------------------------ state (split into the bodies)
    @property
    def rest_positions(self) -> np.ndarray:
        return self._rest

    @property
    def positions(self) -> np.ndarray:
        """Current positions of every vertex, (n, 3) m (a copy)."""
        return np.vstack([b._positions for b in self.bodies])

    @positions.setter
    def positions(self, value):
        x = self._checked(value)
        for k, b in enumerate(self.bodies):
            b.positions = x[self.vertex_slice(k)]

    @property
    def displacements(self) -> np.ndarray:
        """Current displacements from the rest positions, (n, 3) m (a copy)."""
        return np.vstack([b._displacements for b in self.bodies])

    @displacements.setter
    def displacements(self, value):
        u = self._checked(value)
        for k, b in enumerate(self.bodies):
            b.displacements = u[self.vertex_slice(k)]

    def set_positions_and_displacements(self, positions, displacements):
        """Both arrays bit for bit (see :meth:`SoftBody.set_positions_and_displacements
        <softsim.body.SoftBody.set_positions_and_displacements>`), split into the bodies."""
        x, u = self._checked(positions), self._checked(displacements)
        for k, b in enumerate(self.bodies):
            s = self.vertex_slice(k)
            b.set_positions_and_displacements(x[s], u[s])

    def _checked(self, value):
        value = np.asarray(value, dtype=np.float64)
        if value.size != self.n_dofs:
            raise ValueError(f"expected {self.n_vertices} × 3 values for the body set, got shape {value.shape}")
        return value.reshape(self.n_vertices, 3)

    @property
    def _positions(self):
        return self.positions

    # ------------------------------------------------------------------ sums over the bodies
    def elastic_energy(self) -> float:
        """Σ of the bodies' elastic energies, J."""
        return float(sum(b.elastic_energy() for b in self.bodies))

    def elastic_gradient(self) -> np.ndarray:
        return np.vstack([b.elastic_gradient() for b in self.bodies])

    def check_elements(self, where=""):
        for name, b in zip(self.names, self.bodies):
            b.check_elements(f"{where}{name}: ")

    def __repr__(self):
        return f"BodySet({', '.join(f'{n}: {b.n_vertices} vertices' for n, b in zip(self.names, self.bodies))})"
