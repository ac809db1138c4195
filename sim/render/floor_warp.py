"""The floor raster -> frame warp with the exposure and white-balance gains.

The frame sees about 1.6 x 1 m of floor: a few tens of thousands of raster
pixels (1 cm) magnified to 640 x 480 (1-5 mm per frame pixel). So the work that
does not need frame resolution runs on the raster window instead:

- the window W is the bounding box of the frame corners' images M [u, v, 1]^T
  (a homography with W > 0 over the image maps the rectangle to the convex
  quadrilateral of its corners), plus the bilinear neighbour and a margin;
  clipped to the raster, so samples past the floor's edge still read the
  constant border, as they did from the whole raster;
- the gains g_c multiply W before the warp, not the frame after it. Bilinear
  interpolation is linear, interp(g s) = g interp(s), so this is the same frame
  up to where the rounding to 8 bits falls (at most a level or two), as long as
  g_c s <= 255 on W: a sensor saturates on the interpolated irradiance, so
  where g_c max(W) would clip, the gains are applied after the warp instead;
- W is warped as 4 channels: OpenCV's bilinear remap has a vector path for
  4 x 8 bit that makes the warp ~25 % cheaper than with 3, even after dropping
  the fourth channel again.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from sim.render.arrays import u8

WINDOW_MARGIN_PX = 2  # raster pixels beyond the bilinear neighbours of the corner samples
SATURATION_LIMIT = 255.5  # g s below this rounds to at most 255: nothing clips


class FloorWarp:
    """``render(M, gains)``: the gained BGR frame of ``source`` through M (frame px -> raster px)."""

    def __init__(
        self,
        source: NDArray[np.uint8],
        size_wh: tuple[int, int],
        outside_bgr: tuple[int, int, int],
    ) -> None:
        self._source = source
        self._size = size_wh
        self._outside = np.array(outside_bgr, np.float64)
        w, h = size_wh
        # the outermost sample points (pixel centres) of the frame
        self._corner_uv = [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1)]

    def window(self, m: NDArray[np.float64]) -> tuple[int, int, int, int]:
        """(x0, y0, x1, y1): the raster pixels the warp through ``m`` can read, clipped."""
        # four points: plain floats beat numpy's per-call overhead here
        (a, b, c), (d, e, f), (g, h, i) = m.tolist()
        xs, ys = [], []
        for u, v in self._corner_uv:
            w = g * u + h * v + i
            xs.append((a * u + b * v + c) / w)
            ys.append((d * u + e * v + f) / w)
        rows, cols = self._source.shape[:2]
        pad = WINDOW_MARGIN_PX
        x0, y0 = max(0, math.floor(min(xs)) - pad), max(0, math.floor(min(ys)) - pad)
        x1 = min(cols, math.floor(max(xs)) + 2 + pad)
        y1 = min(rows, math.floor(max(ys)) + 2 + pad)
        return x0, y0, x1, y1

    def render(self, m: NDArray[np.float64], gains_bgr: NDArray[np.float64]) -> NDArray[np.uint8]:
        """The frame: bilinear warp of the raster through ``m``, times ``gains_bgr``."""
        x0, y0, x1, y1 = self.window(m)
        border = np.clip(np.round(self._outside * gains_bgr), 0, 255)
        w, h = self._size
        if x1 <= x0 or y1 <= y0:  # the whole view is past the floor's edge
            return np.broadcast_to(border.astype(np.uint8), (h, w, 3)).copy()
        patch = self._source[y0:y1, x0:x1]
        gain = np.diag(gains_bgr).astype(np.float32)
        peak = float(cv2.minMaxLoc(patch.reshape(y1 - y0, -1))[1])
        before = float(gains_bgr.max()) * peak < SATURATION_LIMIT
        if before:
            patch = u8(cv2.transform(patch, gain))
        shifted = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]]) @ m
        value = (*(border if before else self._outside).tolist(), 0.0)
        frame = u8(
            cv2.cvtColor(
                cv2.warpPerspective(
                    cv2.cvtColor(patch, cv2.COLOR_BGR2BGRA),
                    shifted,
                    self._size,
                    flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                    borderMode=cv2.BORDER_CONSTANT,
                    borderValue=value,
                ),
                cv2.COLOR_BGRA2BGR,
            )
        )
        if not before:
            cv2.transform(frame, gain, dst=frame)
        return frame
