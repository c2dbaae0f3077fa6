"""Tiny run folders for the viewer tests (a module of its own: ``from conftest import`` would
find another directory's conftest when the whole suite is collected), written with meshio (no simulation): a bar of tets
bending over time, plus (contract layout) a cable, a cavity wall, an obstacle and the floor."""
import meshio
import numpy as np

from softsim import box_mesh
from softsim.io.vtu import write_mesh

LENGTH = 0.1   # m


def bar_mesh():
    return box_mesh((0.0, -0.01, -0.01), (LENGTH, 0.01, 0.01), (6, 2, 2))


def bend(rest, k, n):
    """Displacement of frame k of n: the bar bends down, up to 20 mm at its tip."""
    d = np.zeros_like(rest)
    d[:, 2] = -0.02 * (k / max(n - 1, 1)) * (rest[:, 0] / LENGTH) ** 2
    return d


def write_run_folder(folder, frames=3, layout="contract", name="bar", offset=(0.0, 0.0, 0.0)):
    """A ``.pvd`` series of ``frames`` frames in ``folder``; ``layout`` "contract" (rest points +
    displacement_m, every part) or "legacy" (deformed points + displacement, the body only); the bar
    moved by ``offset`` (m)."""
    folder.mkdir(parents=True, exist_ok=True)
    mesh = bar_mesh()
    rest = mesh.vertices
    tets = mesh.tets.astype(np.int64)
    regions = (rest[tets].mean(axis=1)[:, 0] > LENGTH / 2).astype(np.int32)
    d_of = [bend(rest, k, frames) for k in range(frames)]
    rest = rest + np.asarray(offset, float)
    entries = []
    for k in range(frames):
        d = d_of[k]
        vm = np.full(len(tets), 1e3 * (k + 1)) + 1e4 * regions
        cell_data = {"region": [regions], "von_mises_Pa": [vm]}
        t = round(0.1 * k, 6)
        if layout == "contract":
            body = meshio.Mesh(rest, [("tetra", tets)], point_data={"displacement_m": d}, cell_data=cell_data)
        else:
            cell_data = {"region": [regions], "von_mises": [vm]}
            body = meshio.Mesh(rest + d, [("tetra", tets)], point_data={"displacement": d}, cell_data=cell_data)
        file = f"{name}_{k:06d}.vtu"
        if layout == "contract":   # names as softsim writes them: field data region_name:<name> = [label]
            write_mesh(body, folder / file, {"region_name:root": np.array([0], np.int32),
                                             "region_name:tip": np.array([1], np.int32)})
        else:
            meshio.write(folder / file, body, file_format="vtu")
        entries.append(f'<DataSet timestep="{t!r}" part="0" name="body" file="{file}"/>')
        if layout == "contract":
            x = rest + d
            top = np.flatnonzero(np.isclose(rest[:, 2] - offset[2], 0.01) & np.isclose(rest[:, 1] - offset[1], 0.0))
            top = top[np.argsort(rest[top, 0])]
            cable = meshio.Mesh(x[top], [("line", np.column_stack([np.arange(len(top) - 1), np.arange(1, len(top))]))],
                                cell_data={"tension_N": [np.full(len(top) - 1, 0.5 * k)]})
            write_mesh(cable, folder / f"{name}_cables_{k:06d}.vtu", {"cable_name:tendon": np.array([0], np.int32)})
            entries.append(f'<DataSet timestep="{t!r}" part="1" name="cables" file="{name}_cables_{k:06d}.vtu"/>')
            floor = meshio.Mesh(np.array([[-0.05, -0.1, -0.04], [0.15, -0.1, -0.04], [0.15, 0.1, -0.04],
                                          [-0.05, 0.1, -0.04]]), [("triangle", np.array([[0, 1, 2], [0, 2, 3]]))])
            meshio.write(folder / f"{name}_floor_{k:06d}.vtu", floor, file_format="vtu")
            entries.append(f'<DataSet timestep="{t!r}" part="2" name="floor" file="{name}_floor_{k:06d}.vtu"/>')
    kind = '<!-- softsim: kind="dynamic" -->\n' if layout == "contract" else ""
    (folder / f"{name}.pvd").write_text(
        '<?xml version="1.0"?>\n' + kind + '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
        "  <Collection>\n" + "".join(f"    {e}\n" for e in entries) + "  </Collection>\n</VTKFile>\n")
    return folder / f"{name}.pvd"
