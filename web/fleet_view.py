"""The dashboard's in-memory picture of the fleet: REST snapshots plus the event stream.

``FleetView`` is plain state, updated only from the dashboard's asyncio loop (the
event pump and the periodic snapshots) and read by the scene and GUI refreshers on
that same loop, so it needs no locks. Time is passed in (``now_s``, a monotonic
clock) so tests control it.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from pydantic import ValidationError

from protocol.floor_objects import FloorSnapshot
from protocol.geometry import FloatArray, Pose2D
from protocol.hospital_map import HospitalMap
from protocol.robot import DEFAULT_WHEELCHAIR, WHEELCHAIR_CATALOG
from web.models import EventEnvelope, RideInfo, RobotInfo, Telemetry, parse_lenient
from web.parts import chair_waiting_at
from web.status import ride_awaits_pickup, ride_has_patient, ride_is_terminal

EventOutcome = Literal["applied", "stale", "unknown_type", "invalid"]
LinkState = Literal["connecting", "live", "reconnecting", "signed out"]

MAX_FINISHED_RIDES = 100  # finished rides kept for the ride table, newest first
CROSS_TRACK_WINDOW_S = 60.0  # [s] history shown in the cross-track plot
TELEMETRY_FRESH_S = 2.0  # [s] while the agent streams, its pose beats the REST row's
FLOOR_STALE_S = 5.0  # [s] a simulator's floor not refreshed this long is no longer shown


@dataclass(frozen=True, slots=True)
class TrailSpec:
    max_points: int = 240
    max_age_s: float = 60.0  # [s] older points are dropped; the fade runs over this time
    min_step_m: float = 0.05  # [m] a new point only after the robot moved this far


class Trail:
    """Where a robot has been: a bounded, time-stamped polyline that fades with age."""

    def __init__(self, spec: TrailSpec = TrailSpec()) -> None:
        self.spec = spec
        self._points: deque[tuple[float, float, float]] = deque(maxlen=spec.max_points)
        self.added = 0  # points ever added: point j of xy() is number first_index + j

    def add(self, now_s: float, x_m: float, y_m: float) -> bool:
        """Append a point unless the robot has not moved ``min_step_m``; a jump of
        more than 2 m (a teleport, a relocalisation) starts the trail afresh."""
        self.prune(now_s)
        if self._points:
            _, last_x, last_y = self._points[-1]
            step_m = math.hypot(x_m - last_x, y_m - last_y)
            if step_m < self.spec.min_step_m:
                return False
            if step_m > 2.0:
                self._points.clear()
        self._points.append((now_s, x_m, y_m))
        self.added += 1
        return True

    def prune(self, now_s: float) -> None:
        while self._points and now_s - self._points[0][0] > self.spec.max_age_s:
            self._points.popleft()

    def __len__(self) -> int:
        return len(self._points)

    @property
    def first_index(self) -> int:
        """The running number of the oldest kept point; stable while points age out,
        so the scene can cut the trail into chunks that do not shift."""
        return self.added - len(self._points)

    def xy(self) -> FloatArray:
        """(N, 2) positions, oldest first."""
        if not self._points:
            return np.zeros((0, 2))
        return np.array([(x, y) for _, x, y in self._points], dtype=np.float64)

    def fade(self, now_s: float) -> FloatArray:
        """(N,) weights in [0, 1]: 1 for a point just added, 0 at ``max_age_s``.

        w = 1 - age / max_age_s, clipped; the scene blends the robot colour into the
        floor colour by w."""
        if not self._points:
            return np.zeros(0)
        ages_s = now_s - np.array([t for t, _, _ in self._points])
        return np.clip(1.0 - ages_s / self.spec.max_age_s, 0.0, 1.0)


class TimeSeries:
    """A bounded (t, value) history, for the cross-track error plot."""

    def __init__(self, window_s: float = CROSS_TRACK_WINDOW_S, max_samples: int = 1200) -> None:
        self.window_s = window_s
        self._samples: deque[tuple[float, float]] = deque(maxlen=max_samples)

    def add(self, now_s: float, value: float) -> None:
        if not math.isfinite(value):
            return
        self._samples.append((now_s, value))
        while self._samples and now_s - self._samples[0][0] > self.window_s:
            self._samples.popleft()

    def arrays(self, now_s: float) -> tuple[FloatArray, FloatArray]:
        """(seconds relative to now (<= 0), values)."""
        if not self._samples:
            return np.zeros(0), np.zeros(0)
        data = np.array(self._samples, dtype=np.float64)
        return data[:, 0] - now_s, data[:, 1]

    def __len__(self) -> int:
        return len(self._samples)


@dataclass(frozen=True, slots=True)
class LiveFigures:
    """A robot's latest numbers: the agent's telemetry where it sent them, else the
    dispatcher's robot row (telemetry is newer; rows are refetched every few seconds)."""

    mode: str | None
    battery_soc: float | None
    speed_mps: float | None
    cross_track_m: float | None


@dataclass(frozen=True, slots=True)
class CameraImages:
    """The last camera thumbnail and lane mask an agent sent (base64, as received).

    Agents send them only while following a lane; docking or charging, the panel
    keeps showing the last ones, with their age."""

    camera_b64: str | None
    mask_b64: str | None
    at_s: float  # [s] when they arrived (FleetView's clock)


@dataclass
class LinkStatus:
    """The dashboard's connection to the dispatcher, shown in the GUI."""

    state: LinkState = "connecting"
    detail: str = ""
    attempts: int = 0


@dataclass
class FleetView:
    trail_spec: TrailSpec = TrailSpec()
    map: HospitalMap | None = None
    map_revision: int = 0
    robots: dict[str, RobotInfo] = field(default_factory=dict)
    rides: dict[str, RideInfo] = field(default_factory=dict)
    telemetry: dict[str, Telemetry] = field(default_factory=dict)
    telemetry_at_s: dict[str, float] = field(default_factory=dict)
    images: dict[str, CameraImages] = field(default_factory=dict)
    poses: dict[str, Pose2D] = field(default_factory=dict)
    trails: dict[str, Trail] = field(default_factory=dict)
    cross_track: dict[str, TimeSeries] = field(default_factory=dict)
    link: LinkStatus = field(default_factory=LinkStatus)
    last_seq: int | None = None
    gap_detected: bool = False
    robots_revision: int = 0
    rides_revision: int = 0
    rejected: deque[str] = field(default_factory=lambda: deque(maxlen=20))
    floor: FloorSnapshot | None = None  # a simulator's people and parked objects (web.floor_feed)
    floor_at_s: float = -math.inf  # when it arrived
    _map_fingerprint: str = ""

    # -- snapshots ---------------------------------------------------------------
    def set_map(self, hmap: HospitalMap) -> bool:
        """Install the map; returns whether it changed (the scene is then rebuilt).

        Maps are compared by their JSON dump: ``==`` on two maps would also compare
        cached numpy centrelines, which has no truth value."""
        fingerprint = hmap.model_dump_json()
        if fingerprint == self._map_fingerprint:
            return False
        self.map = hmap
        self._map_fingerprint = fingerprint
        self.map_revision += 1
        return True

    def load_robots(self, robots: Iterable[RobotInfo], *, now_s: float) -> None:
        """Replace the robot list with a REST snapshot (robots gone from it are dropped)."""
        fresh = {r.id: r for r in robots}
        for gone in set(self.robots) - set(fresh):
            self._forget_robot(gone)
        for robot in fresh.values():
            self._put_robot(robot, now_s=now_s)
        self.robots_revision += 1

    def load_rides(self, rides: Iterable[RideInfo]) -> None:
        """Merge a REST snapshot of rides, keeping the newer copy of each."""
        for ride in rides:
            self._put_ride(ride)
        self._trim_finished()
        self.rides_revision += 1

    def set_floor(self, snapshot: FloorSnapshot, *, now_s: float) -> None:
        """A simulator's newest floor (only a simulator knows where people walk)."""
        self.floor, self.floor_at_s = snapshot, now_s

    def fresh_floor(self, now_s: float) -> FloorSnapshot | None:
        """The simulator's floor, unless it has not been refreshed for ``FLOOR_STALE_S``."""
        return self.floor if now_s - self.floor_at_s <= FLOOR_STALE_S else None

    def start_stream(self) -> None:
        """A new event-stream session: sequence numbers start over."""
        self.last_seq = None
        self.gap_detected = False

    # -- events ------------------------------------------------------------------
    def apply_event(self, envelope: Mapping[str, Any], *, now_s: float) -> EventOutcome:
        """Apply one ``/api/v1/events`` envelope ``{type, seq, at, data}``.

        Events at or below the last applied ``seq`` are stale (a duplicate or a late
        delivery) and ignored; a jump in ``seq`` marks a gap so the client refetches
        the snapshots. Malformed events are counted in ``rejected``, never raised.
        """
        try:
            event = EventEnvelope.model_validate(envelope)
        except ValidationError as exc:
            return self._reject(f"envelope: {exc.errors()[0]['msg']}")
        if event.seq is not None:
            if self.last_seq is not None and event.seq <= self.last_seq:
                return "stale"
            if self.last_seq is not None and event.seq > self.last_seq + 1:
                self.gap_detected = True
            self.last_seq = event.seq
        try:
            return self._dispatch(event, now_s=now_s)
        except ValidationError as exc:
            err = exc.errors()[0]
            where = ".".join(str(p) for p in err["loc"])
            return self._reject(f"{event.type} seq {event.seq}: {where}: {err['msg']}")

    def _dispatch(self, event: EventEnvelope, *, now_s: float) -> EventOutcome:
        if event.type == "robot.updated":
            self._put_robot(RobotInfo.model_validate(event.data), now_s=now_s)
            self.robots_revision += 1
        elif event.type == "ride.updated":
            ride = RideInfo.model_validate(event.data)
            if not self._put_ride(ride):
                return "stale"
            self._trim_finished()
            self.rides_revision += 1
        elif event.type == "robot.telemetry":
            self._put_telemetry(parse_lenient(Telemetry, event.data), now_s=now_s)
        else:
            return "unknown_type"
        return "applied"

    def _reject(self, reason: str) -> EventOutcome:
        self.rejected.append(reason)
        return "invalid"

    # -- state updates -----------------------------------------------------------
    def _put_robot(self, robot: RobotInfo, *, now_s: float) -> None:
        """Store a robot row. Its pose only moves the robot when no telemetry came in
        the last ``TELEMETRY_FRESH_S``: a row can be older than the agent's stream."""
        self.robots[robot.id] = robot
        fresh = now_s - self.telemetry_at_s.get(robot.id, -math.inf) < TELEMETRY_FRESH_S
        if fresh:
            return
        if robot.pose is not None:
            self._move(robot.id, robot.pose.pose(), now_s=now_s)
        if robot.cross_track_m is not None:
            self._series(robot.id).add(now_s, robot.cross_track_m)

    def _put_ride(self, ride: RideInfo) -> bool:
        old = self.rides.get(ride.id)
        if old is not None and ride.version_time() < old.version_time():
            return False
        self.rides[ride.id] = ride
        return True

    def _put_telemetry(self, tel: Telemetry, *, now_s: float) -> None:
        self.telemetry[tel.robot_id] = tel
        self.telemetry_at_s[tel.robot_id] = now_s
        if tel.thumbnail_jpeg_b64 or tel.mask_b64:
            self.images[tel.robot_id] = CameraImages(tel.thumbnail_jpeg_b64, tel.mask_b64, now_s)
        if tel.pose is not None:
            self._move(tel.robot_id, tel.pose.pose(), now_s=now_s)
        if tel.cross_track_m is not None:
            self._series(tel.robot_id).add(now_s, tel.cross_track_m)

    def _move(self, robot_id: str, pose: Pose2D, *, now_s: float) -> None:
        if not (math.isfinite(pose.x_m) and math.isfinite(pose.y_m)):
            return
        self.poses[robot_id] = pose
        self.trails.setdefault(robot_id, Trail(self.trail_spec)).add(now_s, pose.x_m, pose.y_m)

    def _series(self, robot_id: str) -> TimeSeries:
        return self.cross_track.setdefault(robot_id, TimeSeries())

    def _forget_robot(self, robot_id: str) -> None:
        tables = (self.robots, self.telemetry, self.telemetry_at_s, self.poses, self.trails)
        for table in (*tables, self.cross_track, self.images):
            table.pop(robot_id, None)

    def _trim_finished(self) -> None:
        finished = sorted(
            (r for r in self.rides.values() if ride_is_terminal(r.status)),
            key=RideInfo.version_time,
            reverse=True,
        )
        for ride in finished[MAX_FINISHED_RIDES:]:
            del self.rides[ride.id]

    # -- queries -----------------------------------------------------------------
    def active_rides(self) -> list[RideInfo]:
        """Rides not yet finished, urgent first, then oldest first."""
        active = [r for r in self.rides.values() if not ride_is_terminal(r.status)]
        return sorted(active, key=lambda r: (r.priority != "urgent", r.created_time()))

    def recent_finished_rides(self, limit: int) -> list[RideInfo]:
        done = [r for r in self.rides.values() if ride_is_terminal(r.status)]
        return sorted(done, key=RideInfo.version_time, reverse=True)[:limit]

    def live_figures(self, robot_id: str) -> LiveFigures:
        robot = self.robots.get(robot_id)
        tel = self.telemetry.get(robot_id)

        def pick(name: str) -> Any:
            value = getattr(tel, name, None) if tel is not None else None
            return value if value is not None else getattr(robot, name, None)

        return LiveFigures(
            mode=pick("mode"),
            battery_soc=pick("battery_soc"),
            speed_mps=pick("speed_mps"),
            cross_track_m=pick("cross_track_m"),
        )

    def docked_chair(self, robot_id: str) -> str | None:
        """The wheelchair model docked on a robot, or None. The agent's telemetry
        says so when it reports a chair; otherwise a ride with the patient on
        board (towing, undocking) implies it."""
        tel = self.telemetry.get(robot_id)
        if tel is not None and tel.wheelchair is not None:
            docked = tel.wheelchair.docked
            return (tel.wheelchair.model or DEFAULT_WHEELCHAIR) if docked else None
        robot = self.robots.get(robot_id)
        ride = self.rides.get(robot.ride_id or "") if robot is not None else None
        if ride is not None and ride_has_patient(ride.status):
            return ride.wheelchair_model or DEFAULT_WHEELCHAIR
        return None

    def waiting_chairs(self) -> dict[str, tuple[Pose2D, str]]:
        """Per ride whose patient still waits at the pickup: the chair pose ``G_T_W``
        there and its model. A chair the ride's robot reports docked is not waiting."""
        out: dict[str, tuple[Pose2D, str]] = {}
        if self.map is None:
            return out
        for ride in self.active_rides():
            if not ride_awaits_pickup(ride.status) or self.docked_chair(ride.robot_id or ""):
                continue
            try:
                station = self.map.station(ride.pickup)
            except KeyError:
                continue
            model = WHEELCHAIR_CATALOG.get(ride.wheelchair_model or DEFAULT_WHEELCHAIR)
            model = model or WHEELCHAIR_CATALOG[DEFAULT_WHEELCHAIR]
            out[ride.id] = (chair_waiting_at(station.pose.pose(), model), model.name)
        return out

    def robot_ids(self) -> list[str]:
        """Robots in a stable display order (by name, then id)."""
        return sorted(self.robots, key=lambda rid: (self.robots[rid].label, rid))
