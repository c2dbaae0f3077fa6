"""Collection with the real FEM inchworm (coarse mesh): an interrupted run resumes byte-identically.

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
    try:
        collect_trajectory(spec, out / "resumed", progress=False)
    except Interrupted:
        pass
    Inchworm.step = original
    with np.load(paths_for(spec, out / "resumed")["ckpt"], allow_pickle=False) as z:
        keys = sorted(z.files)
    result = collect_trajectory(spec, out / "resumed", progress=False)
    files = lambda d: {p.name: p.read_bytes() for p in sorted(d.iterdir())}
    print(json.dumps({"resumed_from": result.resumed_from, "checkpoint_keys": keys,
                      "identical": files(out / "straight") == files(out / "resumed"),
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
    # each step ends at the rest shape placed on the rear foot (positions set): the state records
    # no displacements, so the checkpoint files are those softsim wrote before it recorded them
    assert "robot__state__positions" in result["checkpoint_keys"]
    assert "robot__state__displacements" not in result["checkpoint_keys"]
