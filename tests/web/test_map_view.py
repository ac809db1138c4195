"""How the map is drawn, framed and captioned: the floor is one opaque textured
rectangle, the initial camera shows the whole floor in a view as wide as it is
high (the docked control panel's), station labels drop the name of the area they
are named after, robot labels their routine status."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
import viser

from protocol.hospital_map import HospitalMap
from tests.web.glb_reader import read_glb_file
from web.avatar import robot_caption
from web.floor import render_floor
from web.scene import (
    CAMERA_DIRECTION,
    VIEW_ASPECT,
    VIEW_FILL,
    FleetScene,
    fit_distance,
    station_caption,
)


def view_coords(points: np.ndarray, eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(x / depth, y / depth) of each point for a camera at ``eye`` looking at ``target``
    with +z up: the tangents a pinhole camera divides by tan(fov / 2)."""
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = points - eye
    depth = rel @ forward
    return np.column_stack([rel @ right / depth, rel @ up / depth])


def test_the_fitted_distance_puts_the_farthest_corner_on_the_views_edge() -> None:
    corners = np.array([[x, y, 0.0] for x in (-25.0, 25.0) for y in (-17.0, 17.0)])
    fov = math.radians(75.0)
    d = fit_distance(corners, CAMERA_DIRECTION, fov_rad=fov, aspect=1.0)
    tan = VIEW_FILL * math.tan(fov / 2)
    xy = view_coords(corners, d * CAMERA_DIRECTION, np.zeros(3))
    # every corner inside the allowed part of the view, the tightest one on its edge
    assert np.abs(xy).max(axis=0).max() == pytest.approx(tan, rel=1e-9)
    assert (np.abs(xy) <= tan * (1 + 1e-9)).all()
    # a narrower view needs the camera farther away, in proportion for the width
    assert fit_distance(corners, CAMERA_DIRECTION, fov_rad=fov, aspect=0.5) > 1.5 * d


def test_the_initial_camera_shows_the_whole_floor(
    server: viser.ViserServer, small_map: HospitalMap
) -> None:
    scene = FleetScene(server)
    scene.build_map(small_map)
    cam = server.initial_camera
    w, h = small_map.floor.size_m
    assert tuple(cam.look_at) == pytest.approx((w / 2, h / 2, 0.0))
    eye = np.asarray(cam.position)
    assert math.degrees(math.asin((eye[2]) / np.linalg.norm(eye - cam.look_at))) == pytest.approx(
        60.0
    )
    corners = np.array([[x, y, 0.0] for x in (0.0, w) for y in (0.0, h)])
    xy = view_coords(corners, eye, np.asarray(cam.look_at))
    tan = math.tan(cam.fov / 2)
    assert (np.abs(xy[:, 0]) <= VIEW_ASPECT * tan).all() and (np.abs(xy[:, 1]) <= tan).all()


def test_a_station_named_after_its_area_is_captioned_by_what_follows() -> None:
    areas = ["ward", "ward-a", "depot"]
    assert station_caption("ward-a-3", areas) == "3"  # the longest area name that fits
    assert station_caption("ward-b-1", areas) == "b-1"
    assert station_caption("charger-1", areas) == "charger-1"  # not named after an area
    assert station_caption("depot", areas) == "depot"  # nothing would be left
    assert station_caption("ward-", areas) == "ward-"


def test_a_robot_label_names_its_status_only_when_it_wants_a_look() -> None:
    assert robot_caption("tow-01", "busy") == "tow-01"
    assert robot_caption("tow-01", "idle") == "tow-01"
    assert robot_caption("tow-01", "estopped") == "tow-01 · estopped"
    assert robot_caption("tow-01", "offline") == "tow-01 · offline"


def test_the_floor_is_one_opaque_unlit_rectangle_showing_the_floor_texture(
    server: viser.ViserServer, small_map: HospitalMap
) -> None:
    scene = FleetScene(server)
    scene.build_map(small_map)
    glb = read_glb_file(scene.map_nodes["/map/floor"].glb_data)
    (primitive,) = glb.gltf["meshes"][0]["primitives"]
    corners = glb.accessor(primitive["attributes"]["POSITION"])
    uv = glb.accessor(primitive["attributes"]["TEXCOORD_0"])
    assert corners.tolist() == [[0, 0, 0], [12, 0, 0], [12, 8, 0], [0, 8, 0]]
    assert uv.tolist() == [[0, 0], [1, 0], [1, 1], [0, 1]]  # (0, 0): the image's row 0, y = 0
    # counter-clockwise seen from above: the one side drawn faces the camera
    a, b, c = corners[glb.accessor(primitive["indices"])[:3]]
    assert np.cross(b - a, c - a)[2] > 0
    (material,) = glb.gltf["materials"]
    assert "KHR_materials_unlit" in material["extensions"]
    assert material.get("alphaMode", "OPAQUE") == "OPAQUE"
    assert not material.get("doubleSided", False)
    (sampler,) = glb.gltf["samplers"]
    assert sampler["minFilter"] == 9985  # LINEAR_MIPMAP_NEAREST: one level, no blend
    (image,) = glb.gltf["images"]
    jpeg = np.frombuffer(glb.view(image["bufferView"]), np.uint8)
    decoded = cv2.imdecode(jpeg, cv2.IMREAD_COLOR)
    assert decoded is not None, "the floor texture is not a decodable JPEG"
    shown = cv2.cvtColor(decoded, cv2.COLOR_BGR2RGB)
    drawn = render_floor(small_map).rgb
    assert shown.shape == drawn.shape
    assert np.abs(shown.astype(int) - drawn).mean() < 3  # JPEG at quality 88
