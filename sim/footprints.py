"""What stands on the floor: footprints (oriented rectangles and circles) with heights.

Every robot, chair, person and parked object on the shared floor is a ``Footprint``:
a rectangle of half extents (a, b) about its centre at yaw psi, or a circle of
radius r, standing from ``z0_m`` to ``z1_m`` above the floor, moving at (vx, vy).
Two footprints touch when they overlap (the separating-axis test for two
rectangles: no gap along any of their four edge normals); their clearance is the
distance between the shapes, which for two convex polygons is attained at a vertex
of one against the other. The contact monitor (``sim.contacts``), the depth camera
(``sim.depth``) and the colour camera (``sim.render.solids``) read the same
footprints, so what a robot collides with is what it could have seen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from protocol.geometry import FloatArray
from protocol.robot import MecanumSpec, WheelchairModel

BodyKind = Literal["robot", "chair", "person", "bed", "cart"]
ROBOT_HEIGHT_M = 0.45  # [m] the platform's top deck
CHAIR_FOOTREST_M = 0.10  # [m] footrests reach this far ahead of the caster axles
CHAIR_BACK_M = 0.05  # [m] the push handles reach this far behind the main wheels' rim
CHAIR_HEIGHT_M = 1.0  # [m] to the push handles
PERSON_RADIUS_M = 0.3  # [m] a walking adult's footprint with swinging arms
PERSON_HEIGHT_M = 1.7  # [m]


@dataclass(frozen=True, slots=True)
class Footprint:
    """One body on the floor: a rectangle (``radius_m`` 0) or a circle (``radius_m`` > 0).

    ``owner``: the robot a chair belongs to (its ride) or the robot itself; bodies of
    one owner never collide with each other (a robot and the chair on its deck)."""

    body_id: str
    kind: BodyKind
    x_m: float
    y_m: float
    yaw_rad: float = 0.0
    half_x_m: float = 0.0
    half_y_m: float = 0.0
    radius_m: float = 0.0
    z0_m: float = 0.0
    z1_m: float = 1.0
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    owner: str = ""
    bound_m: float = 0.0  # radius of the circle about the centre holding it (set on creation)

    def __post_init__(self) -> None:
        if self.bound_m <= 0.0:
            bound = (
                self.radius_m if self.radius_m > 0.0 else math.hypot(self.half_x_m, self.half_y_m)
            )
            object.__setattr__(self, "bound_m", bound)

    @property
    def is_circle(self) -> bool:
        return self.radius_m > 0.0

    @property
    def speed_mps(self) -> float:
        return math.hypot(self.vx_mps, self.vy_mps)

    def corners(self) -> FloatArray:
        """(4, 2) rectangle corners in G, counter-clockwise (a circle: its bounding box)."""
        hx, hy = (
            (self.radius_m, self.radius_m) if self.is_circle else (self.half_x_m, self.half_y_m)
        )
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.array([self.x_m, self.y_m])

    def outline(self, sides: int = 10) -> FloatArray:
        """(K, 2) polygon in G: the rectangle's corners, or a circle as a regular polygon."""
        if not self.is_circle:
            return self.corners()
        a = np.arange(sides) * (2.0 * math.pi / sides)
        return np.column_stack(
            [self.x_m + self.radius_m * np.cos(a), self.y_m + self.radius_m * np.sin(a)]
        )


def robot_footprint(
    robot_id: str, drive: MecanumSpec, pose: tuple[float, float, float], v: tuple[float, float]
) -> Footprint:
    x, y, yaw = pose
    return Footprint(
        robot_id,
        "robot",
        x,
        y,
        yaw,
        drive.body_length_m / 2.0,
        drive.body_width_m / 2.0,
        z1_m=ROBOT_HEIGHT_M,
        vx_mps=v[0],
        vy_mps=v[1],
        owner=robot_id,
    )


def chair_footprint(
    chair_id: str,
    model: WheelchairModel,
    pose_w: tuple[float, float, float],
    v: tuple[float, float] = (0.0, 0.0),
    *,
    owner: str = "",
) -> Footprint:
    """The chair from behind its main wheels to its footrests, as wide as the wheels."""
    x, y, yaw = pose_w
    back = -(model.main_wheel_radius_m + CHAIR_BACK_M)
    front = model.caster_offset_m + model.caster_radius_m + CHAIR_FOOTREST_M
    mid, half_x = (front + back) / 2.0, (front - back) / 2.0
    half_y = model.main_wheel_track_m / 2.0 + 0.03
    return Footprint(
        chair_id,
        "chair",
        x + math.cos(yaw) * mid,
        y + math.sin(yaw) * mid,
        yaw,
        half_x,
        half_y,
        z1_m=CHAIR_HEIGHT_M,
        vx_mps=v[0],
        vy_mps=v[1],
        owner=owner,
    )


def _corner_list(f: Footprint) -> list[tuple[float, float]]:
    c, s = math.cos(f.yaw_rad), math.sin(f.yaw_rad)
    hx, hy = f.half_x_m, f.half_y_m
    return [
        (f.x_m + c * px - s * py, f.y_m + s * px + c * py)
        for px, py in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))
    ]


def _point_box_distance(px: float, py: float, box: Footprint) -> float:
    """Distance from a point to the rectangle ``box`` (0 inside)."""
    c, s = math.cos(box.yaw_rad), math.sin(box.yaw_rad)
    dx, dy = px - box.x_m, py - box.y_m
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    return math.hypot(max(abs(lx) - box.half_x_m, 0.0), max(abs(ly) - box.half_y_m, 0.0))


def _boxes_overlap(
    a: Footprint, b: Footprint, ca: list[tuple[float, float]], cb: list[tuple[float, float]]
) -> bool:
    """Separating axes: the rectangles overlap unless one edge normal separates them."""
    for yaw in (a.yaw_rad, b.yaw_rad):
        for ux, uy in ((math.cos(yaw), math.sin(yaw)), (-math.sin(yaw), math.cos(yaw))):
            pa = [x * ux + y * uy for x, y in ca]
            pb = [x * ux + y * uy for x, y in cb]
            if max(pa) < min(pb) or max(pb) < min(pa):
                return False
    return True


def clearance_m(a: Footprint, b: Footprint) -> float:
    """Distance between the two shapes; 0 when they touch or overlap (pure Python: the
    contact monitor calls it for every close pair at every step)."""
    if a.is_circle and b.is_circle:
        return max(0.0, math.hypot(a.x_m - b.x_m, a.y_m - b.y_m) - a.radius_m - b.radius_m)
    if a.is_circle or b.is_circle:
        circle, box = (a, b) if a.is_circle else (b, a)
        return max(0.0, _point_box_distance(circle.x_m, circle.y_m, box) - circle.radius_m)
    ca, cb = _corner_list(a), _corner_list(b)
    if _boxes_overlap(a, b, ca, cb):
        return 0.0
    return min(
        min(_point_box_distance(x, y, b) for x, y in ca),
        min(_point_box_distance(x, y, a) for x, y in cb),
    )


def overlaps(a: Footprint, b: Footprint) -> bool:
    return clearance_m(a, b) <= 0.0
