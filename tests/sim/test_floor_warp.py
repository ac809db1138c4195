"""The windowed, pre-gained floor warp against a plain warp of the whole raster."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from protocol.geometry import Pose2D
from protocol.robot import CameraSpec
from sim.camera import OUTSIDE_FLOOR_BGR, CameraRenderer
from sim.floor import FloorRaster
from sim.render.floor_warp import FloorWarp
from tests.sim.test_camera import junction_map

POSES = [
    Pose2D(3.0, 3.0, 0.0),
    Pose2D(4.0, 1.5, 2.1),
    Pose2D(0.3, 0.4, -2.4),  # looking off the floor's corner: part border
    Pose2D(7.6, 5.5, 0.7),
]


@pytest.fixture(scope="module")
def renderer() -> CameraRenderer:
    hospital = junction_map()
    return CameraRenderer(hospital, CameraSpec(), floor=FloorRaster.from_map(hospital))


def _plain(source: np.ndarray, m: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """The reference: warp the whole raster, then apply the gains to the frame."""
    frame = cv2.warpPerspective(
        source,
        m,
        (640, 480),
        flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=OUTSIDE_FLOOR_BGR,
    )
    return cv2.transform(frame, np.diag(gains).astype(np.float32))


@pytest.mark.parametrize("pose", POSES)
@pytest.mark.parametrize("gains", [(1.0, 1.0, 1.0), (0.55, 0.5, 0.47), (0.9, 1.0, 0.93)])
def test_window_warp_matches_the_whole_raster_warp(
    renderer: CameraRenderer, pose: Pose2D, gains: tuple[float, float, float]
) -> None:
    source, m, g = renderer._source, renderer.image_to_raster(pose), np.array(gains)
    diff = np.abs(renderer._warp.render(m, g).astype(int) - _plain(source, m, g))
    # the window holds every sample; only where the 8-bit rounding falls may move
    assert diff.max() <= 2
    assert diff.mean() < (0.01 if gains == (1.0, 1.0, 1.0) else 0.3)


def test_gains_that_would_clip_on_the_window_are_applied_after_the_warp(
    renderer: CameraRenderer,
) -> None:
    source = renderer._source.copy()
    source[:, 480:490] = 250  # a bright stripe: 1.2 x 250 clips, its blurred edge must not
    warp = FloorWarp(source, (640, 480), OUTSIDE_FLOOR_BGR)
    m, g = renderer.image_to_raster(Pose2D(4.0, 3.0, 0.0)), np.array([1.2, 1.1, 1.05])
    x0, _, x1, _ = warp.window(m)
    assert x0 < 480 and x1 > 490  # the stripe is in view
    diff = np.abs(warp.render(m, g).astype(int) - _plain(source, m, g))
    # clipping before the warp would dim the stripe's edges by tens of levels; the
    # window's shifted matrix may move a rare sample by one 1/32 px step (2-3 levels
    # on this edge)
    assert diff.max() <= 3 and diff.mean() < 1e-3


def test_a_view_past_the_floor_edge_is_the_gained_border(renderer: CameraRenderer) -> None:
    m, g = renderer.image_to_raster(Pose2D(-5.0, 3.0, np.pi)), np.array([0.5, 1.0, 1.2])
    x0, y0, x1, y1 = renderer._warp.window(m)
    assert x1 <= x0 or y1 <= y0
    frame = renderer._warp.render(m, g)
    assert frame.shape == (480, 640, 3)
    assert np.array_equal(frame, _plain(renderer._source, m, g))
    assert frame[0, 0].tolist() == [19, 40, 50]  # round(g * (38, 40, 42))
