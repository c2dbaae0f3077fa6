"""Cold start-up of the default robot, ``Inchworm()``, with and without the files shipped in the package.

Usage: ``python meshes/cold_start.py [--repeat N]``

Each run is a fresh Python process with an empty ``SOFTSIM_CACHE_DIR`` (nothing cached: a new
user's first robot, or a fresh collection worker). "generated" turns the shipped files off (the
mesh is tetrahedralised by the installed TetGen, the 7×7 warm-start library is solved: softsim
before the files were shipped); "shipped" is the default. The variants alternate, so machine load
affects both alike. Printed per run: import, mesh + robot construction, warm-start library, the
first gait step (20/20 mm; it compiles the Taichi kernels the "shipped" start-up has not needed
yet), all in seconds.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
from softsim.apps.inchworm import Inchworm
from softsim.apps.inchworm import shipped
t1 = time.perf_counter()
if sys.argv[1] == "generated":
    shipped.find_shipped = lambda *a, **k: None
    shipped.shipped_library_path = lambda key: shipped.DATA_DIR / "absent" / f"{key}.npz"
robot = Inchworm()
t2 = time.perf_counter()
robot._pull_library()
t3 = time.perf_counter()
robot.step(0.02, 0.02)
t4 = time.perf_counter()
print(json.dumps({"variant": sys.argv[1], "import_s": t1 - t0, "robot_s": t2 - t1, "library_s": t3 - t2,
                  "first_step_s": t4 - t3, "startup_s": t3 - t1, "n_tets": robot.mesh.n_tets,
                  "mesh": robot.mesh_info["source"], "library": robot.library_source}))
"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=2, help="runs per variant (default 2)")
    args = ap.parse_args(argv)
    rows = []
    print(f"{'variant':<10} {'import':>7} {'Inchworm()':>11} {'library':>8} {'start-up':>9} {'1st step':>9}  mesh / library")
    for _ in range(args.repeat):
        for variant in ("generated", "shipped"):
            with tempfile.TemporaryDirectory() as cache:
                env = dict(os.environ, SOFTSIM_CACHE_DIR=cache)
                out = subprocess.run([sys.executable, "-c", CHILD, variant], env=env, capture_output=True, text=True,
                                     check=True).stdout
            r = json.loads(out.strip().splitlines()[-1])
            rows.append(r)
            lib = "shipped" if "data/meshes" in str(r["library"]) else r["library"]
            print(f"{variant:<10} {r['import_s']:>7.2f} {r['robot_s']:>11.2f} {r['library_s']:>8.2f} {r['startup_s']:>9.2f} "
                  f"{r['first_step_s']:>9.2f}  {r['mesh']} ({r['n_tets']} tets) / {lib}")
    return rows


if __name__ == "__main__":
    main()
