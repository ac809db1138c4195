"""The camera renderer: geometry, determinism, lane colours where the model says, blur."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from cli.main import main as cli_main
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap, load_map, parse_map
from protocol.robot import CameraSpec
from sim.camera import OUTSIDE_FLOOR_BGR, CameraRenderer
from sim.floor import FloorRaster
from sim.render.effects import BlurBands, blur_vectors, motion_blur
from sim.render.glare import SPRITE_SIGMAS_PX, _add_sprite, _glare_sprite
from sim.render.ground import GroundGeometry

TEST_COURSES = Path(__file__).resolve().parents[2] / "maps" / "test_courses.yaml"
RED, YELLOW, BLUE = (200, 30, 35), (235, 200, 20), (30, 80, 200)


def junction_map() -> HospitalMap:
    """8 x 6 m: a red lane turning left on an arc, a yellow lane 12 cm beside it,
    a blue spur, and a fiducial."""
    lanes = [
        _lane("red", RED, [[0.5, 3.0], {"x": 6.0, "y": 3.0, "arc_radius_m": 0.8}, [6.0, 5.5]]),
        _lane("yellow", YELLOW, [[0.5, 3.12], [5.0, 3.12]]),
        _lane("blue", BLUE, [[2.0, 0.5], [2.0, 2.5]]),
    ]
    return parse_map(
        {
            "format_version": 1,
            "name": "unit-camera",
            "floor": {"size_m": [8.0, 6.0], "seed": 3, "stain_density_per_m2": 0.0},
            "lanes": lanes,
            "fiducials": [{"id": 7, "x": 4.0, "y": 1.5, "yaw_rad": 0.3, "size_m": 0.15}],
        },
        "unit-camera",
    )


def _lane(name: str, rgb: tuple[int, int, int], path: list[object]) -> dict[str, object]:
    return {"id": name, "color": name, "rgb": list(rgb), "width_m": 0.05, "path": path}


@pytest.fixture(scope="module")
def hospital() -> HospitalMap:
    return junction_map()


@pytest.fixture(scope="module")
def floor(hospital: HospitalMap) -> FloorRaster:
    return FloorRaster.from_map(hospital)


@pytest.fixture(scope="module")
def nominal(hospital: HospitalMap, floor: FloorRaster) -> CameraRenderer:
    return CameraRenderer(hospital, CameraSpec(), lighting="nominal", seed=1, floor=floor)


def test_every_pixel_sees_the_floor_ahead() -> None:
    geometry = GroundGeometry.from_camera(CameraSpec())
    assert geometry.corner_ray_drops().min() > 0.1  # all rays point down
    u, v = np.meshgrid(np.arange(0, 640, 8), np.arange(0, 480, 8))
    ground = geometry.pixels_to_ground(np.column_stack([u.ravel(), v.ravel()]))
    assert np.isfinite(ground).all()
    # the D435i at 0.40 m, pitched 40 deg down with a 42 deg vertical FOV: the
    # floor from 0.4 / tan(61 deg) = 0.22 m to 0.4 / tan(19 deg) = 1.16 m ahead
    ahead = ground[:, 0] - 0.26
    assert ahead.min() == pytest.approx(0.4 / math.tan(math.radians(61)), abs=0.01)
    assert ahead.max() == pytest.approx(0.4 / math.tan(math.radians(19)), abs=0.02)


def test_frame_has_no_pixel_off_the_floor(nominal: CameraRenderer) -> None:
    frame = nominal.render(Pose2D(3.0, 3.0, 0.5))
    off = np.all(np.abs(frame.astype(int) - OUTSIDE_FLOOR_BGR) <= 2, axis=2)
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    assert off.mean() < 0.001


def test_a_camera_looking_at_the_horizon_is_refused() -> None:
    with pytest.raises(ValueError, match="pitch_down_rad"):
        GroundGeometry.from_camera(CameraSpec(pitch_down_rad=math.radians(15)))


def test_rendering_is_deterministic_for_a_seed(
    hospital: HospitalMap, floor: FloorRaster, nominal: CameraRenderer
) -> None:
    pose, twist = Pose2D(1.2, 3.05, 0.05), (0.7, 0.0, 0.3)
    a = nominal.render(pose, t_s=4.2, twist_r=twist)
    again = CameraRenderer(hospital, CameraSpec(), lighting="nominal", seed=1, floor=floor)
    b = again.render(pose, t_s=4.2, twist_r=twist)
    assert a.tobytes() == b.tobytes()
    other = CameraRenderer(hospital, CameraSpec(), lighting="nominal", seed=2, floor=floor)
    c = other.render(pose, t_s=4.2, twist_r=twist)
    assert np.abs(a.astype(int) - c).mean() > 1.0


def _lane_colour_hits(
    renderer: CameraRenderer, pose: Pose2D, centreline: np.ndarray, rgb: tuple[int, int, int]
) -> tuple[int, float]:
    """How many centreline points are in view, and the share landing on the lane colour."""
    frame = renderer.render(pose)
    uv = renderer.project_ground_point(pose, centreline)
    seen = uv[np.isfinite(uv[:, 0])]
    px = frame[np.round(seen[:, 1]).astype(int), np.round(seen[:, 0]).astype(int)][:, ::-1]
    dist_lane = np.linalg.norm(px.astype(float) - rgb, axis=1)
    dist_tile = np.linalg.norm(px.astype(float) - (206, 204, 197), axis=1)
    return len(seen), float(np.mean((dist_lane < 45) & (dist_lane < dist_tile)))


@pytest.mark.parametrize(
    ("lane_id", "pose"),
    [
        ("red", Pose2D(1.0, 3.0, 0.0)),
        ("red", Pose2D(1.5, 2.95, 0.25)),  # off the lane and turned: it crosses the view
        ("red", Pose2D(5.0, 3.05, 0.6)),  # the arc of the left turn
        ("yellow", Pose2D(1.0, 3.1, -0.05)),  # the lane 12 cm beside the red one
        ("blue", Pose2D(2.0, 0.6, math.pi / 2)),
    ],
)
def test_projected_lane_points_land_on_the_lane_colour(
    hospital: HospitalMap, nominal: CameraRenderer, lane_id: str, pose: Pose2D
) -> None:
    lane = hospital.lane(lane_id)
    n_seen, hit = _lane_colour_hits(nominal, pose, lane.centreline, lane.rgb)
    assert n_seen >= 40
    assert hit > 0.9


def test_lane_colours_at_every_test_course_station() -> None:
    courses = load_map(TEST_COURSES)
    renderer = CameraRenderer(courses, CameraSpec(), lighting="nominal", seed=0)
    for station in courses.stations:
        lane = courses.lane(station.lane)
        n_seen, hit = _lane_colour_hits(renderer, station.pose.pose(), lane.centreline, lane.rgb)
        assert n_seen >= 40, station.name
        assert hit > 0.85, f"{station.name}: only {hit:.0%} of lane points on {lane.color}"


def test_fiducial_is_detected_where_the_model_projects_it(nominal: CameraRenderer) -> None:
    # robot 0.85 m behind the tag, facing along its yaw: the tag reads upright
    yaw, half = 0.3, 0.15 / 2
    pose = Pose2D(4.0 - 0.85 * math.cos(yaw), 1.5 - 0.85 * math.sin(yaw), yaw)
    frame = nominal.render(pose)
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50))
    corners, ids, _ = detector.detectMarkers(frame)
    assert ids is not None and ids.ravel().tolist() == [7]
    # ArUco corner order: top-left, top-right, bottom-right, bottom-left of the
    # printed marker, i.e. (-x, +y), (+x, +y), (+x, -y), (-x, -y) in the tag frame
    tag_frame = np.array([[-half, half], [half, half], [half, -half], [-half, -half]])
    world = Pose2D(4.0, 1.5, yaw).apply(tag_frame)
    expected = nominal.project_ground_point(pose, world)
    np.testing.assert_allclose(corners[0][0], expected, atol=4.0)


def test_projection_is_nan_behind_and_outside_the_view(nominal: CameraRenderer) -> None:
    pose = Pose2D(3.0, 3.0, 0.0)
    uv = nominal.project_ground_point(
        pose, np.array([[2.0, 3.0], [3.1, 3.0], [3.8, 3.0], [3.8, 5.0], [6.0, 3.0]])
    )
    # behind the robot, under the bumper (before the view starts), in view,
    # far to the left, beyond the top edge
    assert np.isnan(uv[[0, 1, 3, 4]]).all()
    assert np.isfinite(uv[2]).all()
    assert uv[2, 0] == pytest.approx(319.5, abs=1e-6)  # straight ahead: centre column


def test_projection_inverts_the_pixel_to_floor_map(nominal: CameraRenderer) -> None:
    pose = Pose2D(2.0, 1.0, 2.0)
    uv = np.array([[0.0, 0.0], [639.0, 0.0], [320.0, 240.0], [17.5, 470.25]])
    xy = nominal.pixels_to_ground(pose, uv)
    np.testing.assert_allclose(nominal.project_ground_point(pose, xy), uv, atol=1e-7)


def _smoothed_grey(frame: np.ndarray) -> np.ndarray:
    """Grey levels smoothed (sigma 2.5 px) to drop the per-pixel sensor noise, which
    motion blur does not touch (noise is added after it) and which would otherwise
    dominate the Laplacian of this soft 1 cm/px floor."""
    grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY).astype(np.float64)
    return cv2.GaussianBlur(grey, (0, 0), 2.5)


def _laplacian_var(frame: np.ndarray) -> float:
    return float(cv2.Laplacian(_smoothed_grey(frame), cv2.CV_64F).var())


@pytest.mark.parametrize(
    ("pose", "twist"),
    [
        (Pose2D(3.0, 2.3, math.pi / 2), (2.0, 0.0, 0.0)),  # driving across the tapes
        (Pose2D(1.0, 3.0, 0.0), (0.0, 0.0, 3.0)),  # spinning on the lane
    ],
)
def test_motion_blur_reduces_sharpness(
    nominal: CameraRenderer, pose: Pose2D, twist: tuple[float, float, float]
) -> None:
    still = _laplacian_var(nominal.render(pose))
    moving = _laplacian_var(nominal.render(pose, twist_r=twist))
    assert moving < 0.7 * still


def test_forward_motion_streaks_vertically(nominal: CameraRenderer) -> None:
    pose = Pose2D(3.0, 2.3, math.pi / 2)
    still = _smoothed_grey(nominal.render(pose))
    moving = _smoothed_grey(nominal.render(pose, twist_r=(2.5, 0.0, 0.0)))
    # the floor streaks along image columns: the gradient energy along them drops
    # far more than across them (an edge keeps its total variation, not its energy)
    dv = (np.diff(moving, axis=0) ** 2).mean() / (np.diff(still, axis=0) ** 2).mean()
    du = (np.diff(moving, axis=1) ** 2).mean() / (np.diff(still, axis=1) ** 2).mean()
    assert dv < 0.85 * du  # measured 0.77


@pytest.mark.parametrize(
    "streak",
    [(0.0, 9.0), (9.0, 0.0), (4.0, 6.0), (10.0, 14.0), (-16.0, 22.0), (30.0, -20.0)],
)
def test_motion_blur_smears_a_dot_along_its_streak(streak: tuple[float, float]) -> None:
    # box paths, a full-resolution line kernel, and the half/quarter-resolution ones
    du, dv = streak
    image = np.zeros((160, 200, 3), np.uint8)
    image[78:83, 98:103] = 255  # a 5 x 5 dot centred on (100, 80)
    weight = motion_blur(image, [(0, 160, du, dv)])[:, :, 1].astype(np.float64)
    ys, xs = np.mgrid[:160, :200]
    total = weight.sum()
    assert total == pytest.approx(25 * 255, rel=0.01)  # light is conserved
    cu, cv = (weight * xs).sum() / total, (weight * ys).sum() / total
    assert (cu, cv) == pytest.approx((100.0, 80.0), abs=0.2)  # and not shifted
    d = np.stack([xs - cu, ys - cv]).reshape(2, -1)
    var, axes = np.linalg.eigh((d * weight.ravel()) @ d.T / total)
    along = math.degrees(math.atan2(axes[1, 1], axes[0, 1])) % 180
    assert along == pytest.approx(math.degrees(math.atan2(dv, du)) % 180, abs=3.0)
    # a box of length L has std L / sqrt(12); the dot adds its own 2 px^2
    expected_std = math.sqrt(math.hypot(du, dv) ** 2 / 12 + 2.0)
    assert math.sqrt(var[1]) == pytest.approx(expected_std, rel=0.06)


def test_blur_grows_toward_the_bottom_and_vanishes_when_slow() -> None:
    geometry = GroundGeometry.from_camera(CameraSpec())
    bands = blur_vectors(geometry, (1.0, 0.0, 0.0), 0.010)
    lengths = [math.hypot(du, dv) for *_, du, dv in bands]
    assert lengths == sorted(lengths) and lengths[-1] > 3 * lengths[0]
    assert all(abs(du) < 1e-9 for _, _, du, _ in bands)  # centre column: straight down
    slow = blur_vectors(geometry, (0.05, 0.0, 0.0), 0.010)
    image = np.zeros((480, 640, 3), np.uint8)
    assert motion_blur(image, slow) is image  # under a pixel: no filtering at all


@pytest.mark.parametrize("streak", [(1.2, 1.3), (-1.9, 0.4), (0.0, 1.99)])
def test_streaks_whose_box_is_one_pixel_leave_the_band_as_it_is(
    streak: tuple[float, float],
) -> None:
    # over a pixel long, yet under 2 px along both axes: the box rounds to 1 x 1
    image = np.random.default_rng(5).integers(0, 256, (120, 160, 3), dtype=np.uint8)
    assert motion_blur(image, [(0, 120, *streak)]) is image
    blurred = motion_blur(image, [(0, 60, *streak), (60, 120, 0.0, 3.0)])
    assert np.array_equal(blurred[:60], image[:60])
    assert not np.array_equal(blurred[60:], image[60:])


@pytest.mark.parametrize("twist", [(0.8, 0.0, 0.1), (0.3, 0.3, -0.5), (0.0, 0.0, 0.0)])
def test_precomputed_blur_bands_give_the_same_streaks(twist: tuple[float, float, float]) -> None:
    geometry = GroundGeometry.from_camera(CameraSpec())
    bands = BlurBands.of(geometry)
    assert bands.edges == (0, 120, 240, 360, 480)
    assert blur_vectors(geometry, twist, 0.010, bands=bands) == blur_vectors(geometry, twist, 0.010)
    if twist == (0.0, 0.0, 0.0):
        assert all(du == 0.0 and dv == 0.0 for *_, du, dv in blur_vectors(geometry, twist, 0.01))


def test_glare_is_added_once_per_spot_from_the_nearest_sprite(
    hospital: HospitalMap, floor: FloorRaster
) -> None:
    """``apply`` draws exactly the spots ``glare_spots`` lists, each from the sprite
    nearest its size on a log scale."""
    renderer = CameraRenderer(hospital, CameraSpec(), lighting="glare", floor=floor)
    glare = renderer._glare
    pose = Pose2D(4.0, 3.0, 0.3)
    spots = renderer.glare_spots(pose)
    assert spots  # the glare preset has reflections in view
    image = np.full((480, 640, 3), 40, np.uint8)
    glare.apply(image, pose, gain=1.1)
    expected = np.full((480, 640, 3), 40, np.uint8)
    for spot in spots:
        size = min(SPRITE_SIGMAS_PX, key=lambda s: abs(math.log(s / spot.sigma_px)))
        _add_sprite(expected, _glare_sprite(size), spot.u_px, spot.v_px, spot.peak * 1.1)
    assert np.array_equal(image, expected)


def test_unknown_lighting_preset_names_the_known_ones(hospital: HospitalMap) -> None:
    with pytest.raises(ValueError, match=r"'sunny'.*nominal, dim, glare, harsh"):
        CameraRenderer(hospital, CameraSpec(), lighting="sunny")  # type: ignore[arg-type]


@pytest.fixture
def map_file(tmp_path: Path) -> Path:
    path = tmp_path / "unit.yaml"
    data = junction_map().model_dump(mode="json", exclude_defaults=True)
    data["stations"] = [
        {
            "name": "Bay 1",
            "kind": "pickup",
            "lane": "red",
            "pose": {"x": 1.0, "y": 3.0, "yaw_rad": 0},
        }
    ]
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def test_snapshot_writes_the_frame_at_a_station(map_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "bay.png"
    assert (
        cli_main(["snapshot", "--map", str(map_file), "--station", "Bay 1", "--out", str(out)]) == 0
    )
    frame = cv2.imread(str(out))
    assert frame is not None and frame.shape == (480, 640, 3)
    renderer = CameraRenderer(load_map(map_file), CameraSpec(), seed=0)
    assert np.array_equal(frame, renderer.render(Pose2D(1.0, 3.0, 0.0)))


def test_snapshot_all_stations_lists_the_files(
    map_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_dir = tmp_path / "snaps"
    argv = ["snapshot", "--map", str(map_file), "--all-stations", "--lighting", "dim"]
    assert cli_main([*argv, "--out", str(out_dir)]) == 0
    written = out_dir / "bay-1_dim.png"
    assert written.is_file()
    assert f"{written}\tBay 1" in capsys.readouterr().out


def test_snapshot_unknown_station_lists_the_known_ones(
    map_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [
        "snapshot",
        "--map",
        str(map_file),
        "--station",
        "Bay 9",
        "--out",
        str(tmp_path / "x.png"),
    ]
    assert cli_main(argv) == 2
    err = capsys.readouterr().err
    assert "unknown station 'Bay 9'" in err and "known stations: 'Bay 1'" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("pose", ["1,2", "a,b,c", "1,2,3,4"])
def test_snapshot_bad_pose_states_the_form(
    map_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], pose: str
) -> None:
    argv = ["snapshot", "--map", str(map_file), f"--pose={pose}", "--out", str(tmp_path / "x.png")]
    assert cli_main(argv) == 2
    assert f"--pose: expected X,Y,YAW in metres and radians, e.g. 12.5,3,1.57; got '{pose}'" in (
        capsys.readouterr().err
    )


def test_bench_render_prints_the_figures(
    map_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli_main(["bench", "render", "--map", str(map_file), "--frames", "12", "--json"]) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    assert result["frames"] == 4 * 12
    assert set(result["per_preset_ms_p50"]) == {"nominal", "dim", "glare", "harsh"}
    assert 0 < result["render_ms_p50"] <= result["render_ms_p90"]
    assert 0 < result["render_cpu_ms_p50"] <= result["render_cpu_ms_p90"]
    assert result["cv2_threads"] == 1 and len(result["load_average_1min"]) == 2
    assert result["floor_build_s"] > 0
    assert "bench render: harsh (4/4)" in captured.err


def test_r_to_pixels_projects_like_ground_to_pixels() -> None:
    geometry = GroundGeometry.from_camera(CameraSpec())
    xy = np.array([[0.5, 0.0], [1.0, 0.4], [1.4, -0.7], [0.8, 0.1]])
    hom = np.column_stack([xy, np.ones(len(xy))]) @ geometry.r_to_pixels().T
    assert hom[:, :2] / hom[:, 2:3] == pytest.approx(geometry.ground_to_pixels(xy), abs=1e-9)
