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


def test_the_planning_api_is_public_and_is_the_planning_modules_own():
    import learning.planning as planning

    names = ("ReferencePath", "line_path", "circle_path", "polyline_path", "read_points_csv", "StepModel",
             "increment_step_model", "lattice_increment_model", "body_increments", "compose", "RigidStepTable",
             "candidate_inputs", "PlannedStep", "SamplingPlanner", "ClosedLoopResult", "run_closed_loop",
             "distance_to_curve", "tracking_errors")
    for name in names:
        assert name in learning.__all__, name
        assert getattr(learning, name) is getattr(planning, name), name
    # every public function or class defined in learning.planning is exported
    defined = {n for n, v in vars(planning).items() if not n.startswith("_") and getattr(v, "__module__", None)
               == planning.__name__ and callable(v)}
    assert defined <= set(learning.__all__), sorted(defined - set(learning.__all__))
    code = "from learning import SamplingPlanner, circle_path, run_closed_loop, tracking_errors; print('ok')"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
