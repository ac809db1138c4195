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
from typing import Literal, NamedTuple, cast

import cv2
import numpy as np
from numpy.typing import NDArray

from protocol.geometry import FloatArray
from robot_agent.vision.bev import BevGrid, UInt8Image

Branch = Literal["left", "straight", "right"]
BRANCH_SPLIT_RAD = math.radians(40.0)  # runs beyond this off the heading are side branches
GAP_FAN_RAD = math.radians(30.0)  # where the tape may go on beyond a gap
Point = tuple[float, float]  # C1 metres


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


class _Run(NamedTuple):  # a tuple: a dozen are made per frame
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


@dataclass(frozen=True, slots=True)
class _FanGeometry:
    """What the tracer needs of the settings and the grid, computed once for both (read
    on every sample; the tracer runs every frame)."""

    offsets: NDArray[np.float64]  # (samples,) sample angles o relative to the heading
    offset_list: tuple[float, ...]  # the same, indexed one at a time: plain floats
    basis: FloatArray  # (4, 2 samples): see ``fan_geometry``
    last: FloatArray  # (2 samples,) the last column and row, interleaved like the samples
    last_col: float
    last_row: float
    res_m: float
    x_max_m: float
    y_max_m: float


@functools.lru_cache(maxsize=8)
def fan_geometry(settings: TraceSettings, grid: BevGrid) -> _FanGeometry:
    """The fan's sample angles and the basis that turns one 4-vector into the remap
    coordinates of every sample.

    A sample at heading h + o on a circle of s pixels around BEV pixel (row, col)
    = (cr, cc) lies at col = cc - s sin(h + o), row = cr - s cos(h + o) (C1 x runs
    against the rows, y against the columns), so the interleaved (col, row) pairs are
    (cc, cr, -s cos h, -s sin h) @ basis, with basis rows (1, 0), (0, 1),
    (sin o, cos o) and (cos o, -sin o) per sample.
    """
    offsets = np.linspace(-settings.max_turn_rad, settings.max_turn_rad, settings.samples)
    cos, sin = np.cos(offsets), np.sin(offsets)
    basis = np.zeros((4, 2 * settings.samples))
    basis[0, 0::2] = 1.0
    basis[1, 1::2] = 1.0
    basis[2, 0::2], basis[2, 1::2] = sin, cos
    basis[3, 0::2], basis[3, 1::2] = cos, -sin
    last_col, last_row = float(grid.cols - 1), float(grid.rows - 1)
    last = np.tile([last_col, last_row], settings.samples)
    for a in (offsets, basis, last):
        a.flags.writeable = False
    return _FanGeometry(
        offsets,
        tuple(offsets.tolist()),
        basis,
        last,
        last_col,
        last_row,
        grid.resolution_m,
        grid.x_max_m,
        grid.y_max_m,
    )


class _Fan:
    """The forward fan's blob sampler and tape-crossing finder."""

    def __init__(self, blob: UInt8Image, grid: BevGrid, settings: TraceSettings) -> None:
        self.blob = blob
        self.s = settings
        self.g = fan_geometry(settings, grid)
        self.offsets = self.g.offsets
        self.d_rad = self.g.offset_list[1] - self.g.offset_list[0]
        self._crossing: dict[float, float] = {}
        self._on = np.zeros(settings.samples + 2, np.int8)  # on/off of the samples, 0-padded

    def crossing_rad(self, radius_m: float) -> float:
        """Angular width of a straight tape crossing a circle of ``radius_m`` at right angles."""
        width = self._crossing.get(radius_m)
        if width is None:
            width = 2.0 * math.asin(min(1.0, self.s.lane_width_m / (2.0 * radius_m)))
            self._crossing[radius_m] = width
        return width

    def look(
        self, p: Point, heading: float, radius_m: float
    ) -> tuple[NDArray[np.uint8], list[_Run] | None]:
        """The blob on the circle around ``p`` (``sample``) and its tape crossings (``runs``)."""
        values, outside = self.sample(p, heading, radius_m)
        return values, self.runs(values, radius_m, outside)

    def sample(
        self, p: Point, heading: float, radius_m: float
    ) -> tuple[NDArray[np.uint8], NDArray[np.bool_] | None]:
        """Blob value (0..255) on the circle around ``p`` at the fan angles, and which
        samples are outside the BEV (None: none is). One small product and one remap."""
        g = self.g
        row, col = (g.x_max_m - p[0]) / g.res_m, (g.y_max_m - p[1]) / g.res_m
        scale = radius_m / g.res_m
        v = np.array([col, row, -scale * math.cos(heading), -scale * math.sin(heading)])
        cr = v @ g.basis
        remapped = cv2.remap(
            self.blob,
            cr.astype(np.float32).reshape(1, -1, 2),
            None,
            cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=0,
        )
        values = cast("NDArray[np.uint8]", remapped).reshape(-1)
        # the whole circle inside the BEV (the usual step): no sample can be outside
        if scale <= row <= g.last_row - scale and scale <= col <= g.last_col - scale:
            return values, None
        outside = ((cr < 0.0) | (cr > g.last)).reshape(-1, 2).any(axis=1)
        return values, cast("NDArray[np.bool_]", outside)

    def runs(
        self,
        values: NDArray[np.uint8],
        radius_m: float,
        outside: NDArray[np.bool_] | None = None,
    ) -> list[_Run] | None:
        """Tape crossings on the circle; None if one is cut by the BEV edge (its centre
        would be biased toward the inside, so the lane is only followed up to there).

        A sample is on the tape above half the blob value (255 / 2); the run's ends
        are where the value crosses it, linearly between the last on and first off
        sample."""
        on = self._on
        np.greater(values, 127, out=on[1:-1])
        if outside is not None:
            on[1:-1] &= ~outside
        edges = np.flatnonzero(on[1:] != on[:-1]).tolist()
        if not edges:
            return []
        vals: list[int] = values.tolist()
        cut = None if outside is None else outside.tolist()
        min_width = self.s.min_run_fraction * self.crossing_rad(radius_m)
        out = []
        for lo, end in zip(edges[0::2], edges[1::2], strict=True):
            hi = end - 1
            # partial edge samples
            if cut is not None and any(cut[max(0, lo - 1) : hi + 2]):
                return None
            right, left = self._edge(vals, lo, -1), self._edge(vals, hi, +1)
            if left - right >= min_width:
                out.append(_Run(lo, hi, 0.5 * (right + left), left - right))
        return out

    def _edge(self, values: list[int], i: int, side: int) -> float:
        """Angle where the blob value crosses 127.5 between sample i (on) and i + side (off)."""
        j = i + side
        if j < 0 or j >= len(values):
            return self.g.offset_list[i]
        t = (values[i] - 127.5) / (values[i] - values[j])  # on > 127 >= off
        return self.g.offset_list[i] + side * t * self.d_rad

    def is_wide(self, run: _Run) -> bool:
        return run.width_rad > self.s.wide_run_factor * self.crossing_rad(self.s.step_m)

    def window_centre(self, values: NDArray[np.uint8], run: _Run, branch: Branch) -> float:
        """Mid-angle of one tape crossing inside a merged run, on the ``branch`` side."""
        n = max(1, round(self.crossing_rad(self.s.step_m) / self.d_rad))
        if branch == "left":
            lo, hi = max(run.lo, run.hi - n + 1), run.hi
        elif branch == "right":
            lo, hi = run.lo, min(run.hi, run.lo + n - 1)
        else:  # straight on: the crossing centred on the current heading
            mid = int(np.argmin(np.abs(self.offsets)))
            lo, hi = max(run.lo, mid - n // 2), min(run.hi, mid + n // 2)
        w = values[lo : hi + 1].astype(np.float64)  # the weights' scale cancels
        return float((w * self.offsets[lo : hi + 1]).sum() / max(float(w.sum()), 1e-9))

    def offset(self, i: int) -> float:
        """The angle of sample i relative to the heading."""
        return self.g.offset_list[i]


def _sides(fan: _Fan, p: Point, heading: float, near: list[_Run]) -> set[Branch]:
    """The ways the tape goes on from here, probed on a circle twice the step.

    Near the junction the branches merge into one wide crossing; one step
    further out they are separate. A corner shows a single way out there.
    """
    far = fan.look(p, heading, 2.0 * fan.s.step_m)[1]
    if far:
        return {r.kind for r in far}
    kinds = {r.kind for r in near}
    for run in near:
        if fan.is_wide(run):
            kinds |= {_kind(fan.offset(run.lo)), _kind(fan.offset(run.hi))}
    return kinds


def _choose(
    fan: _Fan,
    p: Point,
    heading: float,
    values: NDArray[np.uint8],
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
    step = settings.step_m
    points: list[Point] = [(float(start_c1[0]), float(start_c1[1]))]
    junctions: list[Junction] = []
    heading = heading_rad
    for _ in range(settings.max_points - 1):
        p = points[-1]
        values, runs = fan.look(p, heading, step)
        if runs is None:
            break
        if not runs:
            bridged = _bridge_gap(fan, p, heading)
            if bridged is None:
                break
            points.append(bridged[0])
            heading = bridged[1]
            continue
        past_first = bool(junctions) and _far_from(junctions[0], p, step)
        want: Branch = "straight" if past_first else branch
        offset, sides = _choose(fan, p, heading, values, runs, want)
        if sides is not None and len(sides) > 1:
            taken = None if offset is None else _kind(offset)
            if not junctions or _far_from(junctions[-1], p, step):
                junctions.append(Junction(p, sides, taken))
        if offset is None:
            break
        heading += offset
        nxt = (p[0] + step * math.cos(heading), p[1] + step * math.sin(heading))
        if _revisits(points, nxt, step):
            break
        points.append(nxt)
    return Trace(np.array(points), tuple(junctions))


def _bridge_gap(fan: _Fan, p: Point, heading: float) -> tuple[Point, float] | None:
    """Look past a gap (glare washing out the tape, a worn patch): circles of 2, 3, ...
    ``gap_steps`` steps, within ``GAP_FAN_RAD`` of the heading; the nearest tape
    crossing to straight on wins. Returns the new point and heading.
    """
    s = fan.s
    for k in range(2, s.gap_steps + 1):
        radius = k * s.step_m
        runs = fan.look(p, heading, radius)[1]
        if runs is None:
            return None  # the circle leaves the BEV: the lane is followed up to here
        ahead = [r for r in runs if abs(r.centre_rad) <= GAP_FAN_RAD]
        if ahead:
            offset = min(ahead, key=lambda r: abs(r.centre_rad)).centre_rad
            direction = heading + offset
            return (p[0] + radius * math.cos(direction), p[1] + radius * math.sin(direction)), (
                direction
            )
    return None


def _far_from(junction: Junction, p: Point, step_m: float) -> bool:
    """Steps within two step lengths of a junction still belong to it."""
    return math.hypot(p[0] - junction.point_c1[0], p[1] - junction.point_c1[1]) > 2.0 * step_m


def _revisits(points: list[Point], p: Point, step_m: float) -> bool:
    """True if ``p`` comes back onto the traced part (a loop of tape, a U-turn in view)."""
    near = 0.5 * step_m
    return any(math.hypot(x - p[0], y - p[1]) < near for x, y in points[:-2])
