"""softsim's Taichi backend: an unavailable architecture is an error, ``auto`` picks the best one.

Taichi is initialised once per process, so each case runs in a fresh interpreter. The cases that
expect "not available" need a machine without that backend; on a machine that has CUDA they are
skipped (a hardware skip).
"""
import json
import os
import subprocess
import sys
import textwrap

import pytest


def cuda_available(arches=("cuda",)) -> bool:
    """Whether Taichi finds one of ``arches`` here (probed in a subprocess; never OpenGL, whose
    probe crashes on machines without a GL driver)."""
    code = ("import taichi as ti\nfrom taichi.lang.misc import is_arch_supported\n"
            f"print(any(is_arch_supported(getattr(ti, a)) for a in {tuple(arches)!r}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    return out.stdout.strip().splitlines()[-1:] == ["True"]


needs_no_cuda = pytest.mark.skipif(cuda_available(), reason="this machine has CUDA")


def run_python(code, **env):
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                         timeout=180, env={**os.environ, **env})
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


INIT_CUDA = """
    import json, softsim, softsim.backend
    from taichi.lang import impl
    try:
        {call}
        res = {{"error": None}}
    except softsim.backend.BackendError as exc:
        res = {{"error": str(exc), "softsim_error": isinstance(exc, softsim.SoftsimError)}}
    res["settings"] = softsim.backend.settings()
    res["taichi_left_uninitialised"] = impl.get_runtime().prog is None
    print(json.dumps(res))
"""


@needs_no_cuda
def test_an_unavailable_arch_is_an_error_naming_the_requested_and_the_available_one():
    res = run_python(INIT_CUDA.format(call='softsim.init(arch="cuda")'))
    assert res["error"] == ("Taichi arch 'cuda' is not available on this machine (available: cpu); "
                            "use arch 'cpu', or 'auto' for the best available backend")
    assert res["softsim_error"]
    assert not res["settings"]["initialized"] and res["taichi_left_uninitialised"]


def test_gpu_without_any_gpu_backend_is_an_error_too():
    if cuda_available(("cuda", "vulkan", "metal")):
        pytest.skip("this machine has a GPU backend")
    res = run_python(INIT_CUDA.format(call='softsim.init(arch="gpu")'))
    assert res["error"].startswith("Taichi arch 'gpu': none of cuda, vulkan, metal is not available on this "
                                   "machine (available: cpu)")


@needs_no_cuda
def test_softsim_arch_from_the_environment_follows_the_same_rule():
    res = run_python(INIT_CUDA.format(call="softsim.backend.ensure_initialized()"), SOFTSIM_ARCH="cuda")
    assert "'cuda' is not available on this machine (available: cpu)" in res["error"]
    res = run_python(INIT_CUDA.format(call="softsim.backend.ensure_initialized()"), SOFTSIM_ARCH="auto")
    assert res["error"] is None and res["settings"]["arch"] == "cpu"


@needs_no_cuda
def test_auto_picks_the_cpu_here_and_reports_both_requested_and_chosen():
    res = run_python(INIT_CUDA.format(call='softsim.init(arch="auto")'))
    assert res["error"] is None
    s = res["settings"]
    assert (s["initialized"], s["arch"], s["requested_arch"]) == (True, "cpu", "auto")


def test_unknown_arch_is_a_config_error():
    import softsim.backend
    from softsim.errors import ConfigError
    with pytest.raises(ConfigError, match="unknown Taichi arch 'tpu'.*expected one of cpu, cuda"):
        softsim.backend.init(arch="tpu")


@needs_no_cuda
def test_softsim_run_with_an_unavailable_arch_exits_2_with_one_line(tmp_path):
    script = tmp_path / "tiny.py"
    script.write_text("def run(out_dir, steps=None, progress=None):\n    return {'ok': 1}\n")
    out = subprocess.run([sys.executable, "-m", "softsim.cli", "run", str(script), "--arch", "cuda",
                          "--out", str(tmp_path / "out"), "--quiet"], capture_output=True, text=True, timeout=180)
    assert out.returncode == 2, out.stderr
    assert "'cuda' is not available on this machine (available: cpu)" in out.stderr
    assert "Traceback" not in out.stderr
    ok = subprocess.run([sys.executable, "-m", "softsim.cli", "run", str(script), "--arch", "auto",
                         "--out", str(tmp_path / "out"), "--quiet"], capture_output=True, text=True, timeout=180)
    assert ok.returncode == 0, ok.stderr
