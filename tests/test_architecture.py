"""The layers are a contract a tool checks, and the contract bites.

``make lint`` runs ``lint-imports`` with the contracts of pyproject.toml. These
tests prove the contract is kept on the tree as it is, that it fails on a
deliberately forbidden import (in a copy of the tree, so the real one is never
touched), and that no module imports itself through others.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

REPO = Path(__file__).resolve().parents[1]
ROOT_PACKAGES = (
    "protocol",
    "maps",
    "routing",
    "robot_agent",
    "sim",
    "server",
    "web",
    "harness",
    "cli",
)
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


def _lint_imports(tree: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(tree)}  # the tree's packages, not the installed ones
    return subprocess.run(
        [str(LINT_IMPORTS), "--config", str(tree / "pyproject.toml"), "--no-cache"],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


@pytest.fixture(scope="module")
def tree_copy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The project's packages and pyproject.toml, copied."""
    tree = tmp_path_factory.mktemp("tree")
    shutil.copy(REPO / "pyproject.toml", tree / "pyproject.toml")
    ignore = shutil.ignore_patterns("__pycache__", "*.yaml")
    for package in ROOT_PACKAGES:
        shutil.copytree(REPO / package, tree / package, ignore=ignore)
    return tree


def test_the_tree_keeps_its_layer_contracts() -> None:
    done = _lint_imports(REPO)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "2 kept, 0 broken" in done.stdout


@pytest.mark.parametrize(
    ("module", "forbidden", "contract"),
    [
        ("robot_agent/lane_follower.py", "sim.world", "layers"),
        ("server/app.py", "robot_agent.agent", "layers"),
        ("protocol/geometry.py", "routing.planner", "layers"),
        ("sim/camera.py", "robot_agent.vision.pipeline", "layers"),
        (
            "robot_agent/hardware.py",
            "maps",
            "the ports the simulator implements need only protocol",
        ),
    ],
)
def test_a_forbidden_import_breaks_the_contract(
    tree_copy: Path, module: str, forbidden: str, contract: str
) -> None:
    path = tree_copy / module
    original = path.read_text(encoding="utf-8")
    path.write_text(original + f"\nimport {forbidden}  # forbidden on purpose\n", encoding="utf-8")
    try:
        done = _lint_imports(tree_copy)
    finally:
        path.write_text(original, encoding="utf-8")
    importer = module.removesuffix(".py").replace("/", ".")
    assert done.returncode == 1, done.stdout
    assert f"{importer} -> {forbidden}" in done.stdout
    assert "BROKEN" in done.stdout and contract in done.stdout


def test_the_simulator_may_implement_the_agents_ports_only(tree_copy: Path) -> None:
    """sim reaches the agent only through its ports: the hardware and the frame source."""
    done = _lint_imports(tree_copy)
    assert done.returncode == 0, done.stdout
    imports = grimp.build_graph(*ROOT_PACKAGES)
    crossing = {
        (a, b)
        for a in imports.find_descendants("sim") | {"sim"}
        for b in imports.find_modules_directly_imported_by(a)
        if b.startswith("robot_agent")
    }
    ports = {"robot_agent.hardware", "robot_agent.perception.frame_source"}
    assert crossing and {b for _, b in crossing} <= ports


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(edges[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    top = stack.pop()
                    on_stack.discard(top)
                    component.append(top)
                    if top == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def test_the_cycle_finder_finds_a_cycle() -> None:
    edges = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(edges) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_module_imports_itself_through_others() -> None:
    """Late imports and TYPE_CHECKING blocks count: grimp reads every import statement."""
    imports = grimp.build_graph(*ROOT_PACKAGES)
    modules = set(imports.modules)
    edges = {m: imports.find_modules_directly_imported_by(m) & modules for m in modules}
    assert _cycles(edges) == []
