"""The package's public API and its independence from the simulator."""
import subprocess
import sys

import learning


def test_every_public_name_resolves():
    for name in learning.__all__:
        assert getattr(learning, name) is not None, name
    assert "Trajectory" in dir(learning)


def test_learning_never_imports_softsim_and_errors_import_is_light():
    code = ("import sys, learning, learning.errors\n"
            "light = 'sklearn' not in sys.modules and 'taichi' not in sys.modules\n"
            "from learning import (DeterministicLearningRegressor, MapTrackingPolicy, make_baselines,\n"
            "                      DynamicsModel, read_trajectory)\n"
            "make_baselines()\n"
            "print(light, any(m == 'softsim' or m.startswith('softsim.') for m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "False"]


def test_learning_alone_runs_its_taichi_kernel_through_the_shared_runtime_owner():
    """Training on Taichi initialises the runtime via ``tiruntime``, never via softsim."""
    code = ("import sys, numpy as np\n"
            "from learning import DeterministicLearningRegressor\n"
            "rng = np.random.default_rng(0)\n"
            "X, y = rng.uniform(0, 1, (60, 3)), rng.normal(size=(60, 3))\n"
            "reg = DeterministicLearningRegressor(passes=2, lattice_spacing=0.6, backend='taichi').fit(X, y)\n"
            "import tiruntime\n"
            "s = tiruntime.settings()\n"
            "print(s['initialized'], s['arch'], s['precision'],\n"
            "      any(m == 'softsim' or m.startswith('softsim.') for m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-4:] == ["True", "cpu", "float64", "False"]
