"""Collection with the real FEM inchworm (coarse mesh): an interrupted run resumes byte-identically,
also from a checkpoint written before states recorded the body's displacements.

Runs in a subprocess so that this process's Taichi state stays untouched. Skipped while
``softsim.apps.inchworm`` is not importable.
"""
import json
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent("""
    import json, sys
    from pathlib import Path
    from softsim.apps.experiment.threads import limit_threads
    limit_threads()
    from softsim.apps.inchworm import Inchworm
    import numpy as np
    from softsim.apps.experiment.collect import TrajectorySpec, collect_trajectory, paths_for

    out = Path(sys.argv[1])
    spec = TrajectorySpec("worm", "random", steps=10, seed=2, chunk_steps=3,
                          robot={"factory": "inchworm", "target_tets": 600, "mode": "quasi-static", "params": {}})
    collect_trajectory(spec, out / "straight", progress=False)

    class Interrupted(BaseException):
        pass

    original, calls = Inchworm.step, [0]
    def step(self, l1, l2):
        if calls[0] == 7:
            raise Interrupted()
        calls[0] += 1
        return original(self, l1, l2)
    Inchworm.step = step
    for folder in ("resumed", "old-checkpoint"):
        calls[0] = 0
        try:
            collect_trajectory(spec, out / folder, progress=False)
        except Interrupted:
            pass
    Inchworm.step = original
    # a checkpoint as softsim wrote it before states recorded the body's displacements
    ckpt = paths_for(spec, out / "old-checkpoint")["ckpt"]
    with np.load(ckpt, allow_pickle=False) as z:
        had_displacements = "robot__state__displacements" in z.files
        old = {k: z[k] for k in z.files if k != "robot__state__displacements"}
    with open(ckpt, "wb") as fh:
        np.savez(fh, **old)
    result = collect_trajectory(spec, out / "resumed", progress=False)
    from_old = collect_trajectory(spec, out / "old-checkpoint", progress=False)
    files = lambda d: {p.name: p.read_bytes() for p in sorted(d.iterdir())}
    print(json.dumps({"resumed_from": result.resumed_from, "old_resumed_from": from_old.resumed_from,
                      "had_displacements": had_displacements,
                      "identical": files(out / "straight") == files(out / "resumed"),
                      "old_identical": files(out / "straight") == files(out / "old-checkpoint"),
                      "names": sorted(files(out / "resumed"))}))
""")


def test_interrupted_inchworm_collection_resumes_to_identical_files(tmp_path):
    pytest.importorskip("softsim.apps.inchworm")
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["resumed_from"] == 6
    assert result["names"] == ["worm.csv", "worm.json"]
    assert result["identical"]
    # a checkpoint of positions only (written by an older softsim) still resumes to the same files:
    # the robot without floor re-places its body before each pull
    assert result["had_displacements"] and result["old_resumed_from"] == 6 and result["old_identical"]
