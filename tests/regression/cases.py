"""The scenes' key outputs that the regression tests pin down.

Each case is a function returning a flat dict of floats. ``references.json`` holds the values
the physics gave when they were last baselined, with the tolerances of each case. To re-baseline
on purpose after a physics change, run::

    python tests/regression/regenerate.py          # shows old vs new, then writes the file
    python tests/regression/regenerate.py --check  # only shows the differences
"""
import importlib.util
from pathlib import Path

import numpy as np

from softsim.units import MM

SCENES = Path(__file__).resolve().parents[2] / "scenes"

# Relative tolerance per case: the solvers stop at relative residuals of 1e-6 (inchworm) and
# 1e-8 (others), so values are reproducible far below these; physics changes are far above.
TOLERANCES = {"finger": 1e-6, "inchworm": 1e-5, "inchworm_floor": 1e-5, "cantilever": 1e-6}


def _scene(name):
    spec = importlib.util.spec_from_file_location(f"regression_{name}", SCENES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def finger() -> dict:
    """Tip position (mm) and cable tension (N) of the SoftRobots finger at three pulls."""
    scene_module = _scene("finger")
    scene, cable, tip = scene_module.build_scene()
    out = {}
    for row in scene_module.pull(scene, cable, tip, [5.0, 10.0, 15.0]):
        d = int(row[0])
        out.update({f"pull{d}_tip_x_mm": row[1], f"pull{d}_tip_y_mm": row[2], f"pull{d}_tip_z_mm": row[3],
                    f"pull{d}_tension_N": row[4]})
    return out


INCHWORM_INPUTS_MM = [(10.0, 10.0), (30.0, 30.0), (25.0, 5.0), (5.0, 25.0), (18.0, 27.0)]


def inchworm() -> dict:
    """(Δy1 mm, Δy2 mm, Δθ deg) of one gait step from rest for five inputs (default robot, on the
    mesh shipped in softsim/data/meshes: its tet count is pinned too, so a different mesh is named
    as the cause)."""
    from softsim.apps.inchworm import Inchworm
    robot = Inchworm()
    out = {"mesh_n_tets": float(robot.mesh.n_tets)}
    for l1, l2 in INCHWORM_INPUTS_MM:
        robot.reset()
        s0 = robot.state()
        s1 = robot.step(l1 * MM, l2 * MM).state
        key = f"l{l1:g}_{l2:g}"
        out.update({f"{key}_dy1_mm": (s1[0] - s0[0]) / MM, f"{key}_dy2_mm": (s1[1] - s0[1]) / MM,
                    f"{key}_dtheta_deg": float(np.degrees(s1[2] - s0[2]))})
    return out


def inchworm_floor() -> dict:
    """The same five inputs on the robot standing on the floor with fixed boxes (``"inchworm-floor"``:
    gravity, IPC floor contact, each box setting its sole down flat), one step each from the settled
    body, warm-started from the shipped floor library, and the cable tensions after the pull (N)."""
    from softsim.apps.inchworm.floor import FloorInchworm, FloorParams
    robot = FloorInchworm(floor=FloorParams(contact_mode="fixed-box", warm_start=True))
    out = {"mesh_n_tets": float(robot.mesh.n_tets)}
    for l1, l2 in INCHWORM_INPUTS_MM:
        robot.reset()
        s0 = robot.state()
        r = robot.step(l1 * MM, l2 * MM)
        s1 = r.state
        key = f"l{l1:g}_{l2:g}"
        out.update({f"{key}_dy1_mm": (s1[0] - s0[0]) / MM, f"{key}_dy2_mm": (s1[1] - s0[1]) / MM,
                    f"{key}_dtheta_deg": float(np.degrees(s1[2] - s0[2])),
                    f"{key}_tension_left_N": float(r.info["tensions"][0]),
                    f"{key}_tension_right_N": float(r.info["tensions"][1])})
    return out


def cantilever() -> dict:
    """Static tip deflection (mm) of the cantilever scene on a coarse 40×4×4-cell mesh."""
    scene_module = _scene("cantilever")
    scene = scene_module.build_scene(cells=(40, 4, 4), order=1, poisson_ratio=0.3)   # the reference's linear ν = 0.3 beam
    scene.solve_static()
    return {"tip_deflection_mm": scene_module.tip_deflection(scene) / MM}


CASES = {"finger": finger, "inchworm": inchworm, "inchworm_floor": inchworm_floor, "cantilever": cantilever}


def compare(reference: dict, values: dict, rtol: float):
    """Rows (key, reference, value, relative difference, ok) for every key of either dict."""
    rows = []
    for key in sorted(set(reference) | set(values)):
        ref, val = reference.get(key), values.get(key)
        if ref is None or val is None:
            rows.append((key, ref, val, float("inf"), False))
            continue
        rel = abs(val - ref) / max(abs(ref), 1e-9)
        # values near zero (a symmetric robot's drift) are compared absolutely, to rtol units
        rows.append((key, ref, val, rel, abs(val - ref) <= rtol * max(abs(ref), 1.0)))
    return rows
