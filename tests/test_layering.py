"""The import rules of the code base, checked on the source text (``ast``), never by importing it.

Layers (arrows are the only imports allowed between them)::

    softsim.apps.*, softsim.cli  ->  softsim core  ->  tiruntime
                 |                                  ^
                 +------------->  learning  --------+

- the simulator **core** (every ``softsim`` module outside ``softsim.apps`` and ``softsim.cli``)
  imports neither ``learning`` nor the applications;
- ``learning`` imports no ``softsim``; ``tiruntime`` imports neither ``softsim`` nor ``learning``;
- no import cycles, between packages (``softsim.mesh``, ``softsim.solver``, ``softsim.apps.inchworm``,
  ``learning``, ... and each top-level module such as ``softsim.body``) nor between modules;
- **the solver <-> term boundary**: the solver knows terms, patterns, operators and vectors, never
  the body or its elements. No module of ``softsim.solver`` imports ``softsim.body`` or
  ``softsim.elements``, and (checked on the AST of every solver module) the solver uses a body only
  through its state: an attribute of an expression that is a body (a name ``body``, or an
  attribute ``.body`` such as ``self.body`` / ``scene.body`` / ``problem.body``; ``getattr`` with
  a literal name counts) must be one of :data:`BODY_STATE` (positions, displacements, rest
  positions, sizes, the mesh, masses, materials, the kernels' dtype, and ``elem_hess``: the
  storage of element blocks the assembler gathers by default). A body is never bound to a name
  other than ``body`` (``k = self.body`` would hide it from the check). Everything else (energies,
  Hessians, products, rotations) the solver asks of a term (:mod:`softsim.terms`), which asks the
  body's element.

Every import counts: module level, inside functions (the "lazy" imports), under ``TYPE_CHECKING``,
and ``importlib.import_module("...")`` with a literal name. The applications live only under
``softsim.apps`` (the old ``softsim.robot`` / ``softsim.experiment`` aliases are gone).

Run ``python tests/test_layering.py [SOURCE_ROOT]`` (or ``pytest -s tests/test_layering.py``) to
print the package graph; ``SOURCE_ROOT`` may be an old checkout (``git worktree add``).
"""
from __future__ import annotations

import ast
import sys
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOP_PACKAGES = ("softsim", "learning", "tiruntime")

#: Import cycles tolerated for now: none. The last ones went in this wave (solver.cg <-> solver.linear:
#: linear solvers as a package; material.base <-> material: a registry module; softsim.io <->
#: softsim.mesh: the mesh cache writes through tiruntime.atomic). Should one ever have to be
#: tolerated, add the sorted tuple of its strongly connected component with a comment saying who
#: removes it; the tests fail on a stale entry, so the lists can only shrink.
KNOWN_MODULE_CYCLES: frozenset = frozenset()
KNOWN_PACKAGE_CYCLES: frozenset = frozenset()

#: What the solver may use of a body (the solver <-> term boundary, see the module docstring).
BODY_STATE = frozenset({"positions", "displacements", "rest_positions", "n_vertices", "n_dofs", "mesh", "masses",
                        "materials", "dtype", "elem_hess"})
#: Packages the solver must not import.
SOLVER_MUST_NOT_IMPORT = ("softsim.body", "softsim.elements")
#: Uses of a body beyond its state tolerated for now, as (module, attribute): none (the warped
#: preconditioner asks the elastic term for node rotations). Should one ever be tolerated, add it
#: with a comment saying who removes it; a stale entry fails, so the list can only shrink.
KNOWN_BODY_USES: frozenset = frozenset()


# ----------------------------------------------------------------------------------------------
# the graph builder

def source_modules(root: Path) -> dict[str, Path]:
    """Module name -> file for every ``.py`` file of the top-level packages under ``root``."""
    modules = {}
    for top in TOP_PACKAGES:
        for path in sorted((root / top).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            modules[".".join(parts)] = path
    return modules


def _resolve(name: str, modules) -> str | None:
    """The longest prefix of dotted ``name`` that is one of our modules (None: a third-party module)."""
    parts = name.split(".")
    while parts:
        candidate = ".".join(parts)
        if candidate in modules:
            return candidate
        parts.pop()
    return None


def module_imports(module: str, path: Path, modules) -> set[str]:
    """Our modules that ``module`` imports anywhere in its source (module level or in a function)."""
    is_package = path.name == "__init__.py"
    package = module if is_package else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        names = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module
            # ``from pkg import name``: the sub-module pkg.name when there is one, else pkg itself
            names = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base for alias in node.names]
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"
              and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            names = [node.args[0].value]
        for name in names:
            target = _resolve(name, modules)
            if target is not None and target != module:
                found.add(target)
    return found


def node_of(module: str, modules) -> str:
    """The package-graph node of a module: ``softsim.<subpackage or module>``,
    ``softsim.apps.<app>``, ``learning``, ``tiruntime`` (``softsim`` is the facade ``__init__``)."""
    parts = module.split(".")
    if parts[0] != "softsim":
        return parts[0]
    depth = 3 if parts[:2] == ["softsim", "apps"] else 2
    return ".".join(parts[:depth])


def layer_of(node: str) -> str:
    """``app``, ``core``, ``learning`` or ``tiruntime``."""
    if node in ("learning", "tiruntime"):
        return node
    if node == "softsim.cli" or node == "softsim.apps" or node.startswith("softsim.apps."):
        return "app"
    return "core"


def build_graphs(root: Path):
    """(module graph, package graph): dicts node -> set of imported nodes."""
    modules = source_modules(root)
    module_graph = {module: set(module_imports(module, path, modules)) for module, path in modules.items()}
    package_graph = defaultdict(set)
    for module, targets in module_graph.items():
        source = node_of(module, modules)
        package_graph[source]  # every package is a node, even one that imports nothing of ours
        for target in targets:
            if node_of(target, modules) != source:
                package_graph[source].add(node_of(target, modules))
    return module_graph, dict(package_graph)


def cycles(graph) -> list[tuple[str, ...]]:
    """The strongly connected components with more than one node (Tarjan), each a sorted tuple."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(tuple(sorted(component)))

    sys.setrecursionlimit(max(10_000, sys.getrecursionlimit()))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def violations(package_graph) -> list[str]:
    """The layering rules broken by a package graph, one line each."""
    forbidden = {"core": ("app", "learning"), "learning": ("app", "core"), "tiruntime": ("app", "core", "learning")}
    bad = []
    for source, targets in sorted(package_graph.items()):
        for target in sorted(targets):
            if layer_of(target) in forbidden.get(layer_of(source), ()):
                bad.append(f"{source} ({layer_of(source)}) imports {target} ({layer_of(target)})")
    return bad


def format_graph(package_graph, module_graph) -> str:
    """The package graph as text: one line per package with the packages it imports, its layer, the
    rule violations and the cycles."""
    width = max(map(len, package_graph))
    lines = [f"{node:<{width}}  [{layer_of(node)}] -> {', '.join(sorted(targets)) or '-'}"
             for node, targets in sorted(package_graph.items())]
    lines.append("layering violations: " + ("; ".join(violations(package_graph)) or "none"))
    lines.append("package cycles: " + ("; ".join(" <-> ".join(c) for c in cycles(package_graph)) or "none"))
    lines.append("module cycles: " + ("; ".join(" <-> ".join(c) for c in cycles(module_graph)) or "none"))
    return "\n".join(lines)


def _is_body(node) -> bool:
    """Whether an expression stands for a body: a name ``body`` or an attribute ``.body``."""
    return ((isinstance(node, ast.Name) and node.id == "body")
            or (isinstance(node, ast.Attribute) and node.attr == "body"))


def body_uses(path: Path) -> list[tuple[int, str]]:
    """(line, attribute) of every use of a body in a module's source: ``<body>.attr``,
    ``getattr(<body>, "attr")``, and ``<alias> = <body>`` (as ``"=" + alias``) for a body bound to
    another name than ``body``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Attribute) and _is_body(node.value):
            found.append((node.lineno, node.attr))
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("getattr", "hasattr")
              and len(node.args) >= 2 and _is_body(node.args[0])):
            name = node.args[1].value if isinstance(node.args[1], ast.Constant) else "<computed>"
            found.append((node.lineno, str(name)))
        elif (isinstance(node, (ast.Assign, ast.AnnAssign, ast.NamedExpr)) and node.value is not None
              and _is_body(node.value)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for target in targets:
                if not _is_body(target):
                    found.append((node.lineno, "=" + ast.unparse(target)))
    return found


def solver_body_violations(root: Path) -> set[tuple[str, str]]:
    """(module, attribute) of every use of a body beyond :data:`BODY_STATE` in ``softsim.solver``."""
    bad = set()
    for module, path in source_modules(root).items():
        if module == "softsim.solver" or module.startswith("softsim.solver."):
            bad |= {(module, attr) for _, attr in body_uses(path) if attr not in BODY_STATE}
    return bad


# ----------------------------------------------------------------------------------------------
# the rules

@pytest.fixture(scope="module")
def graphs():
    return build_graphs(ROOT)


def test_print_the_package_graph(graphs):
    """Not a rule: shows the graph (``pytest -s``), for the record."""
    module_graph, package_graph = graphs
    print("\n" + format_graph(package_graph, module_graph))
    assert "softsim.mesh" in package_graph and "softsim.apps.inchworm" in package_graph


def test_the_simulator_core_imports_neither_learning_nor_the_applications(graphs):
    _, package_graph = graphs
    bad = [line for line in violations(package_graph) if "(core) imports" in line]
    assert not bad, "\n".join(bad)


def test_learning_imports_no_softsim(graphs):
    _, package_graph = graphs
    assert not [t for t in package_graph["learning"] if t.startswith("softsim")]


def test_tiruntime_imports_neither_softsim_nor_learning(graphs):
    _, package_graph = graphs
    assert not [t for t in package_graph["tiruntime"] if t.startswith("softsim") or t == "learning"]


def test_no_import_cycles_between_packages(graphs):
    _, package_graph = graphs
    found = set(cycles(package_graph))
    assert found <= KNOWN_PACKAGE_CYCLES, f"new package cycles: {sorted(found - KNOWN_PACKAGE_CYCLES)}"
    assert KNOWN_PACKAGE_CYCLES <= found, f"gone, delete from KNOWN_PACKAGE_CYCLES: {sorted(KNOWN_PACKAGE_CYCLES - found)}"


def test_no_import_cycles_between_modules(graphs):
    module_graph, _ = graphs
    found = set(cycles(module_graph))
    assert found <= KNOWN_MODULE_CYCLES, f"new module cycles: {sorted(found - KNOWN_MODULE_CYCLES)}"
    assert KNOWN_MODULE_CYCLES <= found, f"gone, delete from KNOWN_MODULE_CYCLES: {sorted(KNOWN_MODULE_CYCLES - found)}"


def test_the_solver_imports_neither_the_body_nor_the_elements(graphs):
    _, package_graph = graphs
    bad = sorted(t for t in package_graph["softsim.solver"] if t in SOLVER_MUST_NOT_IMPORT)
    assert not bad, f"softsim.solver imports {bad}: ask a term (softsim.terms) instead"


def test_the_solver_uses_a_body_only_through_its_state():
    found = solver_body_violations(ROOT)
    new = sorted(found - KNOWN_BODY_USES)
    assert not new, (f"the solver uses the body beyond its state {sorted(BODY_STATE)}: {new}; ask a term "
                     "(softsim.terms: the elastic term asks the body's element)")
    gone = sorted(KNOWN_BODY_USES - found)
    assert not gone, f"gone, delete from KNOWN_BODY_USES: {gone}"


def test_applications_live_only_under_softsim_apps():
    """The one-release aliases of moved application modules are gone: nothing of the inchworm or
    the experiment lives in the core's namespace any more."""
    modules = source_modules(ROOT)
    old = sorted(m for m in modules if m.split(".")[:2] in (["softsim", "robot"], ["softsim", "experiment"])
                 or m in ("softsim.mesh.shipped", "softsim.mesh.inchworm_body", "softsim.solver.cg"))
    assert not old, f"modules at removed paths: {old}"


# the checker itself, on small made-up trees: it must see what it claims to see

def _tree(tmp_path, files):
    for name, text in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    for top in TOP_PACKAGES:
        (tmp_path / top).mkdir(exist_ok=True)
        (tmp_path / top / "__init__.py").touch()
    return tmp_path


def test_the_checker_sees_function_local_and_relative_imports(tmp_path):
    root = _tree(tmp_path, {
        "softsim/mesh/__init__.py": "",
        "softsim/mesh/a.py": "def f():\n    from ...learning import model\n",
        "softsim/solver/__init__.py": "from . import cg\n",
        "softsim/solver/cg.py": "from .linear import x\n",
        "softsim/solver/linear.py": "def g():\n    from .cg import y\n",
        "softsim/body.py": "import importlib\nimportlib.import_module('softsim.apps.inchworm')\n",
        "softsim/apps/__init__.py": "", "softsim/apps/inchworm/__init__.py": "import softsim.body\n",
        "learning/model.py": "",
    })
    module_graph, package_graph = build_graphs(root)
    assert "learning" in package_graph["softsim.mesh"]
    assert ("softsim.solver.cg", "softsim.solver.linear") in cycles(module_graph)
    assert violations(package_graph) == ["softsim.body (core) imports softsim.apps.inchworm (app)",
                                         "softsim.mesh (core) imports learning (learning)"]
    assert ("softsim.apps.inchworm", "softsim.body") in cycles(package_graph)


def test_the_checker_sees_body_kernels_getattr_and_aliases_in_the_solver(tmp_path):
    root = _tree(tmp_path, {
        "softsim/solver/__init__.py": "",
        "softsim/solver/a.py": ("def f(self, scene):\n    x = self.body.positions\n"
                                "    e = scene.body.elastic_energy()\n    body = scene.body\n    body.n_dofs\n    getattr(body, 'hessian_product', None)\n"
                                "    k = self.body\n    return k\n"),
        "softsim/terms/b.py": "def g(self):\n    return self.body.element_hessians()\n",   # terms may
    })
    assert solver_body_violations(root) == {("softsim.solver.a", "elastic_energy"),
                                            ("softsim.solver.a", "hessian_product"), ("softsim.solver.a", "=k")}


if __name__ == "__main__":
    module_graph, package_graph = build_graphs(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT)
    print(format_graph(package_graph, module_graph))
