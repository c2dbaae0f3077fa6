"""Registries (baseline names, robot factories, input policies, failure modes) are defined once
and imported everywhere else: the command line's choices, the configuration's validation and the
tables are the registry objects, and no second literal list of the same names exists in the source."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: name set -> the one module allowed to spell it out as a literal (its registry: the names, and
#: the objects or properties keyed by them; learning's make_baselines dict is checked against
#: BASELINE_NAMES in tests/learning/test_baselines.py)
REGISTRIES = {
    frozenset({"tree", "tree_ensemble", "gpr", "svr_rbf", "svr_linear", "ridge_rbf"}): ("learning/names.py",
                                                                                      "learning/baselines.py"),
    frozenset({"inchworm", "inchworm_floor", "inchworm_floor_friction", "fake"}): ("softsim/apps/experiment/robots.py",),
    frozenset({"random", "map_tracking"}): ("learning/policy.py",),
    frozenset({"error", "truncate"}): ("softsim/apps/experiment/config.py",),
    # linear solvers (issue 15: stale-factor reuse, stale-preconditioned CG, AMG-preconditioned CG)
    frozenset({"pardiso", "splu", "cg", "stale", "pardiso_pcg", "amg"}): ("softsim/solver/linear/registry.py",),
}


def _name_literals(path: Path):
    """(line, set of names) for each tuple / list / set literal or dict of string constants."""
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        items = node.keys if isinstance(node, ast.Dict) else getattr(node, "elts", None)
        if isinstance(node, (ast.Tuple, ast.List, ast.Set, ast.Dict)) and items and len(items) >= 2 \
                and all(isinstance(i, ast.Constant) and isinstance(i.value, str) for i in items):
            yield node.lineno, frozenset(i.value.replace("-", "_") for i in items)


def literal_copies(root: Path):
    """'path:line' of every literal that spells a registry's names outside its home module."""
    found = []
    for top in ("softsim", "learning", "tiruntime"):
        for path in sorted((root / top).rglob("*.py")):
            rel = path.relative_to(root).as_posix()
            for line, names in _name_literals(path):
                homes = REGISTRIES.get(names)
                if homes is not None and rel not in homes:
                    found.append(f"{rel}:{line} copies the registry of {homes[0]}")
    return found


def test_no_registry_is_spelt_out_twice():
    assert literal_copies(ROOT) == []


def test_the_copy_check_finds_a_copy(tmp_path):
    (tmp_path / "softsim").mkdir()
    (tmp_path / "softsim" / "x.py").write_text('CHOICES = ("inchworm", "inchworm-floor", "inchworm-floor-friction", "fake")\n'
                                             'OK = ("inchworm", "fake")\n')
    assert literal_copies(tmp_path) == ["softsim/x.py:1 copies the registry of softsim/apps/experiment/robots.py"]


def test_the_experiment_imports_the_registries():
    from learning import names, policy
    from learning.baselines import BASELINE_NAMES
    from softsim.apps.experiment import collect, config, policies, robots, table

    assert BASELINE_NAMES is names.BASELINE_NAMES is config.BASELINE_NAMES
    assert table.MODEL_COLUMNS == (*names.DL_MODELS, *names.BASELINE_NAMES)
    assert config.ROBOT_FACTORIES is robots.ROBOT_FACTORIES
    assert policies.POLICIES == tuple(name.replace("_", "-") for name in policy.POLICIES)
    assert collect.ON_FAILURE is config.ON_FAILURE


@pytest.mark.parametrize("command, option, registry", [
    ("collect", "--policy", "policies.POLICIES"),
    ("collect", "--robot", "robots.ROBOT_FACTORIES"),
    ("collect", "--on-failure", "config.ON_FAILURE"),
    ("experiment", "--robot", "robots.ROBOT_FACTORIES"),
])
def test_the_command_line_offers_exactly_the_registry(command, option, registry):
    import importlib

    from softsim.cli import build_parser
    module, name = registry.split(".")
    expected = tuple(getattr(importlib.import_module(f"softsim.apps.experiment.{module}"), name))
    sub = next(a for a in build_parser()._actions if a.dest == "command").choices[command]
    action = next(a for a in sub._actions if option in a.option_strings)
    assert tuple(action.choices) == expected


def test_one_atomic_write_helper_for_softsim_and_learning():
    """Defined once, in the neutral tiruntime package (learning may not import softsim, the core
    may not import learning); softsim.io.atomic and learning's writers import it."""
    import learning.data
    import learning.model
    import softsim.io.atomic
    import tiruntime.atomic
    defined = sorted(path.relative_to(ROOT).as_posix()
                     for top in ("softsim", "learning", "tiruntime") for path in (ROOT / top).rglob("*.py")
                     for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
                     if isinstance(node, ast.FunctionDef) and node.name in ("atomic_write", "atomic_writer"))
    assert defined == ["tiruntime/atomic.py", "tiruntime/atomic.py"]
    assert softsim.io.atomic.atomic_write is tiruntime.atomic.atomic_write
    assert "tiruntime.atomic import atomic_write" in Path(learning.data.__file__).read_text()
    assert "tiruntime.atomic import atomic_write" in Path(learning.model.__file__).read_text()
