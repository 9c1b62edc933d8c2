"""The package's structure: layers that import only downwards, no import cycle, and modules and functions of a
readable size. Imports inside functions count: a lazy import is still a dependency."""

import ast
import sys
from pathlib import Path

import pytest

import auv_mujoco

ROOT = Path(__file__).resolve().parents[1]
# The package map of pyproject.toml: module prefix -> folder.
FOLDERS = {"auv_mujoco.models": "models", "auv_mujoco.tasks": "tasks", "auv_mujoco.train": "train",
           "auv_mujoco.experiments": "experiments", "auv_mujoco": "auv_mujoco"}
# Lowest first; a module may import only from its own layer or lower ones. Command-line modules (``*.cli``) form
# the top layer wherever they live, and so do ``__main__`` modules.
LAYERS = [
    # auv_mujoco.references: the literal MSS / UUV Simulator transcriptions import nothing of the package
    ("models", ("auv_mujoco.models", "auv_mujoco.vehicles", "auv_mujoco.meshes", "auv_mujoco.mesh_geometry",
                "auv_mujoco.outputs", "auv_mujoco.references")),
    ("hydro/sensors", ("auv_mujoco.hydro", "auv_mujoco.sensors", "auv_mujoco.validation")),
    ("tasks", ("auv_mujoco.tasks", "auv_mujoco.registration")),
    ("train", ("auv_mujoco.train", "auv_mujoco.policies")),
    ("render/experiments", ("auv_mujoco.render", "auv_mujoco.experiments")),
    ("cli", ("auv_mujoco.cli",)),
]


def _modules() -> dict[str, Path]:
    out = {}
    for prefix, folder in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            name = ".".join([prefix, *parts]) if parts else prefix
            out.setdefault(name, path)
    return out


MODULES = _modules()


def _layer(module: str) -> int:
    if module.endswith((".cli", ".__main__")) or ".cli." in module:
        return len(LAYERS) - 1
    best = None
    for i, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and (best is None or len(p) > best[1]):
                best = (i, len(p))
    if best is None:
        raise AssertionError(f"module {module} is in no layer: add it to LAYERS")
    return best[0]


def _imports(module: str, path: Path) -> set[str]:
    """Package modules ``module`` imports (at any depth of its code)."""
    tree = ast.parse(path.read_text())
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the package, up level - 1 steps
                parts = package.split(".")
                base = ".".join(parts[:len(parts) - node.level + 1] + ([base] if base else []))
            names = [f"{base}.{a.name}" for a in node.names] + [base]
        else:
            continue
        for name in names:
            while name and name not in MODULES:
                name = name.rpartition(".")[0]
            # a submodule's import of its own package (Python imports that first anyway) is no dependency
            if name and name != module and not module.startswith(name + "."):
                found.add(name)
    return found


GRAPH = {m: _imports(m, p) for m, p in MODULES.items() if m != "auv_mujoco"}


def test_no_module_imports_from_a_higher_layer():
    bad = [f"{m} ({LAYERS[_layer(m)][0]}) imports {d} ({LAYERS[_layer(d)][0]})"
           for m, deps in sorted(GRAPH.items()) for d in sorted(deps) if _layer(d) > _layer(m)]
    assert not bad, "\n".join(bad)


def test_no_import_cycle():
    state, stack, cycles = {}, [], []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for d in sorted(GRAPH.get(m, ())):
            if state.get(d) == "open":
                cycles.append(" -> ".join(stack[stack.index(d):] + [d]))
            elif d not in state:
                visit(d)
        stack.pop()
        state[m] = "done"

    for m in sorted(GRAPH):
        if m not in state:
            visit(m)
    assert not cycles, "\n".join(cycles)


def _lengths(path: Path):
    tree = ast.parse(path.read_text())
    return [(n.name, n.end_lineno - n.lineno + 1) for n in ast.walk(tree)
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]


@pytest.mark.parametrize("module", sorted(MODULES))
def test_modules_stay_readable(module):
    """No module over 300 lines; no function over 60 lines in the training layer."""
    path = MODULES[module]
    assert len(path.read_text().splitlines()) <= 300, f"{path} has {len(path.read_text().splitlines())} lines"
    if module.startswith("auv_mujoco.train"):
        long = [(name, n) for name, n in _lengths(path) if n > 60]
        assert not long, f"{path}: functions over 60 lines: {long}"


def test_the_layer_map_covers_the_package():
    """Every module has a layer (the package's own ``__init__``, its public entry point, stands apart: every
    submodule imports it first)."""
    assert sys.modules["auv_mujoco"] is auv_mujoco and len(MODULES) > 80
    for m in MODULES:
        if m != "auv_mujoco":
            _layer(m)
