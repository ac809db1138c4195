"""From the plan's canonical frame (corridor along +x, lobby west) to the map's.

One of the rectangle's symmetries: mirror in x, mirror in y, and a transpose when
the floor asked for is taller than wide. Each is an isometry, so lengths, radii
and clearances carry over; a mirror turns every left turn into a right one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class Frame:
    canonical_m: tuple[float, float]  # (x, y) extent in the canonical frame
    mirror_x: bool
    mirror_y: bool
    transpose: bool

    @classmethod
    def drawn(cls, size_m: tuple[float, float], rng: np.random.Generator) -> Frame:
        """A random symmetry for a floor of ``size_m`` (the map's x, y)."""
        w, h = size_m
        flips = rng.random(2) < 0.5
        return cls((max(w, h), min(w, h)), bool(flips[0]), bool(flips[1]), h > w)

    @property
    def size_m(self) -> tuple[float, float]:
        lx, ly = self.canonical_m
        return (ly, lx) if self.transpose else (lx, ly)

    def point(self, x: float, y: float) -> tuple[float, float]:
        lx, ly = self.canonical_m
        x, y = (lx - x if self.mirror_x else x), (ly - y if self.mirror_y else y)
        return (y, x) if self.transpose else (x, y)

    def rect(self, x0: float, y0: float, x1: float, y1: float) -> tuple[float, float, float, float]:
        (ax, ay), (bx, by) = self.point(x0, y0), self.point(x1, y1)
        return (min(ax, bx), min(ay, by), max(ax, bx), max(ay, by))
