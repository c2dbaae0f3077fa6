"""Old import paths of the application (before softsim.apps) still work for one release: each
warns with a DeprecationWarning naming the new path and gives the very same objects; our own code
(the package, scenes, benchmarks, mesh scripts) uses the new paths only."""
import importlib
import sys
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

EXPERIMENT_MODULES = ["collect", "config", "datasets", "evaluate", "executors", "fake_robot", "figures", "pipeline",
                      "plan", "policies", "report", "robots", "table", "threads", "train"]
MOVED_MODULES = {"softsim.robot.inchworm": "softsim.apps.inchworm.robot",
                 "softsim.robot.pose": "softsim.apps.inchworm.pose",
                 "softsim.mesh.inchworm_body": "softsim.apps.inchworm.body",
                 "softsim.mesh.shipped": "softsim.apps.inchworm.shipped",
                 **{f"softsim.experiment.{m}": f"softsim.apps.experiment.{m}" for m in EXPERIMENT_MODULES}}
MOVED_PACKAGES = {"softsim.robot": "softsim.apps.inchworm", "softsim.experiment": "softsim.apps.experiment"}


def _fresh_import(name):
    """Import ``name`` as if for the first time (its alias code runs again)."""
    sys.modules.pop(name, None)
    return importlib.import_module(name)


@pytest.mark.parametrize("old, new", sorted(MOVED_MODULES.items()))
def test_an_old_module_path_warns_and_is_the_moved_module(old, new):
    with warnings.catch_warnings():  # the parent package's own warning is not this test's
        warnings.simplefilter("ignore", DeprecationWarning)
        importlib.import_module(old.rpartition(".")[0])
    with pytest.warns(DeprecationWarning, match=rf"{old} moved to {new}\b"):
        module = _fresh_import(old)
    assert module is importlib.import_module(new)


@pytest.mark.parametrize("old, new", sorted(MOVED_PACKAGES.items()))
def test_an_old_package_path_warns_and_re_exports_the_same_objects(old, new):
    with pytest.warns(DeprecationWarning, match=rf"{old} moved to {new}\b"):
        package = _fresh_import(old)
    moved = importlib.import_module(new)
    assert moved.__all__ and package.__all__ == moved.__all__
    for name in moved.__all__:
        assert getattr(package, name) is getattr(moved, name), name


def test_the_old_inchworm_names_of_softsim_mesh_warn_and_are_the_moved_objects():
    import softsim.mesh
    from softsim.apps import inchworm
    with pytest.warns(DeprecationWarning, match="softsim.mesh.make_inchworm_mesh moved to softsim.apps.inchworm"):
        old = softsim.mesh.make_inchworm_mesh
    assert old is inchworm.make_inchworm_mesh
    assert "make_inchworm_mesh" not in softsim.mesh.__all__
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        softsim.mesh.no_such_name


def test_an_old_path_keeps_pickled_objects_resolvable():
    """Pool/Dask workers unpickle by the new module path (``__module__``), whatever path the caller used."""
    import pickle
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from softsim.experiment.collect import TrajectorySpec, collect_trajectory
    assert collect_trajectory.__module__ == "softsim.apps.experiment.collect"
    assert pickle.loads(pickle.dumps(collect_trajectory)) is collect_trajectory
    assert pickle.loads(pickle.dumps(TrajectorySpec)) is TrajectorySpec


def _imports_in_a_fresh_interpreter(code):
    import subprocess
    result = subprocess.run([sys.executable, "-W", "error:softsim:DeprecationWarning", "-c", code], cwd=ROOT,
                            capture_output=True, text=True, timeout=120)
    return result.returncode, result.stderr.strip().splitlines()[-1:] or [""]


def test_our_own_code_imports_no_deprecated_path():
    """Every module of the application, the CLI with all its sub-commands, every scene, benchmark
    and mesh script imports without one of our DeprecationWarnings (they are errors here)."""
    scripts = sorted(str(p.relative_to(ROOT)) for d in ("scenes", "benchmarks", "meshes") for p in (ROOT / d).glob("*.py"))
    code = ("import importlib.util, pkgutil, sys\n"
            "import softsim.apps, softsim.cli\n"
            "softsim.cli.build_parser()\n"
            "for info in pkgutil.walk_packages(softsim.apps.__path__, 'softsim.apps.'):\n"
            "    importlib.import_module(info.name)\n"
            f"for i, path in enumerate({scripts!r}):\n"
            "    spec = importlib.util.spec_from_file_location(f'_script{i}', path)\n"
            "    sys.argv = [path, '--help']\n"
            "    sys.path.insert(0, path.rpartition('/')[0])  # benchmarks import their _common\n"
            "    module = importlib.util.module_from_spec(spec)\n"
            "    try:\n"
            "        spec.loader.exec_module(module)  # scripts run their main only under __main__\n"
            "    except SystemExit:\n"
            "        pass\n")
    rc, last = _imports_in_a_fresh_interpreter(code)
    assert rc == 0, last[0]


def test_the_check_itself_fails_on_an_old_path():
    rc, last = _imports_in_a_fresh_interpreter("import softsim.robot")
    assert rc != 0 and "DeprecationWarning: softsim.robot moved to softsim.apps.inchworm" in last[0]
