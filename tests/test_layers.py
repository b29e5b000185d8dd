"""Code health: data flows one way (docs/architecture.md), no module sits in an import cycle, ruff is clean."""

import ast
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("biped", "reference", "learning", "models")

#: Subpackage -> the project packages it may import (itself always allowed). Mirrors docs/architecture.md.
ALLOWED = {
    "biped.core": ("models",),
    "biped.model": ("models", "biped.core"),
    "biped.sim": ("models", "biped.core"),
    "reference": ("models", "biped.core"),
    "biped.task": ("models", "biped.core", "biped.model", "biped.sim", "reference"),
    "biped.eval": ("models", "biped.core", "biped.model", "biped.sim", "biped.task", "reference"),
    "biped.viz": ("models", "biped.core", "biped.model", "biped.sim", "biped.task", "biped.eval", "reference"),
    "biped.apps": ("models", "biped", "reference", "learning"),
    "learning": (),
    "models": (),
}
#: Entry points: the only modules outside ``biped.apps`` that may import it.
ENTRY_POINTS = {"biped.__main__": ("biped.apps",)}


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(name: str) -> bool:
    path = ROOT.joinpath(*name.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def _imports(path: Path, module: str, text: str | None = None) -> set[str]:
    """Project modules a file imports: ``from pkg import mod`` resolved to ``pkg.mod``, relative ones made absolute."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names = set()
    for node in ast.walk(ast.parse(path.read_text() if text is None else text)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                full = f"{base}.{alias.name}"
                names.add(full if _is_module(full) else base)
    return {n for n in names if n.split(".")[0] in PACKAGES}


def _graph() -> dict[str, set[str]]:
    graph = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            module = _module_name(path)
            graph[module] = _imports(path, module)
    return graph


def _within(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


def _layer(module: str) -> str | None:
    matches = [prefix for prefix in ALLOWED if _within(module, prefix)]
    return max(matches, key=len) if matches else None


GRAPH = _graph()


def test_every_module_belongs_to_a_layer():
    homeless = [m for m in GRAPH if _layer(m) is None and m not in ("biped", *ENTRY_POINTS)]
    assert not homeless, f"modules outside every layer of docs/architecture.md: {homeless}"


def test_import_resolution_sees_from_package_import_module():
    # `from biped.task import walking` is an import of biped.task.walking, not of the package
    text = "from biped.task import walking\nfrom . import rewards\nfrom .path import footstep_targets\nimport numpy\n"
    imports = _imports(ROOT / "biped" / "task" / "vec_env.py", "biped.task.vec_env", text)
    assert imports == {"biped.task.walking", "biped.task.rewards", "biped.task.path"}


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_layer_imports_only_what_it_may(layer):
    allowed = (layer, *ALLOWED[layer])
    violations = [
        f"{module} imports {imported}"
        for module, imports in GRAPH.items()
        if _layer(module) == layer
        for imported in imports
        if not any(_within(imported, a) for a in allowed)
    ]
    assert not violations, violations


def test_nothing_but_entry_points_imports_apps():
    violations = [f"{m} imports {i}" for m, imports in GRAPH.items() for i in imports
                  if _within(i, "biped.apps") and not _within(m, "biped.apps") and m not in ENTRY_POINTS]
    assert not violations, violations


def test_only_apps_imports_learning():
    violations = [f"{m} imports {i}" for m, imports in GRAPH.items() for i in imports
                  if _within(i, "learning") and not (_within(m, "learning") or _within(m, "biped.apps"))]
    assert not violations, violations


def test_only_viz_imports_matplotlib():
    offenders = []
    for package in ("biped", "reference", "learning"):
        for path in (ROOT / package).rglob("*.py"):
            module = _module_name(path)
            text = path.read_text()
            if ("import matplotlib" in text or "from matplotlib" in text) and not _within(module, "biped.viz"):
                offenders.append(module)
    assert not offenders, offenders


#: Where a robot may be looked up by name or path (``get_robot``): the edges (docs/architecture.md, *Which robot*).
#: Anything else receives the ``Robot`` value. ``module: functions`` (``*``: the whole module).
ROBOT_LOOKUPS = {
    "biped.apps": "*",  # the commands: --robot, a policy's or a run's recorded robot
    "biped.core.robots": "*",  # get_robot itself
    "biped.task.config": {"push_force_scale", "config_from_dict", "_names"},  # the built-in unit; the JSON edge
    "reference.walk.config": {"walk_config"},  # a factory (and the built-in unit of its CoM height)
    "reference.footsteps.config": {"planner_config"},  # a factory
    "reference.generate": {"generate_dataset", "load_or_generate"},  # the dataset factories
    "reference.dataset": {"load_dataset", "__init__"},  # a dataset file's recorded robot
    "biped.eval.policy": {"resolve_policy"},  # a policy file's recorded robot
    "biped.model.checks": "*",  # the built-in robot's own model checks
    "biped.model.stand_gains": {"copy_with_gains"},  # loads the robot it writes with other gains
}


def _robot_lookups(path: Path) -> list[tuple[str, int]]:
    """``(enclosing function, line)`` of every ``get_robot(...)`` call in a file."""
    found = []

    def visit(node: ast.AST, function: str) -> None:
        for child in ast.iter_child_nodes(node):
            name = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else function
            if isinstance(child, ast.Call) and getattr(child.func, "id", None) == "get_robot":
                found.append((function, child.lineno))
            visit(child, name)

    visit(ast.parse(path.read_text()), "<module>")
    return found


def test_a_robot_is_looked_up_only_at_the_edges():
    wrong = []
    for package in ("biped", "reference", "learning"):
        for path in sorted((ROOT / package).rglob("*.py")):
            module = _module_name(path)
            allowed = next((v for k, v in ROBOT_LOOKUPS.items() if _within(module, k)), set())
            wrong += [f"{module}:{line} in {function}()" for function, line in _robot_lookups(path)
                      if allowed != "*" and function not in allowed]
    assert wrong == [], "a robot looked up below the edges (pass the Robot value down): " + ", ".join(wrong)


def test_no_import_cycles():
    # Tarjan's strongly connected components over the module graph; any component of 2+ modules is a cycle
    index, low, stack, on_stack, cycles = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in GRAPH.get(v, ()):
            if w not in GRAPH:
                continue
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
            if len(component) > 1 or v in GRAPH.get(v, ()):
                cycles.append(sorted(component))

    for v in GRAPH:
        if v not in index:
            visit(v)
    assert not cycles, cycles


def test_layer_lookup():
    assert _layer("biped.task.walking") == "biped.task" and _layer("biped.core.io") == "biped.core"
    assert _layer("biped.apps.bench.env") == "biped.apps" and _layer("reference.walk.generator") == "reference"
    assert not any(_within("biped.viz.report", a) for a in ("biped.eval", *ALLOWED["biped.eval"]))


@pytest.mark.skipif(shutil.which("ruff") is None, reason="ruff is in the dev extra")
def test_ruff_clean():
    result = subprocess.run(["ruff", "check", "--output-format", "concise", str(ROOT)],
                            capture_output=True, text=True, check=False, cwd=ROOT)
    assert result.returncode == 0, result.stdout[-3000:]
