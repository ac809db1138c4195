"""Robot, wheelchair and wall geometry for the 3D scene, as plain boxes and cylinders.

Pure functions from the shared descriptions (``protocol.robot``, ``protocol.hospital_map``)
to lists of primitives placed in their parent frame; ``web.scene`` turns them into
viser nodes. Frames follow DESIGN.md: the robot frame R has x forward (the towing
direction), y left, z up; the wheelchair frame W has its origin mid main axle, x
toward the casters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.geometry import FloatArray, Pose2D
from protocol.hospital_map import Wall
from protocol.robot import CameraSpec, DockSpec, MecanumSpec, WheelchairModel

RGB = tuple[int, int, int]
Quat = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]

IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)
# Rotates a z-axis cylinder so its axis lies along y (a wheel on a lateral axle).
AXLE_ALONG_Y: Quat = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)

WALL_HEIGHT_M = 1.2  # [m] walls are drawn waist-high so robots behind them stay visible
WALL_RGB: RGB = (196, 199, 206)
WHEEL_RGB: RGB = (55, 55, 60)
CHAIR_FRAME_RGB: RGB = (70, 80, 95)
CHAIR_SEAT_RGB: RGB = (35, 95, 160)


@dataclass(frozen=True, slots=True)
class BoxPart:
    name: str
    dimensions_m: Vec3
    position_m: Vec3
    rgb: RGB
    wxyz: Quat = IDENTITY


@dataclass(frozen=True, slots=True)
class CylinderPart:
    """A cylinder whose axis is local z before ``wxyz`` is applied, drawn as a prism
    of ``sides`` faces (a wheel 0.05 m across looks round with 8)."""

    name: str
    radius_m: float
    height_m: float
    position_m: Vec3
    rgb: RGB
    wxyz: Quat = IDENTITY
    sides: int = 8


Part = BoxPart | CylinderPart


def yaw_quat(yaw_rad: float) -> Quat:
    """The unit quaternion (w, x, y, z) of a rotation by yaw about +z."""
    return (math.cos(yaw_rad / 2.0), 0.0, 0.0, math.sin(yaw_rad / 2.0))


def robot_parts(drive: MecanumSpec, camera: CameraSpec, *, body_rgb: RGB) -> list[Part]:
    """Deck, four mecanum wheels (1 FL, 2 FR, 3 RL, 4 RR), the camera mast, the
    docking ramp at the rear; all in R."""
    r_w = drive.wheel_radius_m
    deck_h = 0.12
    parts: list[Part] = [
        BoxPart(
            "body",
            (drive.body_length_m, drive.body_width_m, deck_h),
            (0.0, 0.0, r_w + deck_h / 2),
            body_rgb,
        ),
        BoxPart(
            "ramp",
            (0.10, drive.body_width_m * 0.7, 0.02),
            (-drive.body_length_m / 2 - 0.04, 0.0, 0.02),
            (120, 120, 120),
        ),
        BoxPart(
            "mast",
            (0.04, 0.04, camera.mount_z_m - r_w - deck_h),
            (camera.mount_x_m - 0.03, 0.0, (camera.mount_z_m + r_w + deck_h) / 2),
            (60, 60, 60),
        ),
        BoxPart(
            "camera", (0.03, 0.09, 0.03), (camera.mount_x_m, 0.0, camera.mount_z_m), (20, 20, 20)
        ),
    ]
    corners = {1: (1, 1), 2: (1, -1), 3: (-1, 1), 4: (-1, -1)}
    for number, (sx, sy) in corners.items():
        parts.append(
            CylinderPart(
                f"wheel_{number}",
                r_w,
                0.05,
                (sx * drive.half_wheelbase_m, sy * drive.half_track_m, r_w),
                WHEEL_RGB,
                AXLE_ALONG_Y,
            )
        )
    return parts


def wheelchair_parts(model: WheelchairModel) -> list[Part]:
    """Main wheels, casters, seat and backrest of a manual wheelchair, in W."""
    r_main = model.main_wheel_radius_m
    r_c = model.caster_radius_m
    seat_z = max(0.45, r_main + 0.1)
    seat_len = max(0.3, model.caster_offset_m)
    parts: list[Part] = [
        BoxPart(
            "seat",
            (seat_len, model.seat_width_m, 0.05),
            (seat_len / 2, 0.0, seat_z),
            CHAIR_SEAT_RGB,
        ),
        BoxPart(
            "backrest",
            (0.04, model.seat_width_m, 0.45),
            (-0.04, 0.0, seat_z + 0.25),
            CHAIR_SEAT_RGB,
        ),
    ]
    for side, sy in (("left", 1), ("right", -1)):
        parts.append(
            CylinderPart(
                f"wheel_{side}",
                r_main,
                0.03,
                (0.0, sy * model.main_wheel_track_m / 2, r_main),
                WHEEL_RGB,
                AXLE_ALONG_Y,
                sides=12,  # 0.6 m across: 8 sides look square from close by
            )
        )
        parts.append(
            CylinderPart(
                f"caster_{side}",
                r_c,
                0.03,
                (model.caster_offset_m, sy * model.caster_spacing_m / 2, r_c),
                WHEEL_RGB,
                AXLE_ALONG_Y,
            )
        )
        parts.append(
            BoxPart(
                f"strut_{side}",
                (0.03, 0.03, seat_z - r_c),
                (model.caster_offset_m, sy * model.caster_spacing_m / 2, (seat_z + r_c) / 2),
                CHAIR_FRAME_RGB,
            )
        )
    return parts


def chair_in_robot(model: WheelchairModel) -> Pose2D:
    """``R_T_W`` when docked: R is parallel to W with its centre at (l_v, 0) in W,
    so W sits at (-l_v, 0) in R (DESIGN.md, "Wheelchair frame W")."""
    return Pose2D(-model.l_v_m, 0.0, 0.0)


def chair_waiting_at(station_pose: Pose2D, model: WheelchairModel) -> Pose2D:
    """``G_T_W`` of a chair parked for pickup: where it will be once the robot docks
    at the station pose, ``G_T_R * R_T_W``."""
    return station_pose.compose(chair_in_robot(model))


def fits_expander(model: WheelchairModel, dock: DockSpec) -> bool:
    """Whether the Expander's pads can reach this chair's casters (paper Sec. 2.2.2):
    the casters must sit no wider apart than the pads' span at the end of travel.
    (The pads press the casters' inner faces, a tyre width closer; this test leaves
    that margin to the agent.)"""
    return model.caster_spacing_m <= dock.expander_max_span_m


def wall_boxes(wall: Wall, index: int, *, height_m: float = WALL_HEIGHT_M) -> list[BoxPart]:
    """One box per wall segment, lengthened by the thickness so corners close."""
    pts = np.asarray(wall.points, dtype=np.float64)
    boxes = []
    for j in range(len(pts) - 1):
        a, b = pts[j], pts[j + 1]
        length_m = float(np.linalg.norm(b - a))
        if length_m < 1e-6:
            continue
        mid = (a + b) / 2
        yaw = math.atan2(b[1] - a[1], b[0] - a[0])
        boxes.append(
            BoxPart(
                f"wall_{index}_{j}",
                (length_m + wall.thickness_m, wall.thickness_m, height_m),
                (float(mid[0]), float(mid[1]), height_m / 2),
                WALL_RGB,
                yaw_quat(yaw),
            )
        )
    return boxes


def polyline_segments(points: FloatArray, z_m: float) -> FloatArray:
    """(N, 2) points -> (N-1, 2, 3) line segments at height ``z_m``."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        return np.zeros((0, 2, 3))
    xyz = np.column_stack([pts, np.full(len(pts), z_m)])
    return np.stack([xyz[:-1], xyz[1:]], axis=1)


def simplified(points: FloatArray, tolerance_m: float) -> np.ndarray:
    """Indices of the points a polyline keeps when every dropped point lies within
    ``tolerance_m`` of the segment between its kept neighbours (Ramer-Douglas-Peucker,
    distance to the segment, so a path that doubles back keeps its turn). The ends
    are always kept. Fewer segments are fewer vertices for every browser to draw."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n = len(pts)
    keep = np.zeros(n, dtype=bool)
    keep[[0, -1] if n else []] = True
    stack = [(0, n - 1)] if n > 2 else []
    while stack:
        i, j = stack.pop()
        a, ab = pts[i], pts[j] - pts[i]
        rel = pts[i + 1 : j] - a
        length2 = float(ab @ ab)
        t = np.clip(rel @ ab / length2, 0.0, 1.0) if length2 > 1e-18 else np.zeros(len(rel))
        dist = np.linalg.norm(rel - t[:, None] * ab, axis=1)
        k = int(np.argmax(dist))
        if dist[k] > tolerance_m:
            m = i + 1 + k
            keep[m] = True
            stack.extend(span for span in ((i, m), (m, j)) if span[1] - span[0] > 1)
    return np.nonzero(keep)[0]
