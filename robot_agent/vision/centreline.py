"""The lane centreline by circle marching over the lane blob (paper Fig. waypoint extraction).

From the start point (the blob's lowest row centre) a circle of radius
``step_m`` is sampled over the forward fan ``heading +- max_turn_rad``. Where
it crosses the tape the samples form a run; the run's weighted mid-angle is
the lane centre on that circle (for a point on the centre line of a straight
band the crossing is symmetric, and an offset point is pulled back onto it),
so the next point is ``p + step * (cos a, sin a)``. Two or more runs, or one run
much wider than a tape crossing, mean a same-colour junction: the caller's
``branch`` picks the way. Everything runs in C1 metres; the blob is sampled
bilinearly through Eq. 1.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
from numpy.typing import NDArray

from robot_agent.vision.bev import BevGrid, UInt8Image

Branch = Literal["left", "straight", "right"]
BRANCH_SPLIT_RAD = math.radians(40.0)  # runs beyond this off the heading are side branches
GAP_FAN_RAD = math.radians(30.0)  # where the tape may go on beyond a gap


@dataclass(frozen=True, slots=True)
class TraceSettings:
    step_m: float = 0.08
    lane_width_m: float = 0.05
    max_turn_rad: float = math.radians(105.0)
    samples: int = 106  # across the fan: 2 degrees apart
    min_run_fraction: float = 0.4  # runs narrower than this share of a tape crossing are noise
    wide_run_factor: float = 1.7  # runs wider than this many crossings are merged branches
    max_points: int = 40
    gap_steps: int = 4  # a gap in the tape shorter than this many steps is bridged


@dataclass(frozen=True, slots=True)
class Junction:
    """A same-colour branching seen by the tracer."""

    point_c1: tuple[float, float]
    branches: tuple[Branch, ...]
    taken: Branch | None  # None: the requested way is not there, tracing stopped


@dataclass(frozen=True, slots=True)
class Trace:
    points_c1: NDArray[np.float64]  # (N, 2) ordered from the start
    junctions: tuple[Junction, ...]


@dataclass(frozen=True, slots=True)
class _Run:
    lo: int  # first sample index
    hi: int  # last sample index, inclusive
    centre_rad: float  # weighted mid-angle relative to the heading
    width_rad: float

    @property
    def kind(self) -> Branch:
        if self.centre_rad > BRANCH_SPLIT_RAD:
            return "left"
        if self.centre_rad < -BRANCH_SPLIT_RAD:
            return "right"
        return "straight"


@functools.lru_cache(maxsize=8)
def _fan_angles(
    max_turn_rad: float, samples: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The fan's sample angles, [cos; sin] and [-sin; cos] of them (read-only, shared:
    they depend on the settings only, the tracer runs every frame)."""
    offsets = np.linspace(-max_turn_rad, max_turn_rad, samples)
    cos, sin = np.cos(offsets), np.sin(offsets)
    # rows: cos(h + o) = cos h cos o - sin h sin o; cols: sin(h + o) likewise
    out = offsets, np.vstack([cos, sin]), np.vstack([-sin, cos])
    for a in out:
        a.flags.writeable = False
    return out


class _Fan:
    """Precomputed sample angles of the forward fan and the blob sampler."""

    def __init__(self, blob: UInt8Image, grid: BevGrid, settings: TraceSettings) -> None:
        self.blob = blob
        self.grid = grid
        self.s = settings
        self.offsets, self._cs, self._sc = _fan_angles(settings.max_turn_rad, settings.samples)
        self.d_rad = float(self.offsets[1] - self.offsets[0])
        self._crossing: dict[float, float] = {}
        self._on = np.zeros(settings.samples + 2, np.int8)  # on/off of the samples, 0-padded
        # the grid's figures, read on every sample (rows and cols are computed properties)
        self._res, self._x_max, self._y_max = grid.resolution_m, grid.x_max_m, grid.y_max_m
        self._last = np.array([[grid.rows - 1], [grid.cols - 1]], np.float64)

    def crossing_rad(self, radius_m: float) -> float:
        """Angular width of a straight tape crossing a circle of ``radius_m`` at right angles."""
        width = self._crossing.get(radius_m)
        if width is None:
            width = 2.0 * math.asin(min(1.0, self.s.lane_width_m / (2.0 * radius_m)))
            self._crossing[radius_m] = width
        return width

    def sample(
        self, p: NDArray[np.float64], heading: float, radius_m: float
    ) -> NDArray[np.float32]:
        """Blob value (0..1) on the circle around ``p`` at the fan angles; -1 outside the BEV."""
        res = self._res
        ch, sh = math.cos(heading), math.sin(heading)
        scale = radius_m / res
        # row 0: rows (C1 x runs against them), row 1: cols; the fan's angles precomputed
        centre = np.array(
            [[(self._x_max - float(p[0])) / res], [(self._y_max - float(p[1])) / res]]
        )
        rc = centre - scale * (ch * self._cs + sh * self._sc)
        off = (rc < 0) | (rc > self._last)
        outside = off[0] | off[1]
        maps = rc.astype(np.float32)
        values = cv2.remap(
            self.blob,
            maps[1].reshape(1, -1),
            maps[0].reshape(1, -1),
            cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=0,
        )
        out = values.reshape(-1) * np.float32(1.0 / 255.0)
        out[outside] = -1.0
        return out

    def runs(self, values: NDArray[np.float32], radius_m: float) -> list[_Run] | None:
        """Tape crossings on the circle; None if one is cut by the BEV edge (its centre
        would be biased toward the inside, so the lane is only followed up to there)."""
        on = self._on
        on[1:-1] = values > 0.5
        edges = (on[1:] != on[:-1]).nonzero()[0]
        if len(edges) == 0:
            return []
        min_width = self.s.min_run_fraction * self.crossing_rad(radius_m)
        out = []
        for lo, end in zip(edges[0::2], edges[1::2], strict=True):
            hi = int(end) - 1
            a, b = max(0, int(lo) - 1), min(len(values), hi + 2)  # partial edge samples
            if float(values[a:b].min()) < 0.0:
                return None
            right, left = self._edge(values, int(lo), -1), self._edge(values, hi, +1)
            if left - right >= min_width:
                out.append(_Run(int(lo), hi, 0.5 * (right + left), left - right))
        return out

    def _edge(self, values: NDArray[np.float32], i: int, side: int) -> float:
        """Angle where the blob value crosses 0.5 between sample i (on) and i + side (off)."""
        j = i + side
        if j < 0 or j >= len(values):
            return float(self.offsets[i])
        t = (float(values[i]) - 0.5) / max(float(values[i] - values[j]), 1e-6)
        return float(self.offsets[i]) + side * t * self.d_rad

    def is_wide(self, run: _Run) -> bool:
        return run.width_rad > self.s.wide_run_factor * self.crossing_rad(self.s.step_m)

    def window_centre(self, values: NDArray[np.float32], run: _Run, branch: Branch) -> float:
        """Mid-angle of one tape crossing inside a merged run, on the ``branch`` side."""
        n = max(1, round(self.crossing_rad(self.s.step_m) / self.d_rad))
        if branch == "left":
            lo, hi = max(run.lo, run.hi - n + 1), run.hi
        elif branch == "right":
            lo, hi = run.lo, min(run.hi, run.lo + n - 1)
        else:  # straight on: the crossing centred on the current heading
            mid = int(np.argmin(np.abs(self.offsets)))
            lo, hi = max(run.lo, mid - n // 2), min(run.hi, mid + n // 2)
        w = values[lo : hi + 1]
        return float((w * self.offsets[lo : hi + 1]).sum() / max(float(w.sum()), 1e-9))


def _sides(fan: _Fan, p: NDArray[np.float64], heading: float, near: list[_Run]) -> set[Branch]:
    """The ways the tape goes on from here, probed on a circle twice the step.

    Near the junction the branches merge into one wide crossing; one step
    further out they are separate. A corner shows a single way out there.
    """
    far = fan.runs(fan.sample(p, heading, 2.0 * fan.s.step_m), 2.0 * fan.s.step_m)
    if far:
        return {r.kind for r in far}
    kinds = {r.kind for r in near}
    for run in near:
        if fan.is_wide(run):
            kinds |= {_kind(fan.offsets[run.lo]), _kind(fan.offsets[run.hi])}
    return kinds


def _choose(
    fan: _Fan,
    p: NDArray[np.float64],
    heading: float,
    values: NDArray[np.float32],
    runs: list[_Run],
    branch: Branch,
) -> tuple[float | None, tuple[Branch, ...] | None]:
    """Next heading offset (None: the requested way is not there), and the branches
    when this step sees a same-colour junction."""
    if len(runs) == 1 and not fan.is_wide(runs[0]):
        return runs[0].centre_rad, None
    sides = _sides(fan, p, heading, runs)
    junction = len(sides) > 1
    if junction:
        pick: Branch | None = branch if branch in sides else None
        if pick is None and "straight" in sides:
            pick = "straight"
    else:  # a corner or a bulge: the one way on
        pick = next(iter(sides)) if sides else "straight"
    if pick is None:
        return None, tuple(sorted(sides))
    same = [r for r in runs if r.kind == pick and not fan.is_wide(r)]
    if same:
        offset = min(same, key=lambda r: abs(r.centre_rad)).centre_rad
    else:
        widest = max(runs, key=lambda r: r.width_rad)
        offset = fan.window_centre(values, widest, pick)
    return offset, (tuple(sorted(sides)) if junction else None)


def _kind(offset_rad: float) -> Branch:
    if offset_rad > BRANCH_SPLIT_RAD:
        return "left"
    if offset_rad < -BRANCH_SPLIT_RAD:
        return "right"
    return "straight"


def trace_centreline(
    blob: UInt8Image,
    grid: BevGrid,
    start_c1: NDArray[np.float64],
    *,
    heading_rad: float = 0.0,
    branch: Branch = "straight",
    settings: TraceSettings = TraceSettings(),
) -> Trace:
    """March along the blob from ``start_c1``; stop where the tape ends or leaves the BEV.

    Only the first junction uses ``branch``; later ones in the same view go
    straight when they can (the route names one turn at a time).
    """
    fan = _Fan(blob, grid, settings)
    points = np.empty((max(1, settings.max_points), 2))  # the first n rows: the trace
    points[0] = start_c1
    n = 1
    junctions: list[Junction] = []
    heading = heading_rad
    for _ in range(settings.max_points - 1):
        values = fan.sample(points[n - 1], heading, settings.step_m)
        runs = fan.runs(values, settings.step_m)
        if runs is None:
            break
        if not runs:
            bridged = _bridge_gap(fan, points[n - 1], heading)
            if bridged is None:
                break
            points[n] = bridged[0]
            n += 1
            heading = bridged[1]
            continue
        past_first = bool(junctions) and _far_from(junctions[0], points[n - 1], settings.step_m)
        want: Branch = "straight" if past_first else branch
        offset, sides = _choose(fan, points[n - 1], heading, values, runs, want)
        if sides is not None and len(sides) > 1:
            taken = None if offset is None else _kind(offset)
            here = Junction((float(points[n - 1][0]), float(points[n - 1][1])), sides, taken)
            if not junctions or _far_from(junctions[-1], points[n - 1], settings.step_m):
                junctions.append(here)
        if offset is None:
            break
        heading += offset
        nxt = points[n - 1] + settings.step_m * np.array([math.cos(heading), math.sin(heading)])
        if _revisits(points[:n], nxt, settings.step_m):
            break
        points[n] = nxt
        n += 1
    return Trace(points[:n].copy(), tuple(junctions))


def _bridge_gap(
    fan: _Fan, p: NDArray[np.float64], heading: float
) -> tuple[NDArray[np.float64], float] | None:
    """Look past a gap (glare washing out the tape, a worn patch): circles of 2, 3, ...
    ``gap_steps`` steps, within ``GAP_FAN_RAD`` of the heading; the nearest tape
    crossing to straight on wins. Returns the new point and heading.
    """
    s = fan.s
    for k in range(2, s.gap_steps + 1):
        radius = k * s.step_m
        values = fan.sample(p, heading, radius)
        runs = fan.runs(values, radius)
        if runs is None:
            return None  # the circle leaves the BEV: the lane is followed up to here
        ahead = [r for r in runs if abs(r.centre_rad) <= GAP_FAN_RAD]
        if ahead:
            offset = min(ahead, key=lambda r: abs(r.centre_rad)).centre_rad
            direction = heading + offset
            return p + radius * np.array([math.cos(direction), math.sin(direction)]), direction
    return None


def _far_from(junction: Junction, p: NDArray[np.float64], step_m: float) -> bool:
    """Steps within two step lengths of a junction still belong to it."""
    return math.hypot(p[0] - junction.point_c1[0], p[1] - junction.point_c1[1]) > 2.0 * step_m


def _revisits(points: NDArray[np.float64], p: NDArray[np.float64], step_m: float) -> bool:
    """True if ``p`` comes back onto the traced part (a loop of tape, a U-turn in view)."""
    if len(points) < 3:
        return False
    earlier = points[:-2] - p
    return bool(np.hypot(earlier[:, 0], earlier[:, 1]).min() < 0.5 * step_m)
