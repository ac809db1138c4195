"""The lane-tracing vision pipeline of the paper's Algorithm 1, one camera frame at a time.

perspectiveTransform -> K-means quantisation -> RGB to HSV -> hue-range
binarisation -> findContour -> extractWaypoints (plus corner detection and
the virtual arc). Output is in C1 metres; ``frames`` takes it to G and
``CornerLatch`` decides whether the frame may update the waypoints.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from protocol.geometry import FloatArray
from protocol.robot import CameraSpec
from robot_agent.vision.bev import BevTransform, UInt8Image
from robot_agent.vision.centreline import Branch, Junction, Trace, trace_centreline
from robot_agent.vision.contours import lane_blob
from robot_agent.vision.corners import Corner, detect_corner, is_straight
from robot_agent.vision.lane_mask import LaneColor, clean_mask, lane_mask, veto_off_hue
from robot_agent.vision.palette import LanePalette, lane_palette
from robot_agent.vision.quantize import FastQuantizer, ReferenceQuantizer
from robot_agent.vision.settings import VisionSettings
from robot_agent.vision.waypoints import circle_waypoints

QuantizerKind = Literal["fast", "reference"]
DOUBT = 1  # verdict table entry of a colour bin whose pixels are decided one by one


@dataclass(frozen=True, slots=True)
class StageTimings:
    """Wall time of each stage of one ``process`` call, milliseconds."""

    bev_ms: float
    quantize_ms: float
    mask_ms: float
    contours_ms: float
    centreline_ms: float
    waypoints_ms: float

    @property
    def total_ms(self) -> float:
        return (
            self.bev_ms
            + self.quantize_ms
            + self.mask_ms
            + self.contours_ms
            + self.centreline_ms
            + self.waypoints_ms
        )


@dataclass(frozen=True, slots=True)
class LaneObservation:
    """What one frame says about the followed lane, in the camera frame C1 (metres)."""

    lane_found: bool
    bev_bgr: UInt8Image  # the rectified floor, rows x cols x 3
    mask: UInt8Image  # followed-colour pixels after morphology, 0/255, BEV shape
    centreline_c1: FloatArray  # (N, 2) from the near edge outward; at a corner via the vertex
    waypoints_c1: FloatArray  # (N, 2) spacing r; at a corner entry -> arc -> exit
    corner: Corner | None
    junctions: tuple[Junction, ...]
    straight: bool  # one straight piece with no corner or junction (releases the freeze)
    timings: StageTimings


class LanePerception:
    """Runs the pipeline on successive frames; keeps the lane's last lateral position
    (where to look first in the next frame) and the colour-bin table buffer."""

    def __init__(
        self,
        camera: CameraSpec,
        settings: VisionSettings | None = None,
        *,
        quantizer: QuantizerKind = "fast",
    ) -> None:
        self.settings = settings or VisionSettings()
        self.camera = camera
        self.bev = BevTransform.build(camera, self.settings.grid())
        self.quantizer_kind: QuantizerKind = quantizer
        self._fast = FastQuantizer(self.settings.kmeans())
        self._reference = ReferenceQuantizer(self.settings.kmeans())
        n_bins = 1 << (3 * self.settings.fast_lut_bits)
        self._table = np.zeros(n_bins, np.uint8)  # colour bin -> 0/255 verdict, or DOUBT
        self._expected_y_m = 0.0
        # the settings' stage objects, built once (each call builds a new one)
        s = self.settings
        self._grid, self._trace, self._corner = s.grid(), s.trace(), s.corner()
        self._min_blob_px = s.min_blob_area_px()
        self._floor_bgr = (
            (s.floor_rgb[2], s.floor_rgb[1], s.floor_rgb[0]) if s.white_balance else None
        )

    def reset(self) -> None:
        """Forget the lane position (a new mission, a relocated robot)."""
        self._expected_y_m = 0.0

    def process(
        self, image_bgr: UInt8Image, color: LaneColor, *, branch: Branch = "straight"
    ) -> LaneObservation:
        """One camera frame (H x W x 3 BGR uint8) to the followed lane's observation.

        The masks' saturation and value floors are this pipeline's settings, lowered
        for a pale tape (``LaneColor.with_floors``), whatever ``color`` carries.
        """
        color = color.with_floors(self.settings.s_min, self.settings.v_min)
        t0 = time.perf_counter()
        bev = self.bev.warp(image_bgr)
        t1 = time.perf_counter()
        raw, t2 = self._binarize(bev, color)
        mask = clean_mask(raw, self.settings.morph_kernel_px)
        t3 = time.perf_counter()
        grid = self._grid
        blob = lane_blob(
            mask,
            grid,
            expected_y_m=self._expected_y_m,
            min_area_px=self._min_blob_px,
            reach_m=self.settings.trace_step_m,
        )
        t4 = time.perf_counter()
        if blob is None:
            self._expected_y_m = 0.0
            return self._nothing(bev, mask, (t0, t1, t2, t3, t4))
        trace = trace_centreline(
            blob.mask,
            grid,
            blob.start_c1,
            heading_rad=blob.start_heading_rad,
            branch=branch,
            settings=self._trace,
        )
        t5 = time.perf_counter()
        self._expected_y_m = float(blob.start_c1[1])
        return self._extract(bev, mask, trace, (t0, t1, t2, t3, t4, t5))

    def _binarize(self, bev: UInt8Image, color: LaneColor) -> tuple[UInt8Image, float]:
        """Quantise and binarise; returns the raw mask and the time quantisation ended.

        Reference: the paper's steps on the image (re-quantised BEV -> HSV ->
        inRange). Fast: the same verdict per occupied colour bin, looked up by
        every pixel (each quantised pixel is one of k colours, so k HSV tests
        decide the whole image).
        """
        if self.quantizer_kind == "reference":
            q = self._reference.quantize(bev)
            t = time.perf_counter()
            palette = self._lane_palette(q.palette_bgr, q.counts, color)
            image = palette.requantize(bev.reshape(-1, 3)).reshape(bev.shape)
            return self._veto(lane_mask(image, color, kernel_px=1), bev, palette, color), t
        index = self._fast.fit(bev)
        t = time.perf_counter()
        hist = self._fast.histogram
        assert hist is not None  # set by fit
        palette = self._lane_palette(self._fast.palette_bgr, self._fast.counts, color)
        verdict, margin = palette.classify_with_margin(hist.colour_bgr)
        # a bin's pixels lie within half its diagonal of the bin centre (scaled by the
        # white balance gains); where the verdict could change inside, decide per pixel
        verdict[margin < self._bin_reach(palette)] = DOUBT
        self._table[hist.occupied] = verdict
        mask = np.take(self._table, index)  # take: a faster gather than fancy indexing
        pixels = np.flatnonzero(mask == DOUBT)
        if len(pixels):
            mask[pixels] = palette.classify(bev.reshape(-1, 3)[pixels])
        return self._veto(mask.reshape(bev.shape[:2]), bev, palette, color), t

    def _veto(
        self, mask: UInt8Image, bev: UInt8Image, palette: LanePalette, color: LaneColor
    ) -> UInt8Image:
        margin = self.settings.hue_veto_margin
        if margin is None:
            return mask
        return veto_off_hue(mask, bev, palette.gains_bgr, color, margin=margin)

    def _bin_reach(self, palette: LanePalette) -> float:
        """Largest distance (balanced colour units) of a pixel from its bin's centre."""
        half_side = (float(1 << (8 - self.settings.fast_lut_bits)) - 1.0) / 2.0
        gb, gg, gr = palette.gains_bgr.tolist()
        return half_side * math.sqrt(gb * gb + gg * gg + gr * gr)

    def _lane_palette(
        self, palette_bgr: NDArray[np.uint8], counts: NDArray[np.int64], color: LaneColor
    ) -> LanePalette:
        return lane_palette(
            palette_bgr,
            counts,
            color,
            floor_bgr=self._floor_bgr,
            max_gain=self.settings.wb_max_gain,
        )

    def _extract(
        self, bev: UInt8Image, mask: UInt8Image, trace: Trace, marks: tuple[float, ...]
    ) -> LaneObservation:
        s = self.settings
        corner = detect_corner(trace.points_c1, s.r_m, self._corner)
        if corner is not None:
            centreline = np.vstack([corner.entry_points, corner.vertex, corner.exit_points])
            waypoints = corner.waypoints
        else:
            centreline = trace.points_c1
            waypoints = circle_waypoints(centreline, s.r_m, max_points=s.max_waypoints)
        straight = (
            corner is None
            and not trace.junctions
            and is_straight(
                centreline,
                tolerance_m=s.straight_tolerance_m,
                min_length_m=s.straight_min_length_m,
            )
        )
        found = len(waypoints) >= 2
        end = time.perf_counter()
        return LaneObservation(
            found,
            bev,
            mask,
            centreline,
            waypoints,
            corner,
            trace.junctions,
            straight,
            _timings((*marks, end)),
        )

    def _nothing(
        self, bev: UInt8Image, mask: UInt8Image, marks: tuple[float, ...]
    ) -> LaneObservation:
        empty = np.zeros((0, 2))
        t = (*marks, marks[-1], marks[-1])
        return LaneObservation(False, bev, mask, empty, empty, None, (), False, _timings(t))


def _timings(t: tuple[float, ...]) -> StageTimings:
    ms = [1000.0 * (b - a) for a, b in itertools.pairwise(t)]
    return StageTimings(*ms)
