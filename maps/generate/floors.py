"""Floor appearances of generated hospitals: light or dark tiles, checkered tiles,
speckled sheet vinyl (``floor.checker_rgb`` and ``floor.flecks`` of the map format).

Every colour is unsaturated, as hospital floors are, so no floor colour passes the
agent's saturation floor for a tape.
"""

from __future__ import annotations

from typing import Any, Literal, get_args

import numpy as np

FloorStyle = Literal["light", "dark", "checkered", "speckled"]
FLOOR_STYLES: tuple[str, ...] = get_args(FloorStyle)


def _grey(rng: np.random.Generator, lo: int, hi: int, tint: int = 8) -> list[int]:
    """A near-grey colour of brightness lo..hi with a small warm or cool tint, at most
    8 % of the brightness (saturation below 0.16)."""
    v = int(rng.integers(lo, hi + 1))
    most = min(tint, int(0.08 * v))
    t = int(rng.integers(-most, most + 1))
    return [int(np.clip(c, 0, 255)) for c in (v + t, v, v - t)]


def floor_appearance(style: FloorStyle, rng: np.random.Generator) -> dict[str, Any]:
    """The appearance fields of a map's ``floor`` for ``style``."""
    tile = float(rng.choice([0.3, 0.4, 0.5, 0.6]))
    stains = round(float(rng.uniform(0.01, 0.08)), 3)
    if style == "light":
        return {
            "tile_size_m": tile,
            "tile_rgb": _grey(rng, 190, 225),
            "stain_density_per_m2": stains,
        }
    if style == "dark":
        return {
            "tile_size_m": tile,
            "tile_rgb": _grey(rng, 55, 95, tint=6),
            "grout_rgb": _grey(rng, 100, 130, tint=4),
            "stain_density_per_m2": stains,
        }
    if style == "checkered":
        return {
            "tile_size_m": tile,
            "tile_rgb": _grey(rng, 195, 225),
            "checker_rgb": _grey(rng, 60, 130),
            "tile_rgb_jitter": 4,
            "stain_density_per_m2": stains,
        }
    return {  # speckled sheet vinyl: wide welded sheets, flecks of a few muted colours
        "tile_size_m": 2.0,
        "tile_rgb": _grey(rng, 150, 200),
        "grout_width_m": 0.003,
        "tile_rgb_jitter": 3,
        "flecks": {
            "density_per_m2": float(rng.integers(600, 1600)),
            "size_m": round(float(rng.uniform(0.008, 0.015)), 3),
            "rgb": [_grey(rng, 20, 250, tint=12) for _ in range(int(rng.integers(2, 5)))],
        },
        "stain_density_per_m2": stains,
    }
