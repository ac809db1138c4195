"""The D435i depth stream as a front range profile, computed from the chairs on the floor.

A chair is a handful of solids (``chair_solids``), each a rectangle on the floor in
W with a height interval, from its true (as-built) catalog geometry: the caster
tyres and forks, the front frame's uprights above the caster pivots, and the main
wheels as stacked slices (a wheel of radius R is, at height h, a chord of half
length sqrt(R^2 - (h - R)^2)). The other bodies on the floor (``sim.footprints``)
are seen as what they are: robots, beds and carts as boxes over their footprints
(``body_solids``), people as upright cylinders (``cast_circles``). The simulator
models no walls.

A bin's ray leaves the profile frame D at bearing b (plus the robot's mount yaw
error) and meets a solid's footprint at horizontal range d (slab method). The
solid counts if part of its height interval lies in the profile's band and in the
camera's vertical view at d, which for a camera at height z_c pitched down by p
with vertical field of view v spans

    z_bottom(d) = z_c - d tan(p + v/2)  ..  z_top(d) = z_c - d tan(p - v/2)

and the nearest counting solid gives the true range (pitched 40 deg down, the
D435i's view sees the band only to about 1.9 m: farther, its top edge is below the
band's bottom). The reading then has the
stereo pair's errors: range scale error s and noise sigma(d) = sigma_0 + d^2 e / (f B)
(``DepthSpec.range_sigma_m``), flying pixels at silhouettes, holes, rare outliers,
no depth closer than the minimum range or in the invalid band at the image's left
edge (about B / z wide: the left imager sees it, the right one does not), and
``inf`` beyond the maximum range. A frame is computed only when it is read (the
agent reads it while docking and, at a lower rate, while driving: its protective
field) and kept until the next one is due.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import NamedTuple, Protocol

import numpy as np

from protocol.geometry import FloatArray
from protocol.robot import DepthSpec, WheelchairModel
from robot_agent.hardware import RangeProfile
from sim.footprints import Footprint
from sim.robot_body import Pose
from sim.wheelchair import CASTER_WIDTH_M

FORK_WIDTH_M = 0.07  # [m] caster fork blades, outside to outside
FORK_TRAIL_M = 0.045  # [m] the swivel pivot sits this far ahead of the caster axle
FORK_TOP_M = 0.20  # [m] height of the fork crown
FRAME_TUBE_M = 0.025  # [m] front frame upright diameter
SEAT_HEIGHT_M = 0.50  # [m] the front frame's uprights reach the seat rail
MAIN_TYRE_M = 0.035  # [m] main wheel tyre width
SLICE_M = 0.05  # [m] height of one slice of a wheel
FLYING_JUMP_M = 0.05  # [m] neighbouring ranges this far apart make a silhouette
FLYING_SPREAD_M = 0.5  # [m] a flying pixel against open floor lands this far beyond
VIEW_MARGIN_M = 1.5  # [m] chairs farther than max range plus this are not cast


class Solid(NamedTuple):
    """A box on the floor in W: centre, half extents along W's x and y, heights."""

    x_m: float
    y_m: float
    half_x_m: float
    half_y_m: float
    z0_m: float
    z1_m: float


def wheel_slices(x_m: float, y_m: float, radius_m: float, width_m: float) -> list[Solid]:
    """A wheel rolling along W's x as slices: the widest chord of each height interval."""
    slices: list[Solid] = []
    z = 0.0
    while z < 2.0 * radius_m - 1e-9:
        z1 = min(z + SLICE_M, 2.0 * radius_m)
        nearest_axle = min(max(radius_m, z), z1)  # the slice's height closest to the axle
        half = math.sqrt(max(0.0, radius_m**2 - (nearest_axle - radius_m) ** 2))
        slices.append(Solid(x_m, y_m, half, width_m / 2.0, z, z1))
        z = z1
    return slices


class ChairLike(Protocol):
    """A chair as the depth camera needs it: where W is and how it is built."""

    @property
    def pose(self) -> Pose: ...

    @property
    def true_model(self) -> WheelchairModel: ...


def chair_solids(chair: ChairLike) -> list[Solid]:
    """What of a chair a depth camera can see below the seat, in W (true geometry)."""
    m = chair.true_model
    solids: list[Solid] = []
    for side in (1.0, -1.0):
        y = side * m.caster_spacing_m / 2.0
        solids += wheel_slices(m.caster_offset_m, y, m.caster_radius_m, CASTER_WIDTH_M)
        pivot = m.caster_offset_m + FORK_TRAIL_M
        solids.append(
            Solid(
                m.caster_offset_m + FORK_TRAIL_M / 2.0,
                y,
                FORK_TRAIL_M / 2.0,
                FORK_WIDTH_M / 2.0,
                m.caster_radius_m,
                FORK_TOP_M,
            )
        )
        half_tube = FRAME_TUBE_M / 2.0
        solids.append(Solid(pivot, y, half_tube, half_tube, FORK_TOP_M, SEAT_HEIGHT_M))
        track_y = side * m.main_wheel_track_m / 2.0
        solids += wheel_slices(0.0, track_y, m.main_wheel_radius_m, MAIN_TYRE_M)
    return solids


def body_solids(body: Footprint) -> list[Solid]:
    """A box body (robot, bed, cart) as one solid in its own frame."""
    return [Solid(0.0, 0.0, body.half_x_m, body.half_y_m, body.z0_m, body.z1_m)]


def cast_circles(
    spec: DepthSpec,
    directions: FloatArray,
    circles_d: list[tuple[float, float, float, float, float]],
) -> FloatArray:
    """True horizontal range per ray to upright cylinders (cx, cy, r, z0, z1) in D:
    the ray t u meets |t u - c| = r at t = u.c - sqrt((u.c)^2 - |c|^2 + r^2)."""
    best = np.full(directions.shape, np.inf)
    if not circles_d:
        return best
    cyl = np.array(circles_d)  # (M, 5)
    ux, uy = np.cos(directions)[:, None], np.sin(directions)[:, None]
    along = ux * cyl[:, 0] + uy * cyl[:, 1]  # (N, M)
    disc = along**2 - (cyl[:, 0] ** 2 + cyl[:, 1] ** 2) + cyl[:, 2] ** 2
    with np.errstate(invalid="ignore"):
        root = np.sqrt(disc)
    t = np.where(along - root > 0.0, along - root, along + root)  # from inside: the far wall
    hit = (disc >= 0.0) & (t > 0.0)
    d = np.where(hit, t, np.inf)
    low, high = visible_height(spec, np.where(np.isfinite(d), d, 0.0))
    seen = hit & (cyl[:, 3] < high) & (cyl[:, 4] > low)
    return np.minimum(best, np.where(seen, d, np.inf).min(axis=1))


def visible_height(spec: DepthSpec, range_m: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(lowest, highest) height above the floor that the view and the band keep at
    horizontal range d (module docstring)."""
    top_angle = spec.pitch_down_rad - spec.vfov_rad / 2.0
    bottom_angle = spec.pitch_down_rad + spec.vfov_rad / 2.0
    top = spec.mount_z_m - range_m * math.tan(top_angle) if top_angle > 0 else np.inf
    bottom = spec.mount_z_m - range_m * math.tan(min(bottom_angle, math.radians(89.9)))
    return (
        np.maximum(bottom, spec.band_min_height_m),
        np.minimum(top, spec.band_max_height_m),
    )


def cast_ranges(
    spec: DepthSpec, directions: FloatArray, solids_d: list[tuple[Pose, list[Solid]]]
) -> FloatArray:
    """True horizontal range per ray (inf: nothing seen) from D's origin.

    ``directions``: (N,) ray bearings in D; ``solids_d``: per chair, W's pose in D and
    its solids in W. The slab method in each solid's frame: the ray o + t u is inside
    the box while t lies in every axis' [(-h - o)/u, (h - o)/u] interval.
    """
    best = np.full(directions.shape, np.inf)
    for (wx, wy, wyaw), solids in solids_d:
        if not solids:
            continue
        box = np.array(solids)  # (M, 6)
        c, s = math.cos(wyaw), math.sin(wyaw)
        centres = np.stack([wx + c * box[:, 0] - s * box[:, 1], wy + s * box[:, 0] + c * box[:, 1]])
        # in the box frame (rotated by the chair's yaw): origin and ray direction
        ox = -(c * centres[0] + s * centres[1])  # (M,)
        oy = -(-s * centres[0] + c * centres[1])
        ux = np.cos(directions - wyaw)[:, None]  # (N, 1)
        uy = np.sin(directions - wyaw)[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            tx1, tx2 = (-box[:, 2] - ox) / ux, (box[:, 2] - ox) / ux
            ty1, ty2 = (-box[:, 3] - oy) / uy, (box[:, 3] - oy) / uy
        enter = np.maximum(np.minimum(tx1, tx2), np.minimum(ty1, ty2))
        leave = np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2))
        hit = (enter <= leave) & (leave > 0.0)
        d = np.where(hit, np.maximum(enter, 0.0), np.inf)
        low, high = visible_height(spec, np.where(np.isfinite(d), d, 0.0))
        seen = hit & (box[:, 4] < high) & (box[:, 5] > low)
        best = np.minimum(best, np.where(seen, d, np.inf).min(axis=1))
    return best


class DepthSensor:
    """One robot's D435i depth stream as range profiles, with its calibration error."""

    def __init__(self, spec: DepthSpec, *, seed: int) -> None:
        self.spec = spec
        self._rng = np.random.default_rng(seed)
        self.bearings_rad = spec.bearings_rad()
        self.bearing_error_rad = float(self._rng.normal(0.0, spec.bearing_calibration_sigma_rad))
        self.scale = 1.0 + float(self._rng.normal(0.0, spec.scale_calibration_sigma))
        self._frame: RangeProfile | None = None
        self.frames_computed = 0

    def read(
        self,
        t_s: float,
        robot_pose: Pose,
        chairs: Iterable[ChairLike] | Callable[[], Iterable[ChairLike]],
        bodies: Iterable[Footprint] | Callable[[], Iterable[Footprint]] = (),
    ) -> RangeProfile:
        """The newest frame at ``t_s``: computed on the first read after it is due
        (``chairs`` and ``bodies``, if functions, are called only then)."""
        seq = math.floor(t_s * self.spec.rate_hz + 1e-9)
        if self._frame is None or self._frame.seq != seq:
            chair_list = chairs() if callable(chairs) else chairs
            body_list = bodies() if callable(bodies) else bodies
            true = self.true_ranges(robot_pose, chair_list, body_list)
            self._frame = RangeProfile(
                self.bearings_rad.copy(), self._measure(true), seq / self.spec.rate_hz, seq
            )
            self.frames_computed += 1
        return self._frame

    def true_ranges(
        self, robot_pose: Pose, chairs: Iterable[ChairLike], bodies: Iterable[Footprint] = ()
    ) -> FloatArray:
        """Noise-free ranges per bin (inf: nothing in view) at the robot's true pose:
        chairs by their solids, robots, beds and carts as boxes, people as cylinders."""
        spec = self.spec
        x, y, yaw = robot_pose
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = (
            x + c * spec.mount_x_m - s * spec.mount_y_m,
            y + s * spec.mount_x_m + c * spec.mount_y_m,
        )
        reach = spec.max_range_m + VIEW_MARGIN_M

        def in_d(px: float, py: float) -> tuple[float, float]:
            rx, ry = px - dx, py - dy
            return c * rx + s * ry, -s * rx + c * ry

        in_view: list[tuple[Pose, list[Solid]]] = []
        for chair in chairs:
            cx, cy, cyaw = chair.pose
            if math.hypot(cx - dx, cy - dy) > reach:
                continue
            in_view.append(((*in_d(cx, cy), cyaw - yaw), chair_solids(chair)))
        circles: list[tuple[float, float, float, float, float]] = []
        for body in bodies:
            if math.hypot(body.x_m - dx, body.y_m - dy) > reach + body.bound_m:
                continue
            if body.is_circle:
                circles.append((*in_d(body.x_m, body.y_m), body.radius_m, body.z0_m, body.z1_m))
            else:
                pose_d = (*in_d(body.x_m, body.y_m), body.yaw_rad - yaw)
                in_view.append((pose_d, body_solids(body)))
        directions = self.bearings_rad + self.bearing_error_rad
        return np.minimum(
            cast_ranges(spec, directions, in_view), cast_circles(spec, directions, circles)
        )

    def _measure(self, true: FloatArray) -> FloatArray:
        """The stereo pair's reading of the true ranges (module docstring)."""
        spec, rng = self.spec, self._rng
        n = true.shape[0]
        finite = np.isfinite(true)
        d = np.where(finite, true, 0.0)
        sigma = spec.noise_floor_m + d**2 * spec.subpixel_rms / (spec.focal_px * spec.baseline_m)
        out = np.where(finite, d * self.scale + rng.normal(0.0, 1.0, n) * sigma, np.inf)
        out = self._flying_pixels(true, out)
        outliers = rng.random(n) < spec.outlier_prob
        out[outliers] = rng.uniform(spec.min_range_m, spec.max_range_m, np.count_nonzero(outliers))
        floor_m = spec.mount_z_m / math.tan(spec.pitch_down_rad)  # where the optical axis lands
        depth_at = np.where(np.isfinite(out), np.maximum(out, spec.min_range_m), floor_m)
        invalid_band = self.bearings_rad > spec.hfov_rad / 2.0 - spec.baseline_m / depth_at
        holes = rng.random(n) < spec.dropout_prob
        out[holes | invalid_band | (out < spec.min_range_m)] = np.nan
        out[out > spec.max_range_m] = np.inf
        return out

    def _flying_pixels(self, true: FloatArray, out: FloatArray) -> FloatArray:
        """At a silhouette the farther bin sometimes mixes fore- and background."""
        near = np.minimum(true[:-1], true[1:])
        far = np.maximum(true[:-1], true[1:])
        with np.errstate(invalid="ignore"):  # inf - inf where neither bin sees anything
            edge = np.isfinite(near) & (far - near > FLYING_JUMP_M)
        fly = edge & (self._rng.random(edge.shape[0]) < self.spec.flying_pixel_prob)
        for i in np.nonzero(fly)[0]:
            j = i if true[i] > true[i + 1] else i + 1  # the background bin of the pair
            top = min(far[i], near[i] + FLYING_SPREAD_M)
            out[j] = self._rng.uniform(near[i], top) * self.scale
        return out
