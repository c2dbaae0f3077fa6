"""VTU snapshot of a body's current state (meshio), in the layout of softsim's run folders.

Points are the *reference (rest)* vertex positions in metres, and the point data
``displacement_m`` (current − rest) deforms them: ParaView's *Warp By Vector* (vector
``displacement_m``, scale 1) draws the deformed body, points + ``displacement_m`` are the current
positions. Cells are the tetrahedra (``tetra``, or ``tetra10`` = VTK_QUADRATIC_TETRA for a
quadratic body, which ParaView draws with curved edges and faces; its "Tessellate" filter refines
them further). Point data: ``displacement_m`` (m) and, when given, ``velocity_m_per_s`` (m/s).
Cell data: ``region`` (int; its names in field data ``region_name:<name>`` = [label], as
:func:`softsim.mesh.save_mesh` writes them), ``von_mises_Pa`` (Pa, Cauchy stress; Kirchhoff
stress for inverted elements) and ``piola_norm_Pa`` (Pa, Frobenius norm of the first
Piola–Kirchhoff stress), from each element's F (a quadratic element's volume-averaged F,
:meth:`SoftBody.deformation_gradients`). Components add fields of their own (a contact's point
data ``contact_pressure_Pa``: :mod:`softsim.io.parts`). Field data tags the length unit as every
VTU softsim writes does (``length_unit:m``, ``softsim_metres_per_unit`` = 1), so the file overlays
a ``softsim mesh`` output in ParaView and :func:`softsim.load_mesh` reads it (the rest mesh).
"""
import os
from pathlib import Path

import meshio
import numpy as np
import taichi as ti

from ..material import MODELS

_STRESS_KERNELS: dict = {}


def _piola_kernel(model_name):
    if model_name not in _STRESS_KERNELS:
        model = MODELS[model_name]
        arr = ti.types.ndarray()

        @ti.kernel
        def piola(F: arr, mu: arr, lam: arr, P: arr):
            for e in range(F.shape[0]):
                P[e] = model.first_piola(F[e], mu[e], lam[e])

        _STRESS_KERNELS[model_name] = piola
    return _STRESS_KERNELS[model_name]


def element_stresses(body):
    """Per-element stress measures at the current positions.

    Returns
    -------
    von_mises : (m,) ndarray
        Von Mises equivalent of the Cauchy stress σ = P Fᵀ / det F in Pa (of the Kirchhoff stress
        P Fᵀ where det F ≤ 0, so inverted elements stay finite).
    piola_norm : (m,) ndarray
        ‖P‖_F in Pa.
    """
    F = body.deformation_gradients()
    m = len(F)
    fp = ti.f64 if body.dtype == np.float64 else ti.f32
    F_nd = ti.Matrix.ndarray(3, 3, fp, shape=m)
    P_nd = ti.Matrix.ndarray(3, 3, fp, shape=m)
    F_nd.from_numpy(F.astype(body.dtype))
    _piola_kernel(body.model_name)(F_nd, body.mu, body.lam, P_nd)
    P = P_nd.to_numpy().astype(np.float64)
    J = np.linalg.det(F)
    tau = P @ np.transpose(F, (0, 2, 1))
    sigma = tau / np.where(J > 0, J, 1.0)[:, None, None]
    s = 0.5 * (sigma + np.transpose(sigma, (0, 2, 1)))
    dev = s - np.trace(s, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)
    von_mises = np.sqrt(1.5 * np.einsum("eij,eij->e", dev, dev))
    return von_mises, np.linalg.norm(P, axis=(1, 2))


def body_mesh(body, velocities=None, stress=True, extra_point_data=None, components=()):
    """The body's frame as ``(meshio.Mesh, field_data)`` (see the module): rest points,
    ``displacement_m``, ``velocity_m_per_s`` (when ``velocities`` (n, 3) m/s are given), ``region``
    with its names, ``von_mises_Pa`` / ``piola_norm_Pa`` (``stress``), ``extra_point_data``
    (name -> (n, ...) array) and the fields ``components`` add (:meth:`output_body_fields`)."""
    from .parts import component_body_fields

    x = body.positions
    point_data = {"displacement_m": x - body.rest_positions}
    if velocities is not None:
        point_data["velocity_m_per_s"] = np.asarray(velocities, float).reshape(body.n_vertices, 3)
    for name, values in (extra_point_data or {}).items():
        values = np.asarray(values)
        if len(values) != body.n_vertices:
            raise ValueError(f"point data {name!r} has {len(values)} rows, expected {body.n_vertices}")
        point_data[name] = values
    cell_data = {"region": [body.mesh.regions.astype(np.int32)]}
    if stress:
        vm, pn = element_stresses(body)
        cell_data["von_mises_Pa"] = [vm]
        cell_data["piola_norm_Pa"] = [pn]
    for name, (kind, values) in component_body_fields(components, x).items():
        n = body.n_vertices if kind == "point" else body.n_tets
        if kind not in ("point", "cell") or len(values) != n:
            raise ValueError(f"body field {name!r}: expected {n} {kind} values, got {len(values)}")
        (point_data.__setitem__(name, values) if kind == "point" else cell_data.__setitem__(name, [values]))
    cell_type = "tetra" if body.mesh.tets.shape[1] == 4 else "tetra10"
    mesh = meshio.Mesh(body.rest_positions, [(cell_type, body.mesh.tets.astype(np.int64))], point_data=point_data,
                       cell_data=cell_data)
    names = getattr(body.mesh, "region_names", None) or {}
    labels = np.unique(body.mesh.regions)
    field_data = {f"region_name:{names.get(int(k), f'region_{int(k)}')}": np.array([int(k)], np.int32) for k in labels}
    return mesh, field_data


def write_mesh(mesh, path, field_data=None) -> Path:
    """Write a meshio mesh to ``path`` (.vtu) with ``field_data`` and the unit tag, atomically (a
    temporary file moved into place); refuses non-finite values, naming the array."""
    from ..mesh.io import add_vtu_field_data, unit_field_data

    path = Path(path)
    if path.suffix.lower() != ".vtu":
        raise ValueError(f"softsim writes .vtu files, got {path.name!r}")
    arrays = [("points", mesh.points)] + list(mesh.point_data.items()) + [(k, v[0]) for k, v in mesh.cell_data.items()]
    for name, values in arrays:
        if np.issubdtype(np.asarray(values).dtype, np.floating) and not np.all(np.isfinite(values)):
            raise ValueError(f"refusing to write non-finite values in {name!r} ({path.name})")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        meshio.write(tmp, mesh, file_format="vtu")
        add_vtu_field_data(tmp, {**unit_field_data("m"), **(field_data or {})})
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def write_vtu(body, path, velocities=None, stress=True, extra_point_data=None, components=()) -> Path:
    """Write the body's current state to ``path`` (.vtu): rest points and ``displacement_m``.

    Parameters
    ----------
    body : SoftBody
    path : str or Path
        Output file; parent folders are created.
    velocities : (n, 3) array, optional
        Vertex velocities in m/s, written as point data ``velocity_m_per_s``.
    stress : bool
        Add the cell data ``von_mises_Pa`` and ``piola_norm_Pa``.
    extra_point_data : dict, optional
        More point arrays (name -> (n, ...) array).
    components : sequence, optional
        Scene components whose body fields to add (a contact's ``contact_pressure_Pa``); their
        own geometry (cables, obstacles) goes to other files: :class:`~softsim.io.VTUSeries`.

    Returns
    -------
    Path
    """
    path = Path(path)
    if path.suffix.lower() != ".vtu":
        raise ValueError(f"write_vtu writes .vtu files, got {path.name!r}")
    mesh, field_data = body_mesh(body, velocities, stress, extra_point_data, components)
    return write_mesh(mesh, path, field_data)
