"""Fixtures for the map-format tests: the shipped maps, a tiny valid map, the map builders."""

from __future__ import annotations

import copy
import importlib
import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest
import yaml

from protocol.hospital_map import HospitalMap, load_map

REPO_ROOT = Path(__file__).resolve().parents[2]
DEMO_MAP = REPO_ROOT / "maps" / "demo_hospital.yaml"
COURSES_MAP = REPO_ROOT / "maps" / "test_courses.yaml"
MAP_TOOLS_DIR = REPO_ROOT / "maps" / "tools"

TINY_MAP: dict[str, Any] = {
    "format_version": 1,
    "name": "tiny",
    "floor": {"size_m": [10.0, 6.0]},
    "lanes": [
        {
            "id": "red-main",
            "color": "red",
            "rgb": [200, 30, 40],
            "path": [[1.0, 3.0], {"x": 5.0, "y": 3.0, "arc_radius_m": 1.0}, [5.0, 5.5]],
        },
        {
            "id": "yellow-main",
            "color": "yellow",
            "rgb": [235, 185, 20],
            "path": [[1.0, 2.9], [9.0, 2.9]],
        },
    ],
    "stations": [
        {
            "name": "a",
            "kind": "pickup",
            "lane": "red-main",
            "pose": {"x": 2.0, "y": 3.0, "yaw_rad": 0.0},
        }
    ],
    "fiducials": [{"id": 0, "x": 2.5, "y": 3.3}],
}


@pytest.fixture(scope="session")
def demo_map() -> HospitalMap:
    return load_map(DEMO_MAP)


@pytest.fixture(scope="session")
def course_map() -> HospitalMap:
    return load_map(COURSES_MAP)


@pytest.fixture
def tiny_map() -> dict[str, Any]:
    """A fresh copy of a small valid map document that a test may break."""
    return copy.deepcopy(TINY_MAP)


@pytest.fixture
def write_map(tmp_path: Path) -> Callable[[Any], Path]:
    """Write a map document as YAML into the test's temporary folder."""

    def write(document: Any, name: str = "map.yaml") -> Path:
        path = tmp_path / name
        path.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
        return path

    return write


@pytest.fixture(scope="session")
def map_tools() -> Callable[[str], ModuleType]:
    """Import a module of ``maps/tools`` (a package run as ``python -m maps.tools``)
    by its file location, under a private name, without touching ``sys.path``."""
    package = "towfleet_map_tools"
    if package not in sys.modules:
        spec = importlib.util.spec_from_file_location(
            package, MAP_TOOLS_DIR / "__init__.py", submodule_search_locations=[str(MAP_TOOLS_DIR)]
        )
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[package] = module
        spec.loader.exec_module(module)
    return lambda name: importlib.import_module(f"{package}.{name}")
