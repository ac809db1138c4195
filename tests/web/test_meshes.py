"""Merged robot and chair meshes: where their vertices are, their colours, their size,
and the GLB that carries them to the browser."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol.robot import WHEELCHAIR_CATALOG, CameraSpec, MecanumSpec
from tests.web.glb_reader import read_glb
from web.glb import glb_bytes
from web.meshes import (
    HALO_RADIUS_M,
    HEADING_RGB,
    merged,
    part_mesh,
    robot_mesh,
    unit_prism,
    wheelchair_mesh,
)
from web.parts import WHEEL_RGB, BoxPart, CylinderPart, yaw_quat

BODY, MODE, HALO = (200, 10, 20), (10, 200, 30), (120, 110, 200)


def outward(vertices: np.ndarray, faces: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Per face: its normal (right-hand rule) dotted with the way out from ``centre``."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    normal = np.cross(b - a, c - a)
    return np.einsum("ij,ij->i", normal, (a + b + c) / 3 - centre)


@given(st.integers(min_value=3, max_value=32))
def test_a_prism_is_closed_and_wound_outward(sides: int) -> None:
    vertices, faces = unit_prism(sides)
    assert vertices.shape == (2 * sides, 3) and faces.shape == (4 * sides - 4, 3)
    assert np.all(outward(vertices, faces, np.zeros(3)) > 0)  # every face a front face
    # closed: every edge is shared by exactly two faces, once in each direction
    edges = {(int(f[k]), int(f[(k + 1) % 3])) for f in faces for k in range(3)}
    assert len(edges) == 3 * len(faces) and all((j, i) in edges for i, j in edges)


@given(st.floats(-math.pi, math.pi), st.floats(0.1, 5.0), st.floats(0.05, 0.5))
def test_a_box_mesh_has_the_box_corners(yaw: float, length_m: float, width_m: float) -> None:
    box = BoxPart("wall", (length_m, width_m, 1.2), (3.0, -2.0, 0.6), (1, 2, 3), yaw_quat(yaw))
    mesh = part_mesh(box)
    assert mesh.vertices_m.shape == (8, 3)
    # in the box's own frame the corners are (+-length/2, +-width/2, 0 or 1.2)
    c, s = math.cos(yaw), math.sin(yaw)
    rel = mesh.vertices_m - np.array([3.0, -2.0, 0.0])
    local_x, local_y = rel[:, 0] * c + rel[:, 1] * s, -rel[:, 0] * s + rel[:, 1] * c
    assert np.sort(np.abs(local_x)) == pytest.approx([length_m / 2] * 8, abs=1e-5)
    assert np.sort(np.abs(local_y)) == pytest.approx([width_m / 2] * 8, abs=1e-5)
    assert sorted(set(np.round(rel[:, 2], 5))) == pytest.approx([0.0, 1.2])
    assert np.all(outward(mesh.vertices_m, mesh.faces, np.array([3.0, -2.0, 0.6])) > 0)


def test_merged_offsets_the_faces_of_each_mesh() -> None:
    a = part_mesh(BoxPart("a", (1, 1, 1), (0, 0, 0), (255, 0, 0)))
    b = part_mesh(CylinderPart("b", 0.5, 1.0, (5, 0, 0), (0, 0, 255), sides=6))
    both = merged([a, b])
    assert len(both.vertices_m) == 8 + 12 and len(both.faces) == 12 + 20
    assert both.faces[12:].min() == 8 and both.faces.max() == 19
    assert np.all(both.vertices_m[both.faces[12:]][..., 0] > 4.4)  # b's faces use b's vertices
    assert tuple(both.rgb[0]) == (255, 0, 0) and tuple(both.rgb[-1]) == (0, 0, 255)


def test_robot_mesh_wheels_sit_at_the_mecanum_corners() -> None:
    drive = MecanumSpec()
    mesh = robot_mesh(drive, CameraSpec(), body_rgb=BODY, mode_rgb=MODE, halo_rgb=HALO)
    wheels = mesh.vertices_m[np.all(mesh.rgb == WHEEL_RGB, axis=1)]
    assert len(wheels) == 4 * 16  # four 8-sided prisms
    centres = {
        (int(np.sign(x)), int(np.sign(y))): wheels[
            (np.sign(wheels[:, 0]) == np.sign(x)) & (np.sign(wheels[:, 1]) == np.sign(y))
        ].mean(axis=0)
        for x, y in ((1, 1), (1, -1), (-1, 1), (-1, -1))
    }
    for (sx, sy), centre in centres.items():  # 1 FL (+x, +y), 2 FR, 3 RL, 4 RR
        expected = (sx * drive.half_wheelbase_m, sy * drive.half_track_m, drive.wheel_radius_m)
        assert centre == pytest.approx(expected, abs=1e-6)
    # the wheels touch the floor and stand on their lateral axle: round in x-z
    assert wheels[:, 2].min() == pytest.approx(0.0, abs=1e-6)
    assert np.ptp(wheels[:, 1]) == pytest.approx(2 * drive.half_track_m + 0.05, abs=1e-6)


def test_robot_mesh_is_small_and_coloured_by_part() -> None:
    drive = MecanumSpec()
    mesh = robot_mesh(drive, CameraSpec(), body_rgb=BODY, mode_rgb=MODE, halo_rgb=HALO)
    assert len(mesh.vertices_m) <= 150 and len(mesh.faces) <= 260  # was about 650 vertices
    deck = mesh.vertices_m[np.all(mesh.rgb == BODY, axis=1)]
    assert np.ptp(deck[:, 0]) == pytest.approx(drive.body_length_m, abs=1e-6)
    assert np.ptp(deck[:, 1]) == pytest.approx(drive.body_width_m, abs=1e-6)
    light = mesh.vertices_m[np.all(mesh.rgb == MODE, axis=1)]
    assert len(light) == 8 and light[:, 2].min() == pytest.approx(deck[:, 2].max(), abs=1e-6)
    halo = mesh.vertices_m[np.all(mesh.rgb == HALO, axis=1)]
    assert np.hypot(halo[:, 0], halo[:, 1]) == pytest.approx([HALO_RADIUS_M] * len(halo))
    assert halo[:, 2].max() < 0.01  # flat on the floor, under the overlays
    arrow = mesh.vertices_m[np.all(mesh.rgb == HEADING_RGB, axis=1)]
    assert (arrow[:, 0].min(), arrow[:, 0].max()) == pytest.approx((0.1, 0.55))
    assert np.all(arrow[:, 2] > light[:, 2].max())  # above the mode light, seen from above


def test_wheelchair_mesh_casters_follow_the_model() -> None:
    model = WHEELCHAIR_CATALOG["transport-compact"]
    mesh = wheelchair_mesh(model)
    wheels = mesh.vertices_m[np.all(mesh.rgb == WHEEL_RGB, axis=1)]
    casters = wheels[wheels[:, 0] > model.caster_offset_m / 2]
    left = casters[casters[:, 1] > 0].mean(axis=0)
    assert left == pytest.approx((0.38, 0.17, model.caster_radius_m), abs=1e-6)
    main = wheels[(wheels[:, 0] < model.caster_offset_m / 2) & (wheels[:, 1] < 0)]
    assert main.mean(axis=0) == pytest.approx((0.0, -0.25, 0.16), abs=1e-6)


def test_glb_round_trip_keeps_geometry_and_srgb_colours() -> None:
    mesh = robot_mesh(MecanumSpec(), CameraSpec(), body_rgb=BODY, mode_rgb=MODE, halo_rgb=HALO)
    back = read_glb(glb_bytes(mesh))
    assert back.vertices == pytest.approx(mesh.vertices_m.astype(np.float64), abs=1e-6)
    assert np.array_equal(back.faces, mesh.faces)
    assert np.abs(back.rgb - mesh.rgb).max() <= 0.5  # linear in the file, sRGB on screen
    material = back.gltf["materials"][0]["pbrMetallicRoughness"]
    assert material["metallicFactor"] == 0.0  # glTF's default (1.0) would draw it black
    assert "NORMAL" not in back.gltf["meshes"][0]["primitives"][0]["attributes"]  # flat shaded
