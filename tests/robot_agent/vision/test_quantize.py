"""K-means quantisers: the fast one reproduces the reference's lane mask, glare included."""

from __future__ import annotations

import numpy as np
import pytest
from vision_scenes import Plan, hsv_bgr, straight

from protocol.robot import CameraSpec
from robot_agent.vision.lane_mask import LaneColor, mask_iou
from robot_agent.vision.pipeline import LanePerception
from robot_agent.vision.quantize import (
    FastQuantizer,
    KMeansSettings,
    ReferenceQuantizer,
    colour_histogram,
    lut_index,
)
from robot_agent.vision.weighted_kmeans import lloyd, maximin_seeds

YELLOW, BLUE, RED = hsv_bgr(28), hsv_bgr(110), hsv_bgr(178)


def _glare_frame(seed: int) -> np.ndarray:
    plan = (
        Plan(CameraSpec())
        .lane(straight(0.013, 0.05), YELLOW)
        .lane(straight(0.113, 0.05), BLUE)
        .lane(straight(-0.087, 0.05), RED)
        .glare((0.62, 0.03), 0.10, 0.8)
        .glare((0.95, -0.2), 0.06, 0.9)
    )
    return plan.render(noise=3.0, seed=seed)


@pytest.mark.parametrize("color", ["yellow", "red"])
def test_fast_mask_matches_reference_under_glare(color: str) -> None:
    camera = CameraSpec()
    fast = LanePerception(camera, quantizer="fast")
    reference = LanePerception(camera, quantizer="reference")
    ious = []
    for seed in range(3):
        image = _glare_frame(seed)
        a = fast.process(image, LaneColor.named(color))
        b = reference.process(image, LaneColor.named(color))
        assert a.lane_found and b.lane_found
        iou = mask_iou(a.mask, b.mask)
        assert iou is not None
        ious.append(iou)
    assert min(ious) >= 0.97, f"fast vs reference mask IoU {ious}"


def test_histogram_counts_every_pixel_near_its_bin_centre() -> None:
    rng = np.random.default_rng(1)
    bev = rng.integers(0, 256, (60, 50, 3), dtype=np.uint8)
    hist = colour_histogram(bev, 5)
    assert hist.count.sum() == 60 * 50
    assert np.array_equal(hist.occupied, np.unique(lut_index(bev, 5)))
    # each pixel lies within 3.5 units per channel of its bin's centre
    pos = np.searchsorted(hist.occupied, hist.index)
    assert np.abs(bev.reshape(-1, 3) - hist.colour_bgr[pos]).max() <= 3.5


def test_weighted_lloyd_equals_lloyd_on_repeated_points() -> None:
    rng = np.random.default_rng(2)
    x = rng.uniform(0, 255, (40, 3))
    w = rng.integers(1, 6, 40).astype(float)
    seeds = maximin_seeds(x, w, 4, min_weight=1.0)
    weighted = lloyd(x, w, seeds, max_iter=50, epsilon=1e-9)
    repeated = lloyd(np.repeat(x, w.astype(int), axis=0), np.ones(int(w.sum())), seeds,
                     max_iter=50, epsilon=1e-9)  # fmt: skip
    assert np.allclose(weighted.centres, repeated.centres)
    assert weighted.sse == pytest.approx(repeated.sse)


def test_maximin_seeds_take_every_distinct_colour() -> None:
    colours = np.array([[200.0, 200, 200], [20, 180, 230], [200, 90, 30], [40, 30, 200]])
    x = np.vstack([colours + d for d in (0.0, 1.0, -1.0)])
    w = np.array([1000, 50, 50, 50] * 3, dtype=float)
    seeds = maximin_seeds(x, w, 4, min_weight=10.0)
    nearest = np.abs(seeds[:, None, :] - colours[None]).sum(axis=2).argmin(axis=1)
    assert sorted(nearest.tolist()) == [0, 1, 2, 3]


def test_both_quantisers_find_the_tape_colour() -> None:
    image = _glare_frame(0)
    bev = LanePerception(CameraSpec()).bev.warp(image)
    settings = KMeansSettings()
    for q in (FastQuantizer(settings), ReferenceQuantizer(settings)):
        result = q.quantize(bev)
        assert result.labels.shape == bev.shape[:2]
        assert result.counts.sum() == bev.shape[0] * bev.shape[1]
        distance = np.abs(result.palette_bgr.astype(int) - np.array(BLUE)).sum(axis=1)
        assert distance.min() < 40, f"{type(q).__name__} has no cluster near the blue tape"


@pytest.mark.parametrize("bits", [4, 5, 6])
def test_lut_index_packs_the_kept_bits_of_b_g_r(bits: int) -> None:
    rng = np.random.default_rng(2)
    bev = rng.integers(0, 256, (7, 9, 3), dtype=np.uint8)
    q = bev.astype(np.int64) >> (8 - bits)
    expected = (q[..., 0] << (2 * bits)) | (q[..., 1] << bits) | q[..., 2]
    index = lut_index(bev, bits)
    assert index.shape == (7, 9)
    assert np.array_equal(index.astype(np.int64), expected)
    assert int(index.max()) < 1 << (3 * bits)


def test_weighted_lloyd_refills_an_empty_cluster_with_the_worst_fitted_point() -> None:
    x = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [100.0, 0.0, 0.0], [101.0, 0.0, 0.0]])
    w = np.array([1.0, 1.0, 5.0, 1.0])
    # the third seed is nearest to no point: it takes the point of largest w d^2
    seeds = np.array([[0.5, 0.0, 0.0], [50.0, 0.0, 0.0], [500.0, 0.0, 0.0]])
    fit = lloyd(x, w, seeds, max_iter=10, epsilon=0.01)
    assert sorted(np.bincount(fit.labels, minlength=3).tolist()) == [1, 1, 2]
    assert fit.sse == pytest.approx(0.5, abs=1e-9)  # only the 0/1 pair is shared
