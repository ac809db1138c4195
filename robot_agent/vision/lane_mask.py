"""HSV hue-range binarisation of the quantised BEV (paper Sec. 3.1.1, Algorithm 1 steps 3-4).

OpenCV's 8-bit hue runs 0..179 (degrees / 2). Red straddles the wrap at 0/180,
so a colour holds a tuple of inclusive hue ranges that are OR'ed: red is
``((172, 179), (0, 8))``. A pixel is lane when its hue falls in a range and its
saturation and value reach the minimums (grey floor, grout and glare are
unsaturated; shadows are dark).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from protocol.errors import TowFleetError
from robot_agent.vision.bev import UInt8Image

HUE_PERIOD = 180  # OpenCV 8-bit hue units per turn

HueRange = tuple[int, int]

# name -> (hue centre, half width) in OpenCV hue units, for tapes of the usual
# wayfinding colours; maps should calibrate from their own RGB (``calibrate``).
DEFAULT_HUES: dict[str, tuple[int, int]] = {
    "red": (0, 8),
    "orange": (14, 5),
    "yellow": (28, 8),
    "green": (62, 22),
    "blue": (108, 16),
    "purple": (145, 16),
}
DEFAULT_S_MIN = 60  # [0..255] minimum saturation of a lane colour (after white balance)
DEFAULT_V_MIN = 50  # [0..255] minimum value (brightness) of a lane pixel
NO_CAP = 255  # a floor cap that lowers no floor


class LaneColorError(TowFleetError, ValueError):
    """An unknown colour name or an impossible hue range."""


def hue_ranges_around(centre: int, half_width: int) -> tuple[HueRange, ...]:
    """Inclusive hue ranges covering ``centre +- half_width``, split at the 0/180 wrap."""
    if not 0 <= half_width < HUE_PERIOD // 2:
        raise LaneColorError(f"hue half width must be in [0, 90), got {half_width}")
    lo, hi = centre - half_width, centre + half_width
    if lo < 0:
        return ((lo + HUE_PERIOD, HUE_PERIOD - 1), (0, hi))
    if hi >= HUE_PERIOD:
        return ((lo, HUE_PERIOD - 1), (0, hi - HUE_PERIOD))
    return ((lo, hi),)


def rgb_to_hsv(rgb: tuple[int, int, int]) -> tuple[int, int, int]:
    """OpenCV HSV (h 0..179, s, v 0..255) of one 8-bit RGB colour."""
    pixel = np.array([[[rgb[2], rgb[1], rgb[0]]]], dtype=np.uint8)
    h, s, v = cv2.cvtColor(pixel, cv2.COLOR_BGR2HSV)[0, 0]
    return int(h), int(s), int(v)


def hue_distance(a: int, b: int) -> int:
    """Shortest distance between two hues on the 180-unit circle."""
    d = abs(a - b) % HUE_PERIOD
    return min(d, HUE_PERIOD - d)


@dataclass(frozen=True, slots=True)
class LaneColor:
    """The colour the agent is told to follow, as HSV acceptance ranges.

    ``s_min`` and ``v_min`` are the saturation and value floors of ``accepts`` and
    ``binarize_hsv``. The lane pipeline sets them from its settings (``with_floors``,
    ``VisionSettings.s_min`` and ``v_min``). ``floor_caps`` bound them for a pale
    tape: half its own saturation and value (``from_rgb``), so that its nominal
    colour always passes whatever floors are asked for.
    """

    name: str
    hue_ranges: tuple[HueRange, ...]
    s_min: int = DEFAULT_S_MIN
    v_min: int = DEFAULT_V_MIN
    floor_caps: tuple[int, int] = (NO_CAP, NO_CAP)  # (saturation, value)

    def __post_init__(self) -> None:
        if not self.hue_ranges:
            raise LaneColorError(f"lane colour {self.name!r} has no hue range")
        for lo, hi in self.hue_ranges:
            if not 0 <= lo <= hi < HUE_PERIOD:
                raise LaneColorError(
                    f"lane colour {self.name!r}: hue range ({lo}, {hi}) must satisfy "
                    f"0 <= lo <= hi <= {HUE_PERIOD - 1}"
                )

    @classmethod
    def named(cls, name: str) -> LaneColor:
        """A default for a common tape colour (red, orange, yellow, green, blue, purple)."""
        try:
            centre, half = DEFAULT_HUES[name]
        except KeyError:
            known = ", ".join(DEFAULT_HUES)
            raise LaneColorError(
                f"unknown lane colour {name!r} (defaults exist for: {known}); "
                "calibrate it from the map's lane RGB with LaneColor.from_rgb"
            ) from None
        return cls(name, hue_ranges_around(centre, half))

    @classmethod
    def from_rgb(
        cls,
        name: str,
        rgb: tuple[int, int, int],
        *,
        hue_margin: int,
        s_min: int = DEFAULT_S_MIN,
        v_min: int = DEFAULT_V_MIN,
    ) -> LaneColor:
        """Calibrate from the tape's nominal RGB: its hue +- margin.

        A pale tape lowers the floors to half its own saturation and value
        (``floor_caps``) so that the nominal colour always passes.
        """
        h, s, v = rgb_to_hsv(rgb)
        tape = cls(name, hue_ranges_around(h, hue_margin), floor_caps=(s // 2, v // 2))
        return tape.with_floors(s_min, v_min)

    def with_floors(self, s_min: int, v_min: int) -> LaneColor:
        """This colour with the floors ``s_min`` and ``v_min``, each lowered to its cap."""
        s_cap, v_cap = self.floor_caps
        s_floor, v_floor = min(s_min, s_cap), min(v_min, v_cap)
        if (s_floor, v_floor) == (self.s_min, self.v_min):
            return self
        return dataclasses.replace(self, s_min=s_floor, v_min=v_floor)

    def accepts(self, hsv: NDArray[np.uint8]) -> NDArray[np.bool_]:
        """Per-row acceptance of an (N, 3) array of HSV triples."""
        h, s, v = hsv[:, 0], hsv[:, 1], hsv[:, 2]
        in_hue = np.zeros(len(hsv), dtype=bool)
        for lo, hi in self.hue_ranges:
            in_hue |= (h >= lo) & (h <= hi)
        return in_hue & (s >= self.s_min) & (v >= self.v_min)


def calibrate(
    named_rgb: dict[str, tuple[int, int, int]],
    *,
    max_margin: int,
    s_min: int = DEFAULT_S_MIN,
    v_min: int = DEFAULT_V_MIN,
) -> dict[str, LaneColor]:
    """Lane colours for every tape on a map, hue ranges kept apart.

    Each margin is ``max_margin`` or, if smaller, one unit less than half the hue
    distance to the nearest other tape, so two tapes never share a hue.
    """
    hues = {name: rgb_to_hsv(rgb)[0] for name, rgb in named_rgb.items()}
    out: dict[str, LaneColor] = {}
    for name, rgb in named_rgb.items():
        others = [hue_distance(hues[name], h) for n, h in hues.items() if n != name]
        margin = min([max_margin, *[(d - 1) // 2 for d in others]])
        if margin < 1:
            raise LaneColorError(
                f"lane colours {name!r} and another tape have the same hue; "
                "the camera cannot tell them apart"
            )
        out[name] = LaneColor.from_rgb(name, rgb, hue_margin=margin, s_min=s_min, v_min=v_min)
    return out


def binarize_hsv(hsv: UInt8Image, color: LaneColor) -> UInt8Image:
    """``cv2.inRange`` per hue range, OR'ed: 255 where lane, 0 elsewhere."""
    mask = np.zeros(hsv.shape[:2], np.uint8)
    for lo, hi in color.hue_ranges:
        part = cv2.inRange(hsv, (lo, color.s_min, color.v_min), (hi, 255, 255))
        mask = np.asarray(cv2.bitwise_or(mask, part), np.uint8)
    return mask


def palette_lane_flags(palette_bgr: NDArray[np.uint8], color: LaneColor) -> NDArray[np.uint8]:
    """255 for each centroid colour the lane colour accepts, else 0 (length k).

    Quantisation makes every pixel one of k colours, so HSV conversion and the
    hue test of the whole quantised image equal those of its k-entry palette.
    """
    hsv = np.asarray(cv2.cvtColor(palette_bgr.reshape(1, -1, 3), cv2.COLOR_BGR2HSV), np.uint8)
    hsv = hsv.reshape(-1, 3)
    return np.where(color.accepts(hsv), 255, 0).astype(np.uint8)


def hue_outside(hues: NDArray[np.uint8], color: LaneColor) -> NDArray[np.int64]:
    """How far (hue units, on the circle) each hue lies outside ``color``'s ranges; 0 inside."""
    h = hues.astype(np.int64)
    best = np.full(h.shape, HUE_PERIOD, np.int64)
    for lo, hi in color.hue_ranges:
        inside = (h >= lo) & (h <= hi)
        d_lo, d_hi = (lo - h) % HUE_PERIOD, (h - hi) % HUE_PERIOD
        best = np.minimum(best, np.where(inside, 0, np.minimum(d_lo, d_hi)))
    return best


def veto_off_hue(
    mask: UInt8Image,
    image_bgr: UInt8Image,
    gains_bgr: NDArray[np.float64],
    color: LaneColor,
    *,
    margin: int,
) -> UInt8Image:
    """``mask`` without the lane pixels whose own colour is plainly another hue.

    K-means gives a pixel its cluster's verdict. Glare bleaches two close tapes
    (green beside teal) toward one pale cluster whose hue sits at the followed
    colour's edge, and the partner tape's pixels take the lane verdict with it. A
    pixel saturated enough for its hue to be read (``color.s_min``, after the white
    balance ``gains_bgr``) whose hue is more than ``margin`` outside the colour's
    ranges is not lane; pale or mixed pixels keep their cluster's verdict.
    """
    lane = np.flatnonzero(mask.reshape(-1))
    if not len(lane):
        return mask
    balanced = image_bgr.reshape(-1, 3)[lane].astype(np.float64) * gains_bgr
    pixels = np.clip(np.rint(balanced), 0, 255).astype(np.uint8).reshape(-1, 1, 3)
    hsv = np.asarray(cv2.cvtColor(pixels, cv2.COLOR_BGR2HSV), np.uint8).reshape(-1, 3)
    off = (hue_outside(hsv[:, 0], color) > margin) & (hsv[:, 1] >= color.s_min)
    if not off.any():
        return mask
    out = mask.copy().reshape(-1)
    out[lane[off]] = 0
    return out.reshape(mask.shape)


@functools.lru_cache(maxsize=4)
def _ellipse(kernel_px: int) -> UInt8Image:
    return np.asarray(cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (kernel_px, kernel_px)))


def clean_mask(mask: UInt8Image, kernel_px: int) -> UInt8Image:
    """Light morphology: opening drops specks, closing bridges grout across the tape."""
    if kernel_px <= 1:
        return mask
    kernel = _ellipse(kernel_px)
    opened = cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel)
    return np.asarray(cv2.morphologyEx(opened, cv2.MORPH_CLOSE, kernel), np.uint8)


def lane_mask(quantized_bgr: UInt8Image, color: LaneColor, *, kernel_px: int) -> UInt8Image:
    """The paper's steps on an image: BGR -> HSV -> hue-range binarisation -> morphology."""
    hsv = np.asarray(cv2.cvtColor(quantized_bgr, cv2.COLOR_BGR2HSV), np.uint8)
    return clean_mask(binarize_hsv(hsv, color), kernel_px)


def mask_iou(a: UInt8Image, b: UInt8Image) -> float | None:
    """Intersection over union of two binary masks; None when both are empty."""
    on_a, on_b = a > 0, b > 0
    union = int(np.count_nonzero(on_a | on_b))
    if union == 0:
        return None
    return int(np.count_nonzero(on_a & on_b)) / union
