"""Pressurised cavity actuator (parity with SoftRobots' SurfacePressureConstraint).

A cavity in the body (a :class:`~softsim.actuators.cavity_surface.CavitySurface`: a sealed void's
wall, or an open chamber closed by a lid over its inlet) encloses the volume V(x). Two control
modes, as SoftRobots' ``valueType``:

- **pressure** (``set_pressure``, ``valueType="pressure"``): a pressure p in Pa does the work
  p (V(x) − V₀) on the body, i.e. adds the energy −p (V(x) − V₀) (the constant −p V₀ only makes
  the energy zero at rest; it changes no force). The force on the wall is p ∂V/∂x: p times each
  triangle's area vector, a third on each of its vertices, pointing into the solid. It is a load:
  it ramps with the load fraction from zero, and it does not depend on any time step.
- **volume** (``set_volume_growth``, ``valueType="volumeGrowth"``): the volume growth ΔV = V − V₀
  (m³) is imposed exactly as the constraint c(x) = V₀ + ΔV − V(x) = 0, whose Lagrange multiplier
  is the pressure that holds it (Pa; negative for suction). The constraint is bilateral: a cavity
  can be deflated as well as inflated.

After every solve ``volume``, ``volume_growth`` and ``pressure`` report the cavity's state (the
pressure is the multiplier under volume control). The Hessian p ∂²V/∂x² is assembled in the
cavity surface's sparse per-face form (each triangle couples its three vertices: O(faces)
entries and work), never as a dense block over all the cavity's dofs. The modes, settings and mode
switch are :class:`~softsim.actuators.base.ScalarActuator`'s (measure V, σ = −1, bilateral); this
module holds the cavity's surface, volume and names.
"""
import numpy as np

from ..errors import ActuationError, MeshError
from ..terms.pattern import Pattern
from .base import ActuatorConstraint, ActuatorForceTerm, ScalarActuator, renamed
from .cavity_surface import CavitySurface


class _CavityPattern(Pattern):
    """The upper-triangle entries of ∂²V/∂x² (the cavity surface's per-face form)."""

    def __init__(self, surface):
        super().__init__(surface.pattern_rows, surface.pattern_cols)


class CavityPressureTerm(ActuatorForceTerm):
    """The term of a pressure-controlled cavity: energy −p (V(x) − V₀) (J) for the pressure p (Pa),
    gradient −p ∂V/∂x (N), Hessian −p ∂²V/∂x² (N/m) in the surface's sparse per-face pattern.
    The Hessian is indefinite (a volume is neither convex nor concave in the wall's positions);
    projected, every face's 9×9 block is made positive semi-definite."""

    needs_projection = True


class _VolumeConstraint(ActuatorConstraint):
    """c(x) = V₀ + ΔV − V(x) = 0 (m³); its multiplier is the cavity's pressure (Pa)."""


class PressureCavity(ScalarActuator):
    """A cavity of the body actuated by pressure or volume (SoftRobots' SurfacePressureConstraint).

    Parameters
    ----------
    surface : str or CavitySurface
        The cavity's wall: the name of a labelled surface of the body's mesh (default
        ``"cavity_0"``, the first sealed cavity :func:`~softsim.mesh.tetrahedralize.tetrahedralize`
        finds), or a :class:`~softsim.actuators.cavity_surface.CavitySurface` built on the body's
        mesh (an open chamber, a user STL: see its constructors).
    name : str, optional
        Default: the surface's name.

    Examples
    --------
    A 30 mm cube with a 10 mm cubic void, clamped at x = 0, inflated by 2 kPa, then held at the
    same volume under volume control:

    >>> import numpy as np
    >>> from softsim import FixedBox, Material, PressureCavity, Scene, SoftBody, box_mesh
    >>> from softsim.actuators import CavitySurface
    >>> from softsim.mesh import TetMesh
    >>> cube = box_mesh(hi=(0.03, 0.03, 0.03), divisions=(3, 3, 3))
    >>> hollow = TetMesh.from_arrays(cube.vertices, cube.tets[np.any(np.abs(cube.vertices[cube.tets].mean(1) - 0.015) > 0.005, axis=1)])
    >>> scene = Scene(SoftBody(hollow, Material(1e5, 0.45)))
    >>> clamp = scene.add(FixedBox((-1e-3, -1e-3, -1e-3), (1e-3, 0.031, 0.031)))
    >>> cavity = scene.add(PressureCavity(CavitySurface.from_box(hollow, (0.0099,) * 3, (0.0201,) * 3)))
    >>> print(f"rest volume {cavity.rest_volume * 1e9:.1f} mm^3")
    rest volume 1000.0 mm^3
    >>> cavity.set_pressure(2e3)                                     # Pa
    >>> scene.solve_static().converged
    True
    >>> grown = cavity.volume_growth
    >>> cavity.set_volume_growth(grown)                              # m^3: the same state
    >>> scene.solve_static().converged
    True
    >>> print(f"growth {grown * 1e9:.2f} mm^3, pressure {cavity.pressure:.1f} Pa")
    growth 9.01 mm^3, pressure 2000.0 Pa
    """

    sign = -1.0                   # the pressure grows the volume
    unilateral = False            # a cavity can be deflated as well as inflated
    force_mode, constraint_mode, initial_mode = "pressure", "volume", "pressure"
    force_name, stroke_name = "pressure", "volume_growth"
    force_term, constraint_part = CavityPressureTerm, _VolumeConstraint

    def __init__(self, surface="cavity_0", name=None):
        if not isinstance(surface, (str, CavitySurface)):
            raise ActuationError(f"a PressureCavity needs a surface name or a CavitySurface, got {type(surface).__name__}")
        self._surface_spec = surface
        super().__init__(name or (surface if isinstance(surface, str) else surface.name))

    # ------------------------------------------------------------------ the measure: the volume
    def attach_measure(self, body):
        spec = self._surface_spec
        if isinstance(spec, str):
            surface = CavitySurface.from_mesh(body.mesh, spec)
        else:
            surface = spec
            if surface.n_mesh_vertices != body.mesh.n_vertices:
                raise MeshError(f"{self.name}: the cavity surface was built on a mesh of {surface.n_mesh_vertices} "
                                f"vertices, the body has {body.mesh.n_vertices}")
        if getattr(body, "order", 1) != 1:
            raise ActuationError(f"{self.name}: pressure cavities support linear (order 1) bodies only: the wall "
                                 "of a quadratic body is curved, the corner triangles of its 6-node faces miss "
                                 "part of the cavity's volume and would load the corner nodes, where a 6-node "
                                 "face's consistent pressure load sits on the mid-edge nodes")
        if not surface.rest_volume > 0:
            raise MeshError(f"{self.name}: the cavity's rest volume is {surface.rest_volume * 1e9:.4g} mm^3; the "
                            "surface must enclose the cavity with its triangles pointing into it (out of the solid)")
        self._surface = surface

    @property
    def rest_measure(self) -> float:
        """The rest volume V₀, m³."""
        return self._surface.rest_volume

    def measure(self, x):
        return self._surface.volume(x)

    def measure_gradient(self, x):
        return self._surface.gradient(x)

    def measure_pattern(self):
        return _CavityPattern(self._surface)

    def measure_hessian(self, x, scale, project=False):
        """``scale`` × ∂²V/∂x² in the surface's per-face form (``project``: each face's block PSD)."""
        return self._surface.hessian_values(x, scale, project)

    def measure_scale(self):
        """The cavity's size in m³: its rest volume, or for a flat one the volume of a sphere of the
        wall's area."""
        s = self._surface
        return max(abs(s.rest_volume), s.rest_area ** 1.5 / (6.0 * np.sqrt(np.pi)))

    def check_force(self, pressure):
        pressure = float(pressure)
        if not np.isfinite(pressure):
            raise ActuationError(f"{self.name}: pressure must be a finite number of Pa, got {pressure}")
        return pressure

    def check_stroke(self, volume_growth):
        volume_growth = float(volume_growth)
        if not np.isfinite(volume_growth) or volume_growth <= -self.rest_volume:
            raise ActuationError(f"{self.name}: volume growth {volume_growth * 1e9:.6g} mm^3 must be finite and "
                                 f"greater than minus the rest volume ({-self.rest_volume * 1e9:.6g} mm^3)")
        return volume_growth

    @property
    def surface(self) -> CavitySurface:
        return self._surface

    # ------------------------------------------------------------------ control
    def set_pressure(self, pressure: float):
        """Pressure control: apply ``pressure`` Pa (negative: suction) at the next solve."""
        self.set_force(pressure)

    def set_volume_growth(self, volume_growth: float):
        """Volume control: impose V − V₀ = ``volume_growth`` m³ at the next solve (> −V₀)."""
        self.set_stroke(volume_growth)

    def set_volume(self, volume: float):
        """Volume control by the enclosed volume V (m³) instead of its growth."""
        self.set_volume_growth(float(volume) - self.rest_volume)

    # ------------------------------------------------------------------ state
    @property
    def rest_volume(self) -> float:
        """Enclosed volume at rest, m³."""
        return self._surface.rest_volume

    volume = renamed("current_measure", "Current enclosed volume, m³.")
    volume_growth = renamed("stroke", "Current V − V₀, m³.")
    pressure = renamed("force", "Current pressure, Pa (the multiplier under volume control).")
    target_volume_growth = renamed("target_stroke", "The volume growth volume control applies now, m³ (load "
                                                    "stepping ramps it).")

    def state(self) -> dict:
        return {"volume": self.volume, "volume_growth": self.volume_growth, "pressure": self.pressure}

    def output_geometry(self, x) -> list:
        """The cavity's wall (its lids too, for an open chamber) at positions ``x`` in the output
        files: triangles with cell data ``pressure_Pa``, field data ``volume_m3`` and
        ``volume_growth_m3``."""
        from ..io.parts import OutputPiece

        s = self._surface
        volume = s.volume(x)
        return [OutputPiece("cavities", self.name, s.points(x), s.point_triangles, {"pressure_Pa": self.pressure},
                            {"volume_m3": volume, "volume_growth_m3": volume - s.rest_volume})]
