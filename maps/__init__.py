"""The hospital maps TowFleet ships; ``maps.tools`` holds the builders that write them."""

from __future__ import annotations

from pathlib import Path

MAPS_DIR = Path(__file__).resolve().parent
DEMO_HOSPITAL = MAPS_DIR / "demo_hospital.yaml"  # 50 x 34 m, 5 colours, 30 stations
TEST_COURSES = MAPS_DIR / "test_courses.yaml"  # the tracing courses of bench tracking
TAPE_COURSES = MAPS_DIR / "tape_courses.yaml"  # issue 13's arcs, corners and close colours
