"""The floor raster: geometry convention, exact tape width, grout, walls, fiducials."""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
import pytest

from protocol.hospital_map import HospitalMap, parse_map
from sim.floor import FloorRaster, cached_floor
from sim.render.tiles import grout_coverage


def corridor(**overrides: Any) -> HospitalMap:
    """A 6 x 4 m floor: one straight red tape, one wall, one fiducial."""
    floor = {"size_m": [6.0, 4.0], "seed": 5, "stain_density_per_m2": 0.0}
    floor.update(overrides.pop("floor", {}))
    lane_y = overrides.pop("lane_y", 2.0)
    data: dict[str, Any] = {
        "format_version": 1,
        "name": "unit-floor",
        "floor": floor,
        "walls": [{"points": [[0.5, 0.3], [5.5, 0.3], [5.5, 3.7]], "thickness_m": 0.15}],
        "lanes": [
            {
                "id": "red",
                "color": "red",
                "rgb": [200, 30, 35],
                "width_m": overrides.pop("width_m", 0.05),
                "path": [[0.5, lane_y], [5.0, lane_y]],
            }
        ],
        "fiducials": [{"id": 7, "x": 2.5, "y": 1.0, "yaw_rad": 0.4, "size_m": 0.3}],
    }
    data.update(overrides)
    return parse_map(data, "unit-floor")


@pytest.fixture(scope="module")
def raster() -> FloorRaster:
    return FloorRaster.from_map(corridor())


def test_raster_size_and_pixel_convention(raster: FloorRaster) -> None:
    assert raster.image.shape == (400, 600, 3) and raster.image.dtype == np.uint8
    corners = raster.world_to_px(np.array([[0.0, 4.0], [6.0, 0.0], [0.005, 3.995]]))
    np.testing.assert_allclose(corners, [[-0.5, -0.5], [599.5, 399.5], [0.0, 0.0]], atol=1e-9)
    xy = np.array([[1.234, 0.567], [5.9, 3.1]])
    np.testing.assert_allclose(raster.px_to_world(raster.world_to_px(xy)), xy, atol=1e-12)


def _tape_width_px(lane_y: float, width_m: float) -> float:
    """Summed tape coverage across the tape, from the green channel's drop (G: 204 -> 30)."""
    with_tape = FloorRaster.from_map(corridor(lane_y=lane_y, width_m=width_m)).image
    # same seed with the tape moved away: the bare floor under it
    bare = FloorRaster.from_map(corridor(lane_y=3.5, width_m=width_m)).image
    region = (slice(180, 220), slice(150, 250))  # x 1.5..2.5 m, y 1.8..2.2 m
    g_bare = bare[region][:, :, 1].astype(float)
    g_tape = with_tape[region][:, :, 1].astype(float)
    coverage = (g_bare - g_tape) / (g_bare - 30.0)
    return float(np.median(coverage.sum(axis=0)))


@pytest.mark.parametrize(("lane_y", "width_m"), [(2.0, 0.05), (2.0034, 0.05), (2.0071, 0.037)])
def test_tape_has_its_exact_width(lane_y: float, width_m: float) -> None:
    # OpenCV's own LINE_AA fill would give width + ~1.3 px whatever the offset
    assert _tape_width_px(lane_y, width_m) == pytest.approx(width_m / 0.01, abs=0.15)


def test_tape_centre_has_the_lane_colour(raster: FloorRaster) -> None:
    lane = raster_map_lane_points(raster)
    bgr = raster.image[lane[:, 1], lane[:, 0]].astype(float)
    dist = np.linalg.norm(bgr[:, ::-1] - [200, 30, 35], axis=1)
    assert np.median(dist) < 12
    assert np.percentile(dist, 95) < 60  # worn patches are few


def raster_map_lane_points(raster: FloorRaster) -> np.ndarray:
    xy = np.column_stack([np.linspace(0.7, 4.8, 200), np.full(200, 2.0)])
    # the tape centre y = 2.0 falls on a pixel boundary; use the row just above
    return np.floor(raster.world_to_px(xy)).astype(int)


def test_grout_is_darker_than_the_tile_body(raster: FloorRaster) -> None:
    cov = grout_coverage(600, 0.01, 0.6, 0.006)
    # 6 mm of grout centred on each tile edge: 3 mm in each of the two pixels there
    np.testing.assert_allclose(cov[[59, 60, 119, 120]], 0.3, atol=1e-9)
    assert cov.sum() == pytest.approx(9 * 0.6 + 2 * 0.3, abs=1e-9)  # half bands at both ends
    grout_cols = np.nonzero(cov > 0.25)[0]
    body_cols = np.arange(30, 600, 60)  # tile centres
    grey = raster.image[20:380, :, :].mean(axis=2)
    darker = grey[:, body_cols].mean() - grey[:, grout_cols].mean()
    assert darker > 10


def test_wall_is_a_dark_band(raster: FloorRaster) -> None:
    rows_cols = raster.world_to_px(np.array([[3.0, 0.3], [5.5, 2.0]])).round().astype(int)
    for col, row in rows_cols:
        assert raster.image[row, col].max() < 80
    beside = raster.world_to_px(np.array([[3.0, 0.45]])).round().astype(int)[0]
    assert raster.image[beside[1], beside[0]].min() > 120  # 15 cm wall, 7.5 cm half-width


def test_fiducial_is_detectable_at_its_pose(raster: FloorRaster) -> None:
    centre = raster.world_to_px(np.array([[2.5, 1.0]]))[0]
    x0, y0 = int(centre[0]) - 40, int(centre[1]) - 40
    crop = raster.image[y0 : y0 + 80, x0 : x0 + 80]
    big = cv2.resize(crop, None, fx=4, fy=4, interpolation=cv2.INTER_CUBIC)
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50))
    corners, ids, _ = detector.detectMarkers(big)
    assert ids is not None and ids.ravel().tolist() == [7]
    # cv2.resize puts destination pixel d at source (d + 0.5) / 4 - 0.5
    found = (corners[0][0].mean(axis=0) + 0.5) / 4 - 0.5 + [x0, y0]
    np.testing.assert_allclose(found, centre, atol=1.0)
    # marker +x edge (corner 0 -> 1) points along yaw 0.4 rad; raster rows run to -y
    edge = corners[0][0][1] - corners[0][0][0]
    assert np.arctan2(-edge[1], edge[0]) == pytest.approx(0.4, abs=0.05)


def test_floor_is_deterministic_and_seeded() -> None:
    a = FloorRaster.from_map(corridor()).image
    b = FloorRaster.from_map(corridor()).image
    c = FloorRaster.from_map(corridor(floor={"seed": 6})).image
    assert np.array_equal(a, b)
    assert np.abs(a.astype(int) - c).mean() > 1.0


def test_tile_jitter_spreads_tile_brightness() -> None:
    image = FloorRaster.from_map(
        corridor(floor={"tile_rgb_jitter": 20}, walls=[], fiducials=[], lane_y=3.9)
    ).image
    grey = image.mean(axis=2)
    # the centre 40 x 40 px of each 60 px tile, away from grout
    means = [
        grey[r + 10 : r + 50, c + 10 : c + 50].mean()
        for r in range(40, 340, 60)
        for c in range(0, 540, 60)
    ]
    assert 6.0 < float(np.std(means)) < 17.0  # uniform +-20 has std 11.5


def test_stains_darken_some_of_the_floor() -> None:
    clean = FloorRaster.from_map(corridor(walls=[], fiducials=[])).image.mean(axis=2)
    stained = FloorRaster.from_map(
        corridor(floor={"stain_density_per_m2": 3.0}, walls=[], fiducials=[])
    ).image.mean(axis=2)
    darker = clean - stained
    assert (darker > 8).mean() > 0.01
    assert np.percentile(darker, 50) == pytest.approx(0.0, abs=1.0)


def test_cached_floor_shares_one_raster() -> None:
    hospital = corridor()
    assert cached_floor(hospital) is cached_floor(hospital)
    assert cached_floor(hospital) is not cached_floor(corridor(floor={"seed": 9}))


def test_bad_resolution_is_refused() -> None:
    with pytest.raises(ValueError, match="m_per_px"):
        FloorRaster.from_map(corridor(), m_per_px=0.5)


def _tile_means(image: np.ndarray) -> np.ndarray:
    """Mean BGR of the centre 40 x 40 px of each 60 px tile (rows of tiles from y = max)."""
    return np.array(
        [
            [
                image[r + 10 : r + 50, c + 10 : c + 50].reshape(-1, 3).mean(axis=0)
                for c in range(0, 540, 60)
            ]
            for r in range(40, 340, 60)
        ]
    )


def test_checkered_floor_alternates_the_two_tile_colours() -> None:
    image = FloorRaster.from_map(
        corridor(floor={"checker_rgb": [60, 62, 70]}, walls=[], fiducials=[], lane_y=3.9)
    ).image
    means = _tile_means(image)  # BGR; raster row 40 is the tile row 5 counted from y = 0
    for i, row in enumerate(means):
        for j, bgr in enumerate(row):
            odd = (5 - i + j) % 2 == 1  # tile (row, col) numbers from y = 0, x = 0
            want = (70, 62, 60) if odd else (197, 204, 206)
            np.testing.assert_allclose(bgr, want, atol=8.0)


def test_speckled_floor_adds_its_flecks_and_leaves_the_tiles_between_them() -> None:
    bare = corridor(walls=[], fiducials=[], lane_y=3.9)
    plain = FloorRaster.from_map(bare).image[40:]  # below the tape at y = 3.9 m
    flecks = {"density_per_m2": 2000.0, "size_m": 0.03, "rgb": [[20, 20, 20], [250, 250, 250]]}
    speckled = FloorRaster.from_map(
        corridor(floor={"flecks": flecks}, walls=[], fiducials=[], lane_y=3.9)
    ).image[40:]
    # 2000 flecks per m2 of 3 cm (7e-4 m2 each) cover 1 - exp(-1.4) = 75 % of the floor
    changed = (speckled != plain).any(axis=2)
    assert 0.6 < changed.mean() < 0.85
    # a changed pixel is a fleck's colour; the others are the plain floor's, pixel for pixel
    assert set(np.unique(speckled[changed])) <= {20, 250}
    assert (speckled[changed] == 20).all(axis=1).mean() == pytest.approx(0.5, abs=0.05)
