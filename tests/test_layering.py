"""The package dependency rule: toolkit <- loaders <- scene_gen, training; loaders converts without torch."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = {
    "toolkit": {"loaders", "scene_gen", "training"},
    "loaders": {"scene_gen", "training"},
    "scene_gen": {"training"},
    "training": {"scene_gen"},
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_no_import_against_the_dependency_direction(package):
    offenders = []
    for path in sorted((ROOT / package).rglob("*.py")):
        bad = _imports(path) & FORBIDDEN[package]
        if bad:
            offenders.append(f"{path.relative_to(ROOT)} imports {sorted(bad)}")
    assert not offenders, offenders


def test_loaders_and_cli_core_do_not_pull_in_torch():
    code = "import sys, loaders.toscene, toolkit.cli.main, toolkit.contracts; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"


def _module_graph(package: str) -> dict[str, set[str]]:
    """module -> modules of `package` it imports (at any depth in the file: function-level imports count)."""
    graph: dict[str, set[str]] = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        name = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        out: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                out |= {a.name for a in node.names if a.name.split(".")[0] == package}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module \
                    and node.module.split(".")[0] == package:
                out.add(node.module)
                out |= {f"{node.module}.{a.name}" for a in node.names}
        graph[name] = out
    return {m: {d for d in deps if d in graph and d != m} for m, deps in graph.items()}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every import cycle found by depth-first search (each as the list of modules around it)."""
    found, state, stack = [], {}, []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == 1:
                found.append(stack[stack.index(d):] + [d])
            elif d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)
    return found


def test_cycle_finder_finds_a_planted_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == [["a", "b", "c", "a"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_toolkit_has_no_import_circle():
    # package __init__ modules re-exporting their children are not circles of behaviour: leave them out
    graph = {m: d for m, d in _module_graph("toolkit").items() if m.count(".") > 0}
    graph = {m: {d for d in deps if d in graph} for m, deps in graph.items()}
    assert _cycles(graph) == []


def test_toolkit_holds_no_grasp_or_physics_code():
    """The shared core is small: grasp planning and MuJoCo validation live in scene_gen.grasping."""
    assert not (ROOT / "toolkit" / "grasp").exists()
    heavy = {"mujoco", "fcl", "coacd"}  # (open3d: `info` imports it to report CUDA)
    offenders = [f"{p.relative_to(ROOT)} imports {sorted(_imports(p) & heavy)}"
                 for p in sorted((ROOT / "toolkit").rglob("*.py")) if _imports(p) & heavy]
    assert not offenders, offenders
