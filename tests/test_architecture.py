"""The import rules of the package's parts (prosthetic_grasp/experiments/__init__.py states them)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "prosthetic_grasp"
SHARED = "experiments.shared"

_TRAINING = {"agent", "env", "expert", "system_info", SHARED, "experiments.datasets", "experiments.training"}
ALLOWED: dict[str, set[str]] = {
    "env": {"env"},
    "expert": {"env", "expert"},
    "agent": {"agent"},
    "runtime": {"runtime"},
    "tasks": {"env", "tasks"},  # the benchmark's registry: what a task is, built from env's options
    "system_info": {"env"},
    SHARED: {"env", "expert", SHARED},
    "experiments.datasets": {"env", "expert", SHARED, "experiments.datasets"},
    "experiments.training": _TRAINING,
    # runtime and tasks: the benchmark's scorer runs exported controllers on the registered tasks
    "experiments.studies": _TRAINING | {"experiments.studies", "runtime", "tasks"},
    "experiments.deployment": {"agent", "runtime", SHARED, "experiments.training", "experiments.deployment"},
    "cli": {"agent", "env", "expert", "runtime", "system_info", "tasks", "cli", SHARED, "experiments.datasets",
            "experiments.training", "experiments.studies", "experiments.deployment"},  # the top: it wires the parts
}


def part(module: str) -> str:
    """The part a dotted module name (below prosthetic_grasp) belongs to."""
    names = module.split(".")
    if names == [""] or names[0] in ("__init__", ""):
        return "root"
    if names[0] == "experiments":
        if len(names) > 2 or (len(names) == 2 and names[1] in ("training", "studies", "deployment", "datasets")):
            return "experiments." + names[1]
        return SHARED
    return names[0]


def imported_parts(path: Path) -> set[tuple[str, int]]:
    """(part, line) of each prosthetic_grasp module the file imports, at any depth (lazy imports too)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module == "prosthetic_grasp":  # a part, or the root's names
            names = [f"prosthetic_grasp.{a.name}" if (PACKAGE / a.name).exists() or (PACKAGE / f"{a.name}.py").exists()
                     else "prosthetic_grasp" for a in node.names]  # fmt: skip
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        else:
            continue
        for name in names:
            if name == "prosthetic_grasp" or name.startswith("prosthetic_grasp."):
                found.add((part(name.removeprefix("prosthetic_grasp").lstrip(".")), node.lineno))
    return found


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p.parent != PACKAGE or p.name in ("runtime.py", "system_info.py"))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_each_part_imports_only_what_its_rules_allow(path: Path):
    own = part(".".join(path.relative_to(PACKAGE).with_suffix("").parts))
    assert own in ALLOWED, f"{path} belongs to no part with import rules"
    allowed = ALLOWED[own] | {"root"}  # the package's __init__ (version, environment id) imports no part
    wrong = sorted((p, line) for p, line in imported_parts(path) if p not in allowed)
    assert not wrong, f"{path.relative_to(PACKAGE)} ({own}) imports {wrong}"


def test_the_controller_runtime_needs_no_torch():
    tree = ast.parse((PACKAGE / "runtime.py").read_text())
    modules = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    modules |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert not {m for m in modules if m.split(".")[0] in ("torch", "mujoco", "gymnasium")}


def _module_file(dotted: str) -> str | None:
    """The file of a package module (`env.hands` -> env/hands.py, `env` -> env/__init__.py), None if none."""
    rel = dotted.replace(".", "/")
    for candidate in (f"{rel}.py", f"{rel}/__init__.py"):
        if (PACKAGE / candidate).exists():
            return candidate
    return None


def _module_imports(path: Path) -> set[str]:
    """The package modules a file imports, at any depth (`from PACKAGE import module` names the module)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            dotted = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            dotted = [f"{node.module}.{a.name}" if _module_file(f"{node.module}.{a.name}".removeprefix(
                "prosthetic_grasp.")) else node.module for a in node.names]  # fmt: skip
        else:
            continue
        for name in dotted:
            if name.startswith("prosthetic_grasp."):
                file = _module_file(name.removeprefix("prosthetic_grasp."))
                if file:
                    found.add(file)
    return found


def test_no_module_imports_itself_through_others():
    graph = {str(p.relative_to(PACKAGE)): _module_imports(p) for p in PACKAGE.rglob("*.py")}
    cycles = []
    for start in graph:  # a path back to `start` along the imports, if any
        stack, seen = [(start, [start])], set()
        while stack:
            node, path = stack.pop()
            for nxt in graph.get(node, ()):
                if nxt == start:
                    cycles.append(" -> ".join([*path, start]))
                elif nxt not in seen:
                    seen.add(nxt)
                    stack.append((nxt, [*path, nxt]))
    assert not cycles, cycles[0]
