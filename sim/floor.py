"""The floor raster: the whole hospital floor as one BGR image at ~1 cm per pixel.

Built once per map (tiles, grout, flecks, stains, lane tapes, fiducials, wall
baseboards; see ``sim.render.tiles`` and ``sim.render.tape``) and shared by
every camera that looks at it. Row 0 is the floor's y = max edge and column 0
its x = 0 edge, so the image reads like a plan with +y up. The pixel (col, row)
has its centre at

    x = (col + 1/2) m_per_px,    y = size_y - (row + 1/2) m_per_px,

i.e. ``world_to_px`` is the affine map S = [[1/m, 0, -1/2], [0, -1/m, size_y/m - 1/2]].

Lighting variants (light pools, shadows; ``sim.lighting``) are derived images
cached on the raster by key, so robots under the same lighting share them.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from protocol.hospital_map import HospitalMap
from sim.render.seeding import rng_for
from sim.render.tape import draw_fiducial, draw_lane, draw_wall
from sim.render.tiles import draw_flecks, draw_stains, tile_albedo

FLOOR_CACHE_SIZE = 2  # maps whose raster ``cached_floor`` keeps in memory


@dataclass(frozen=True, eq=False)
class FloorRaster:
    """The floor as an image; see the module docstring for the pixel convention."""

    image: NDArray[np.uint8]  # H x W x 3 BGR, C-contiguous
    m_per_px: float
    size_m: tuple[float, float]
    build_s: float = 0.0
    _variants: dict[Hashable, NDArray[np.uint8]] = field(default_factory=dict, repr=False)

    @classmethod
    def from_map(cls, hospital: HospitalMap, *, m_per_px: float = 0.01) -> FloorRaster:
        """Draw the floor of ``hospital``; random details are seeded by ``floor.seed``."""
        if not 0.001 <= m_per_px <= 0.1:
            raise ValueError(f"m_per_px must be in [0.001, 0.1] metres, got {m_per_px}")
        start = time.perf_counter()
        spec = hospital.floor
        shape = (math.ceil(spec.size_m[1] / m_per_px), math.ceil(spec.size_m[0] / m_per_px))
        image = tile_albedo(shape, m_per_px, spec, rng_for(spec.seed, 0))
        draw_flecks(image, m_per_px, spec, rng_for(spec.seed, 3))
        draw_stains(image, m_per_px, spec, rng_for(spec.seed, 1))
        _draw_map_features(image, hospital, world_to_px_matrix(spec.size_m[1], m_per_px), m_per_px)
        return cls(image, m_per_px, spec.size_m, build_s=time.perf_counter() - start)

    @property
    def shape_px(self) -> tuple[int, int]:
        """(rows, cols) of the raster."""
        return (int(self.image.shape[0]), int(self.image.shape[1]))

    def world_to_px_matrix(self) -> NDArray[np.float64]:
        """The 3x3 affine S taking homogeneous floor metres to (col, row, 1)."""
        return world_to_px_matrix(self.size_m[1], self.m_per_px)

    def world_to_px(self, xy_m: NDArray) -> NDArray[np.float64]:
        """(N, 2) floor metres -> (N, 2) raster (col, row), floats."""
        return _apply(self.world_to_px_matrix(), xy_m)

    def px_to_world(self, px: NDArray) -> NDArray[np.float64]:
        """(N, 2) raster (col, row) -> (N, 2) floor metres."""
        p = np.asarray(px, dtype=np.float64).reshape(-1, 2)
        return np.column_stack(
            [(p[:, 0] + 0.5) * self.m_per_px, self.size_m[1] - (p[:, 1] + 0.5) * self.m_per_px]
        )

    def variant(self, key: Hashable, build: Callable[[], NDArray[np.uint8]]) -> NDArray[np.uint8]:
        """A derived image (a lighting bake) built once per ``key`` and kept."""
        if key not in self._variants:
            self._variants[key] = np.ascontiguousarray(build())
        return self._variants[key]


def world_to_px_matrix(size_y_m: float, m_per_px: float) -> NDArray[np.float64]:
    """S = [[1/m, 0, -1/2], [0, -1/m, size_y/m - 1/2], [0, 0, 1]] (module docstring)."""
    inv = 1.0 / m_per_px
    return np.array([[inv, 0.0, -0.5], [0.0, -inv, size_y_m * inv - 0.5], [0.0, 0.0, 1.0]])


def _apply(s: NDArray[np.float64], xy_m: NDArray) -> NDArray[np.float64]:
    return np.asarray(xy_m, np.float64).reshape(-1, 2) @ s[:2, :2].T + s[:2, 2]


def _draw_map_features(
    image: NDArray[np.uint8], hospital: HospitalMap, s: NDArray[np.float64], m_per_px: float
) -> None:
    """Tapes over the tiles, then fiducials, then the walls' baseboards on top."""
    seed = hospital.floor.seed
    for i, lane in enumerate(hospital.lanes):
        draw_lane(image, lane, _apply(s, lane.centreline), m_per_px, rng_for(seed, 100 + i))
    for fiducial in hospital.fiducials:
        draw_fiducial(image, fiducial, hospital.fiducial_dictionary, s, m_per_px)
    rng = rng_for(seed, 2)
    for wall in hospital.walls:
        draw_wall(image, _apply(s, np.array(wall.points)), wall.thickness_m / m_per_px, rng)


_FLOOR_CACHE: OrderedDict[tuple[str, float], FloorRaster] = OrderedDict()


def cached_floor(hospital: HospitalMap, *, m_per_px: float = 0.01) -> FloorRaster:
    """``FloorRaster.from_map`` memoised by the map's content (LRU of ``FLOOR_CACHE_SIZE``).

    Several robots of one simulation each build a ``CameraRenderer``; they share
    one raster (~46 MB for a 48 x 32 m floor) instead of drawing it again.
    """
    digest = hashlib.blake2b(hospital.model_dump_json().encode(), digest_size=16).hexdigest()
    key = (digest, m_per_px)
    if key in _FLOOR_CACHE:
        _FLOOR_CACHE.move_to_end(key)
        return _FLOOR_CACHE[key]
    raster = FloorRaster.from_map(hospital, m_per_px=m_per_px)
    _FLOOR_CACHE[key] = raster
    while len(_FLOOR_CACHE) > FLOOR_CACHE_SIZE:
        _FLOOR_CACHE.popitem(last=False)
    return raster
