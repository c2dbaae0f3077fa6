"""VTU snapshot of a body's current state (meshio).

Points are the *current* vertex positions in metres, cells the tetrahedra (``tetra``, or
``tetra10`` = VTK_QUADRATIC_TETRA for a quadratic body, which ParaView draws with curved edges
and faces; its "Tessellate" filter refines them further). Point data:
``displacement`` (m, current − rest) and, when given, ``velocity`` (m/s). Cell data: ``region``
(int), ``von_mises`` (Pa, Cauchy stress; Kirchhoff stress for inverted elements) and
``piola_norm`` (Pa, Frobenius norm of the first Piola–Kirchhoff stress), from each element's F
(a quadratic element's volume-averaged F, :meth:`SoftBody.deformation_gradients`). Field data tags the
length unit as every VTU softsim writes does (``length_unit:m``, ``softsim_metres_per_unit`` = 1),
so the file overlays a ``softsim mesh`` output in ParaView and :func:`softsim.load_mesh` reads it.
"""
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


def write_vtu(body, path, velocities=None, stress=True, extra_point_data=None) -> Path:
    """Write the body's current state to ``path`` (.vtu).

    Parameters
    ----------
    body : SoftBody
    path : str or Path
        Output file; parent folders are created.
    velocities : (n, 3) array, optional
        Vertex velocities in m/s, written as point data ``velocity``.
    stress : bool
        Add the cell data ``von_mises`` and ``piola_norm`` (Pa).
    extra_point_data : dict, optional
        More point arrays (name -> (n, ...) array).

    Returns
    -------
    Path
    """
    path = Path(path)
    if path.suffix.lower() != ".vtu":
        raise ValueError(f"write_vtu writes .vtu files, got {path.name!r}")
    x = body.positions
    point_data = {"displacement": x - body.rest_positions}
    if velocities is not None:
        v = np.asarray(velocities, float).reshape(body.n_vertices, 3)
        point_data["velocity"] = v
    for name, values in (extra_point_data or {}).items():
        values = np.asarray(values)
        if len(values) != body.n_vertices:
            raise ValueError(f"point data {name!r} has {len(values)} rows, expected {body.n_vertices}")
        point_data[name] = values
    cell_data = {"region": [body.mesh.regions.astype(np.int32)]}
    if stress:
        vm, pn = element_stresses(body)
        cell_data["von_mises"] = [vm]
        cell_data["piola_norm"] = [pn]
    for name, arrays in list(point_data.items()) + [(k, v[0]) for k, v in cell_data.items()]:
        if np.issubdtype(np.asarray(arrays).dtype, np.floating) and not np.all(np.isfinite(arrays)):
            raise ValueError(f"refusing to write non-finite values in {name!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    cell_type = "tetra" if body.mesh.tets.shape[1] == 4 else "tetra10"
    mesh = meshio.Mesh(x, [(cell_type, body.mesh.tets.astype(np.int64))], point_data=point_data, cell_data=cell_data)
    meshio.write(path, mesh, file_format="vtu")
    from ..mesh.io import add_vtu_field_data, unit_field_data
    add_vtu_field_data(path, unit_field_data("m"))
    return path
