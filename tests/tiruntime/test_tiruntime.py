"""One owner of the process's Taichi runtime, shared by softsim and learning.

Taichi can be initialised once per process, so every test runs its scenario in a fresh Python
subprocess and prints what it observed.
"""
import json
import subprocess
import sys
import textwrap

import pytest

# A tiny deterministic-learning run on Taichi (compiles and runs the learning kernel).
LEARN = textwrap.dedent("""
    import numpy as np
    from learning.deterministic import DLSettings, train_trajectory
    from learning.rbf import RBFLattice
    rng = np.random.default_rng(0)
    Z, dX = rng.uniform(-1.2, 1.2, (40, 3)), rng.normal(size=(40, 3)) * 1e-3
    W = train_trajectory(Z, dX, RBFLattice(-1.2, 1.2, 0.6), DLSettings(passes=2))
    W_ref = train_trajectory(Z, dX, RBFLattice(-1.2, 1.2, 0.6), DLSettings(passes=2), backend="numpy")
    assert np.abs(W - W_ref).max() <= 1e-12 * np.abs(W_ref).max()
""")


def run_python(code: str, env=None) -> dict:
    """Run ``code`` in a fresh interpreter; it prints one JSON line last, returned parsed."""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=180, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_learning_first_then_softsim_sees_the_same_runtime():
    res = run_python(LEARN + textwrap.dedent("""
        import json, sys, tiruntime
        before = tiruntime.settings()
        softsim_loaded = any(m == "softsim" or m.startswith("softsim.") for m in sys.modules)
        import softsim.backend
        from softsim.body import SoftBody
        from softsim.material import Material
        from softsim.mesh import box_mesh
        body = SoftBody(box_mesh(divisions=(1, 1, 1)), Material(2e5, 0.42, model="stable_neo_hookean"))
        body.elastic_energy()
        print(json.dumps({"before": before, "softsim": softsim.backend.settings(),
                          "softsim_loaded": softsim_loaded}))
    """))
    assert not res["softsim_loaded"]
    assert res["before"]["initialized"] and res["before"]["arch"] == "cpu"
    assert res["before"]["precision"] == "float64"
    assert res["softsim"] == res["before"]


def test_softsim_first_then_learning_uses_its_settings():
    res = run_python(textwrap.dedent("""
        import json, softsim
        softsim.init(arch="cpu", precision="float32", num_threads=1)
    """) + LEARN + textwrap.dedent("""
        import tiruntime
        from learning import _kernels
        try:
            _kernels.taichi_ready(num_threads=2)
            conflict = None
        except tiruntime.RuntimeConflictError as exc:
            conflict = str(exc)
        print(json.dumps({"settings": tiruntime.settings(), "conflict": conflict}))
    """))
    s = res["settings"]
    assert (s["arch"], s["precision"], s["num_threads"]) == ("cpu", "float32", 1)
    assert "num_threads 2" in res["conflict"] and "in force: 1" in res["conflict"]


def test_a_conflicting_reinit_is_a_clear_error_and_a_matching_one_a_no_op():
    res = run_python(textwrap.dedent("""
        import json, softsim, softsim.backend, tiruntime
        first = softsim.init(precision="float64")
        again = softsim.init(precision="float64")
        same_arch = tiruntime.init(arch="auto")
        try:
            softsim.init(precision="float32")
            msg = None
        except softsim.backend.BackendError as exc:
            msg = str(exc)
            also = [isinstance(exc, c) for c in (softsim.SoftsimError, tiruntime.TaichiRuntimeError, RuntimeError)]
        print(json.dumps({"same": first == again == same_arch, "msg": msg, "also": also}))
    """))
    assert res["same"]
    assert "already initialised" in res["msg"] and "precision 'float32' (in force: 'float64')" in res["msg"]
    assert all(res["also"])


def test_a_runtime_the_application_initialised_itself_is_adopted_not_replaced():
    res = run_python(textwrap.dedent("""
        import json, taichi as ti
        ti.init(arch=ti.cpu, default_fp=ti.f32, log_level=ti.ERROR)
        from taichi.lang import impl
        prog = impl.get_runtime().prog
    """) + LEARN + textwrap.dedent("""
        import softsim.backend
        s = softsim.backend.ensure_initialized()
        print(json.dumps({"same_prog": impl.get_runtime().prog is prog, "settings": s}))
    """))
    assert res["same_prog"]
    assert res["settings"]["adopted"] and res["settings"]["precision"] == "float32"


@pytest.mark.parametrize("bad", [dict(arch="tpu"), dict(precision="float16"), dict(num_threads=0)])
def test_bad_settings_are_rejected_before_taichi_is_touched(bad):
    import tiruntime
    with pytest.raises(ValueError, match=list(bad)[0]):
        tiruntime.init(**bad)



def test_the_front_end_formats_each_source_position_once_with_taichi_s_own_text(tmp_path):
    """tiruntime memoises Taichi's position texts (half the front end of an unrolled kernel): the
    texts are Taichi's, each formatted once, and a compile error still names its line."""
    script = tmp_path / "kernels.py"        # Taichi reads a kernel's source from its file
    script.write_text(textwrap.dedent("""
        import json
        import numpy as np
        import taichi as ti
        import tiruntime
        from taichi.lang.ast import ast_transformer_utils as utils
        tiruntime.init(arch="cpu")
        memoised = utils.ASTTransformerContext.get_pos_info
        calls = {"n": 0, "differ": 0}
        def spy(self, node):
            calls["n"] += 1
            text = memoised(self, node)
            calls["differ"] += text != memoised.original(self, node)
            return text
        utils.ASTTransformerContext.get_pos_info = spy
        @ti.kernel
        def unrolled(a: ti.types.ndarray()):
            for e in range(a.shape[0]):
                for i in ti.static(range(8)):
                    a[e] += i * 1.5
        a = np.zeros(3)
        unrolled(a)
        utils.ASTTransformerContext.get_pos_info = memoised
        @ti.kernel
        def broken(a: ti.types.ndarray()):
            for e in range(a.shape[0]):
                a[e] = undefined_name
        try:
            broken(a)
            message = ""
        except Exception as exc:
            message = str(exc)
        print(json.dumps({"sum": float(a.sum()), "calls": calls["n"], "differ": calls["differ"],
                          "formatted": len(memoised.texts), "message": message,
                          "memoised": getattr(memoised, "memoized_by_tiruntime", False)}))
    """))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stderr[-3000:]
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["memoised"] and res["sum"] == 3 * 1.5 * sum(range(8))
    assert res["differ"] == 0                        # Taichi's own text
    assert res["formatted"] < res["calls"]          # the unrolled statement is formatted once
    assert "undefined_name" in res["message"] and "line" in res["message"]
