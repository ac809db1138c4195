"""Robot and wheelchair parts merged into one vertex-coloured mesh per model.

A software rasteriser (a browser without a GPU) pays for every scene node it
draws; a robot of a dozen primitives is a dozen draw calls. ``web.parts``
describes the primitives; this module turns a list of them into one triangle
mesh, each vertex carrying its part's colour, with few vertices: a box is 8,
a wheel an 8-sided prism of 16. ``web.glb`` encodes the result for viser.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from protocol.robot import CameraSpec, MecanumSpec, WheelchairModel
from web.parts import RGB, BoxPart, CylinderPart, Part, Quat, robot_parts, wheelchair_parts

HALO_RADIUS_M = 0.7  # [m] the disc under every robot that keeps it findable from afar
HALO_SIDES = 16
MODE_LIGHT_M = (0.14, 0.14, 0.03)  # [m] the mode light's box on top of the deck
HEADING_RGB: RGB = (255, 255, 255)


@dataclass(frozen=True, slots=True, eq=False)
class ColouredMesh:
    """Triangles wound counter-clockwise seen from outside (front faces)."""

    vertices_m: np.ndarray  # (V, 3) float32, in the parent frame [m]
    faces: np.ndarray  # (F, 3) uint32 vertex indices
    rgb: np.ndarray  # (V, 3) uint8, sRGB


def quat_matrix(wxyz: Quat) -> np.ndarray:
    """The 3x3 rotation of a unit quaternion (w, x, y, z)."""
    w, x, y, z = wxyz
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def unit_prism(sides: int, *, phase_rad: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, faces) of a prism around +z: a ring of ``sides`` vertices of radius 1
    at z = -1/2 (indices 0..n-1), the same ring at z = +1/2 (n..2n-1); the sides as
    quads of two triangles, the caps as fans."""
    n = sides
    angle = phase_rad + 2 * math.pi * np.arange(n) / n
    ring = np.column_stack([np.cos(angle), np.sin(angle)])
    vertices = np.vstack([np.column_stack([ring, np.full(n, z)]) for z in (-0.5, 0.5)])
    i = np.arange(n)
    j = (i + 1) % n
    walls = np.vstack([np.column_stack([i, j, j + n]), np.column_stack([i, j + n, i + n])])
    k = np.arange(1, n - 1)
    top = np.column_stack([np.full(n - 2, n), k + n, k + 1 + n])
    bottom = np.column_stack([np.zeros(n - 2, dtype=int), k + 1, k])
    return vertices, np.vstack([walls, top, bottom])


def _placed(vertices: np.ndarray, faces: np.ndarray, scale: np.ndarray, part: Part) -> ColouredMesh:
    """Scale a unit shape, rotate it by the part's ``wxyz`` and move it to its position."""
    world = (vertices * scale) @ quat_matrix(part.wxyz).T + np.asarray(part.position_m)
    rgb = np.tile(np.asarray(part.rgb, dtype=np.uint8), (len(vertices), 1))
    return ColouredMesh(world.astype(np.float32), faces.astype(np.uint32), rgb)


def part_mesh(part: Part) -> ColouredMesh:
    """A box as a square prism (8 vertices), a cylinder as a prism of ``part.sides``."""
    if isinstance(part, BoxPart):
        vertices, faces = unit_prism(4, phase_rad=math.pi / 4)
        # the square's corners sit at (+-1/sqrt 2, +-1/sqrt 2): scaled to +-length/2, +-width/2
        length_m, width_m, height_m = part.dimensions_m
        scale = np.array([length_m / math.sqrt(2), width_m / math.sqrt(2), height_m])
        return _placed(vertices, faces, scale, part)
    vertices, faces = unit_prism(part.sides)
    return _placed(vertices, faces, np.array([part.radius_m, part.radius_m, part.height_m]), part)


def merged(meshes: Sequence[ColouredMesh]) -> ColouredMesh:
    """One mesh of many: vertices stacked, each mesh's faces offset past the ones before."""
    offsets = np.cumsum([0] + [len(m.vertices_m) for m in meshes[:-1]])
    return ColouredMesh(
        np.vstack([m.vertices_m for m in meshes]).astype(np.float32),
        np.vstack([m.faces + off for m, off in zip(meshes, offsets, strict=True)]).astype(
            np.uint32
        ),
        np.vstack([m.rgb for m in meshes]).astype(np.uint8),
    )


def flat_arrow(
    tail_m: float, tip_m: float, *, z_m: float, shaft_w_m: float = 0.03, head_w_m: float = 0.09
) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, faces) of a flat arrow along +x at height ``z_m``, facing up: a shaft
    ``shaft_w_m`` wide and a head ``head_w_m`` wide, 0.1 m long, ending at ``tip_m``."""
    neck, hs, hh = tip_m - 0.1, shaft_w_m / 2, head_w_m / 2
    xy = [(tail_m, -hs), (neck, -hs), (neck, hs), (tail_m, hs), (neck, -hh), (tip_m, 0), (neck, hh)]
    vertices = np.array([(x, y, z_m) for x, y in xy], dtype=np.float32)
    faces = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]], dtype=np.uint32)
    return vertices, faces


def robot_mesh(
    drive: MecanumSpec, camera: CameraSpec, *, body_rgb: RGB, mode_rgb: RGB, halo_rgb: RGB
) -> ColouredMesh:
    """Everything of a robot that moves with it, in R: the parts of ``robot_parts``
    (deck in ``body_rgb``), the mode light on the deck, a flat white heading arrow
    from 0.1 m to 0.55 m ahead and the halo disc under it all."""
    deck_top_m = drive.wheel_radius_m + 0.12
    parts: list[Part] = [
        *robot_parts(drive, camera, body_rgb=body_rgb),
        BoxPart("mode_light", MODE_LIGHT_M, (0.0, 0.0, deck_top_m + 0.015), mode_rgb),
        CylinderPart("halo", HALO_RADIUS_M, 0.004, (0.0, 0.0, 0.004), halo_rgb, sides=HALO_SIDES),
    ]
    vertices, faces = flat_arrow(0.1, 0.55, z_m=deck_top_m + 0.04)
    arrow = ColouredMesh(vertices, faces, np.tile(np.array(HEADING_RGB, np.uint8), (7, 1)))
    return merged([*(part_mesh(p) for p in parts), arrow])


def wheelchair_mesh(model: WheelchairModel) -> ColouredMesh:
    """Seat, backrest, main wheels, casters and struts of ``wheelchair_parts``, in W."""
    return merged([part_mesh(p) for p in wheelchair_parts(model)])
