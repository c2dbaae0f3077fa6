"""Calibration setups: a scene in the configuration the measurements were taken in, its
actuators and markers by name, and the region groups whose parameters can be fitted.

Two are shipped, each with the markers and actuations a bench experiment would use (the
``softsim calibrate`` command knows both by name):

``inchworm`` (:func:`softsim.apps.inchworm.calibration_setup.inchworm_setup`, an application)
    The inchworm held by its front legs (front box fixed, rear free, as in the pull phase),
    both cables pulled by known tensions (a load cell on each motor); 10 markers on the end
    blocks' corners and the grid's top. Groups ``grid`` (region 1) and ``ends`` (regions 0 and 2).
``finger`` (:func:`finger_setup`)
    The SoftRobots finger clamped at its base, its cable pulled by known tensions; 6 markers on
    the top and side faces. Group ``finger`` (region 0).

Pulling by tension, not by stroke: with strokes alone and no gravity, scaling every modulus by
the same factor leaves the equilibrium unchanged, so only ratios of moduli can be identified (the
fit reports such a direction as unidentifiable).
"""
import json
from dataclasses import dataclass, field

import numpy as np

from ..units import MM


@dataclass
class CalibrationSetup:
    """What :func:`softsim.calibration.fit.calibrate` needs of a robot.

    Attributes
    ----------
    name : str
    scene : Scene
    actuators : dict
        Actuator name (as in the CSV's ``ACTUATOR.QUANTITY_UNIT`` columns) -> component.
    markers : dict
        Marker id -> rest position (3,) m on the unloaded body.
    region_groups : dict
        Group name -> region labels; parameters are ``GROUP.E`` and ``GROUP.nu``.
    default_parameters : list of str
    actuation_columns : list of str
        The columns of :attr:`default_actuations`.
    default_actuations : (a, c) array
        A bench experiment's actuations, in the columns' units.
    reset : callable
        Puts the scene back in the measurement configuration at rest.
    info : dict
    """

    name: str
    scene: object
    actuators: dict
    markers: dict
    region_groups: dict
    default_parameters: list
    actuation_columns: list
    default_actuations: np.ndarray
    reset: object = None
    info: dict = field(default_factory=dict)


def surface_markers(mesh, targets_mm, prefix="m") -> dict:
    """Markers at the boundary vertices nearest to ``targets_mm`` (k, 3), as ``{id: rest m}``
    (``m1``, ``m2``, ...): glued on the surface, where a camera sees them."""
    boundary = mesh.boundary_vertices()
    X = mesh.vertices[boundary]
    out, used = {}, set()
    for i, t in enumerate(np.asarray(targets_mm, float) * MM):
        order = np.argsort(np.linalg.norm(X - t, axis=1))
        v = next(int(boundary[j]) for j in order if int(boundary[j]) not in used)
        used.add(v)
        out[f"{prefix}{i + 1}"] = mesh.vertices[v].copy()
    return out


#: the corners of the free rear block see its modulus best (where the anchor load goes), the
#: front block's far corners the clamped block's, the grid's top its own
FINGER_MARKER_TARGETS_MM = [(-100, 7.5, 15), (-85, 15, 7.5), (-70, 7.5, 15), (-55, 15, 7.5), (-40, 7.5, 15),
                            (-25, 15, 7.5)]
FINGER_TENSIONS_N = [(0.1,), (0.2,), (0.3,), (0.4,), (0.5,), (0.6,)]
FINGER_YOUNGS_MODULUS, FINGER_POISSON_RATIO = 600e3, 0.45


def finger_setup(youngs_modulus=FINGER_YOUNGS_MODULUS, poisson_ratio=FINGER_POISSON_RATIO) -> CalibrationSetup:
    """The SoftRobots finger (``scenes/finger.py``'s scene), cable pulled by tensions."""
    from ..actuators import Cable
    from ..assets import softrobots_asset
    from ..body import SoftBody
    from ..constraints import FixedBox
    from ..material import Material
    from ..mesh import load_mesh
    from ..scene import Scene
    mesh = load_mesh(softrobots_asset("finger.vtk"), units="mm")
    points = np.array(json.loads(softrobots_asset("finger_cable.json").read_text()), float) * MM
    scene = Scene(SoftBody(mesh, Material(youngs_modulus, poisson_ratio, 1070.0)), tolerance=1e-9)
    scene.add(FixedBox(np.array([-15.0, 0.0, 0.0]) * MM, np.array([5.0, 10.0, 15.0]) * MM, name="base"))
    cable = scene.add(Cable(points, pull_point=np.array([0.0, 12.5, 2.5]) * MM, name="cable"))

    def reset():
        scene.body.positions = mesh.vertices
        cable.release()
        cable.commit()

    reset()
    return CalibrationSetup("finger", scene, {"cable": cable}, surface_markers(mesh, FINGER_MARKER_TARGETS_MM),
                            {"finger": (0,)}, ["finger.E"], ["cable.tension_N"], np.array(FINGER_TENSIONS_N),
                            reset, {"tets": scene.body.n_tets, "vertices": scene.body.n_vertices})


