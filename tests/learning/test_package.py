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
