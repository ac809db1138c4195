"""The test courses of issue 13 section 3: tight taped arcs, sharp corners of every
angle, and close tape colours side by side.

They live on a floor of their own (``maps/tape_courses.yaml``), so the first six
courses' floor and figures stay as they were; in rows, every course at least 3.5 m
from the next:

- ``arc-Rcm``: a left then a right 90 degree taped arc of radius R (0.4-1.0 m), 4 m
  of straight before, 3 m between and 4 m after; on R = 0.4 m the tape leaves the
  0.58 m wide bird's-eye view for most of each arc.
- ``left-A`` / ``right-A``: a sharp taped corner turning A degrees (45-135), 5 m
  of straight either side; the agent rounds it with the paper's virtual arc.
- ``red-orange``, ``blue-purple``, ``green-teal``: the first tape followed with its
  close-hued partner 0.10 m to its left, the bundle jogging 0.5 m left on 2 m arcs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from .build_test_courses import add_course
from .mapgen import SPACING_M, MapBuilder, V, offset_path

ARC_RADII_M = (0.4, 0.6, 0.8, 1.0)
CORNER_ANGLES_DEG = (45, 60, 120, 135)
CLOSE_PAIRS = (("red", "orange"), ("blue", "purple"), ("green", "teal"))
ARC_ROW_Y_M = 2.0  # [m] the arcs' first straight
LEFT_ROW_Y_M = 8.5  # [m] the left corners' first leg
RIGHT_ROW_Y_M = 20.5  # [m] the right corners' first leg
PAIR_ROW_Y_M = 24.0  # [m] the colour pairs' first straight
LEG_M = 5.0  # [m] each leg of a corner course
FLOOR_M = (46.0, 27.0)  # [m] the floor's width and height

Course = Callable[..., None]


def _name(radius_m: float) -> str:
    return f"arc-{round(radius_m * 100)}cm"


def add_tape_courses(b: MapBuilder, course: Course = add_course) -> None:
    """Add the courses through ``course(b, name, lanes, follow, description)``."""
    for i, r in enumerate(ARC_RADII_M):
        x0 = 2.0 + 11.5 * i
        y0 = ARC_ROW_Y_M
        path = [V(x0, y0), V(x0 + 4.0, y0, r), V(x0 + 4.0, y0 + 3.0, r), V(x0 + 8.0, y0 + 3.0)]
        lane = f"{_name(r)}-red"
        course(
            b,
            _name(r),
            {lane: ("red", path)},
            lane,
            f"a left then a right 90 degree taped arc of radius {r:.1f} m",
        )
    xs = (2.0, 14.0, 26.0, 34.5)
    for side, y0, sign in (("left", LEFT_ROW_Y_M, 1.0), ("right", RIGHT_ROW_Y_M, -1.0)):
        for x0, angle in zip(xs, CORNER_ANGLES_DEG, strict=True):
            a = math.radians(angle)
            corner = V(x0 + LEG_M, y0)
            end = V(x0 + LEG_M * (1.0 + math.cos(a)), y0 + sign * LEG_M * math.sin(a))
            lane = f"{side}-{angle}-red"
            course(
                b,
                f"{side}-{angle}",
                {lane: ("red", [V(x0, y0), corner, end])},
                lane,
                f"a sharp taped {angle} degree {side} corner, {LEG_M:.0f} m before and after",
            )
    for i, (followed, other) in enumerate(CLOSE_PAIRS):
        x0 = 2.0 + 14.0 * i
        y0 = PAIR_ROW_Y_M
        jog = [V(x0, y0), V(x0 + 3.5, y0, 2.0), V(x0 + 5.5, y0 + 0.5, 2.0), V(x0 + 10.0, y0 + 0.5)]
        name = f"{followed}-{other}"
        course(
            b,
            name,
            {
                f"{name}-{followed}": (followed, jog),
                f"{name}-{other}": (other, offset_path(jog, SPACING_M)),
            },
            f"{name}-{followed}",
            f"follow {followed} with {other} tape 0.10 m to its left; the pair jogs 0.5 m left",
        )


def build() -> dict[str, Any]:
    # 30 stations and their corners need more tags than DICT_4X4_50 has
    b = MapBuilder(
        "TowFleet tape courses", size_m=FLOOR_M, seed=13, fiducial_dictionary="DICT_4X4_100"
    )
    add_tape_courses(b)
    return b.build()
