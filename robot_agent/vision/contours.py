"""Lane blobs from the binary mask (paper Algorithm 1 step 5, ``findContour``).

Only the followed colour is in the mask, so parallel tapes of other colours
never compete; what remains is choosing among same-colour blobs (a second
strip of the same tape, a stray patch) the one nearest to where the lane was
expected: the previous frame's lateral offset at the near edge, or the bottom
centre when there is none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from robot_agent.vision.bev import BevGrid, UInt8Image

Contour = NDArray[np.int32]  # (M, 1, 2) OpenCV points (col, row)


@dataclass(frozen=True, slots=True)
class LaneBlob:
    """The chosen lane blob and the start of its centreline.

    ``mask`` holds every blob of the followed colour, holes filled, so that the
    tracer can bridge a gap (glare, wear) into the next piece of the same tape.
    """

    mask: UInt8Image
    contour: Contour
    start_c1: NDArray[np.float64]  # (2,) centre of the blob's lowest row, C1 metres
    start_heading_rad: float  # direction the tape leaves the start in, C1
    area_px: float


def find_blobs(mask: UInt8Image, *, min_area_px: float) -> list[Contour]:
    """External contours of the mask whose area reaches ``min_area_px``."""
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    return [np.asarray(c, np.int32) for c in contours if cv2.contourArea(c) >= min_area_px]


def select_blob(contours: list[Contour], expected_rc: tuple[float, float]) -> int:
    """Index of the contour nearest to ``expected_rc`` (row, col); inside counts as 0."""
    point = (float(expected_rc[1]), float(expected_rc[0]))
    distances = [max(0.0, -cv2.pointPolygonTest(c, point, True)) for c in contours]
    return int(np.argmin(distances))


def lowest_row_centre(blob: UInt8Image, expected_col: float) -> tuple[float, float]:
    """(row, col) centre of the run in the blob's lowest row nearest ``expected_col``.

    The paper starts the waypoints at "the pixel in the lowermost row of the image
    that belongs to the contour"; the run's centre is the lane centre there.
    """
    rows = np.flatnonzero(blob.any(axis=1))
    row = int(rows[-1])
    on = np.concatenate([[0], (blob[row] > 0).astype(np.int8), [0]])
    edges = np.flatnonzero(np.diff(on))
    starts, ends = edges[0::2], edges[1::2] - 1
    centres = (starts + ends) / 2.0
    return float(row), float(centres[np.argmin(np.abs(centres - expected_col))])


def lane_blob(
    mask: UInt8Image,
    grid: BevGrid,
    *,
    expected_y_m: float,
    min_area_px: float,
    reach_m: float = 0.08,
) -> LaneBlob | None:
    """The followed lane's blob, holes filled (glare can punch holes in the tape)."""
    contours = find_blobs(mask, min_area_px=min_area_px)
    if not contours:
        return None
    expected_rc = grid.c1_to_bev(np.array([grid.x_min_m, expected_y_m]))[0]
    best = contours[select_blob(contours, (expected_rc[0], expected_rc[1]))]
    chosen = np.zeros_like(mask)
    cv2.drawContours(chosen, [best], 0, 255, thickness=cv2.FILLED)
    start_rc = lowest_row_centre(chosen, float(expected_rc[1]))
    start_c1 = grid.bev_to_c1(np.array(start_rc))[0]
    heading = start_heading(chosen, start_rc, grid, reach_m=reach_m)
    if len(contours) == 1:  # the usual frame: every blob is the chosen one
        filled = chosen
    else:
        filled = np.zeros_like(mask)
        cv2.drawContours(filled, contours, -1, 255, thickness=cv2.FILLED)
    return LaneBlob(filled, best, start_c1, heading, float(cv2.contourArea(best)))


def start_heading(
    blob: UInt8Image, start_rc: tuple[float, float], grid: BevGrid, *, reach_m: float
) -> float:
    """Direction (C1) from the start to the centroid of the blob within ``reach_m`` of it.

    A tape entering the view at a slant leaves the start at that slant; the
    tracer starts looking there, and a gap right after the start is bridged
    along it rather than straight ahead.
    """
    reach = reach_m / grid.resolution_m
    r0, c0 = start_rc
    top = max(0, int(r0 - reach))
    rows, cols = np.nonzero(blob[top : int(r0) + 1])
    rows = rows + top
    near = (rows - r0) ** 2 + (cols - c0) ** 2 <= reach * reach
    if np.count_nonzero(near) < 2:
        return 0.0
    d_row, d_col = float(rows[near].mean() - r0), float(cols[near].mean() - c0)
    if math.hypot(d_row, d_col) < 1.0:
        return 0.0
    return math.atan2(-d_col, -d_row)  # C1 x runs against rows, y against columns
