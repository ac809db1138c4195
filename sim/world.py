"""The simulated hospital floor: robots, wheelchairs, chargers and one fixed-step clock.

``World.step`` advances everything by ``dt_s``. Per robot, in order: the motors
approach their commands (rate limits), the wheels' twist M+ Omega is projected
onto the towing constraint if a chair is coupled, the pose is integrated
exactly, the chair is carried (or the coupling tears), the docking mechanism
acts, then the pose sensor, battery, ground-truth tracker and camera shutter.
Events (``SimEvent``) are appended to ``World.events`` in the order they happen.

Only ``sim.hardware.SimHardware`` is handed to an agent; everything here is
truth and stays on the simulator's side.
"""

from __future__ import annotations

import math
import random
from typing import TYPE_CHECKING, Any

from protocol.errors import TowFleetError
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap, Lane
from protocol.robot import WHEELCHAIR_CATALOG, RobotSpec
from robot_agent.hardware import RangeProfile, RangerReading
from sim.battery import Battery, BatteryDepleted, parked_on_charger
from sim.camera_feed import CameraFeed
from sim.clock import DEFAULT_DT_S, SimClock
from sim.contacts import Collision
from sim.depth import DepthSensor
from sim.docking import DockFault, DockingMechanism, DockOutcome
from sim.floor_bodies import CAMERA_REACH_M, VIEW_RANGE_M, FloorBodies
from sim.footprints import Footprint, chair_footprint, clearance_m, robot_footprint
from sim.mecanum import Twist
from sim.pose_sensor import PoseSensor
from sim.rangers import Rangers
from sim.render.solids import SolidView, solid_view
from sim.robot_body import RobotBody
from sim.towing import Coupling, CouplingFault, CouplingLimits, Undocked
from sim.truth import GroundTruth, MotionTracker
from sim.wheelchair import DEFAULT_OCCUPANT_KG, DEFAULT_TOLERANCE_M, Wheelchair

if TYPE_CHECKING:
    from sim.lighting import LightingPreset

NEARBY_M = 2.0  # [m] chairs farther than this from a robot cannot touch its deck


class WorldError(TowFleetError, ValueError):
    """A request the world cannot honour, with the offending name or value."""


SimEvent = DockOutcome | DockFault | CouplingFault | Undocked | BatteryDepleted | Collision


class SimRobot:
    """Everything the simulator keeps about one robot (truth included)."""

    def __init__(
        self,
        robot_id: str,
        spec: RobotSpec,
        pose: Pose2D,
        *,
        seeds: list[int],
        dt_s: float,
        state_of_charge: float,
        camera: CameraFeed,
    ) -> None:
        self.robot_id = robot_id
        self.spec = spec
        self.body = RobotBody(spec.drive, pose)
        self.pose_sensor = PoseSensor(spec.pose_sensor, self.body.pose, seed=seeds[0])
        self.dock = DockingMechanism(
            spec.dock,
            robot_id,
            body_length_m=spec.drive.body_length_m,
            body_width_m=spec.drive.body_width_m,
            seed=seeds[1],
        )
        self.battery = Battery(spec, state_of_charge=state_of_charge)
        self.depth = DepthSensor(spec.depth, seed=seeds[3])
        self.rangers = Rangers(spec.rangers, seed=seeds[4])
        self.tracker = MotionTracker(dt_s)
        self.coupling: Coupling | None = None
        self.camera = camera
        self.depleted_reported = False
        self.wheel_travel_seen_m = 0.0
        self.velocity_g: tuple[float, float] = (0.0, 0.0)  # of the centre, last step


class World:
    """A hospital floor with robots and wheelchairs, stepped at a fixed ``dt_s``."""

    def __init__(
        self,
        hospital: HospitalMap,
        *,
        spec: RobotSpec | None = None,
        seed: int = 0,
        lighting: LightingPreset = "nominal",
        camera_hz: float = 30.0,
        dt_s: float = DEFAULT_DT_S,
        paced: bool = False,
        coupling_limits: CouplingLimits | None = None,
    ) -> None:
        from sim.lighting import LIGHTING_PRESETS  # imports cv2: kept out of module import

        if lighting not in LIGHTING_PRESETS:
            raise WorldError(
                f"lighting: unknown preset {lighting!r} (known: {', '.join(LIGHTING_PRESETS)})"
            )
        try:
            self.clock = SimClock(dt_s, paced=paced)
        except ValueError as exc:
            raise WorldError(str(exc)) from exc
        if not 0.0 < camera_hz <= 1.0 / dt_s:
            raise WorldError(f"camera_hz: {camera_hz} Hz must be in (0, {1.0 / dt_s:g}] Hz")
        self.hospital = hospital
        self.spec = spec if spec is not None else RobotSpec()
        self.seed = seed
        self.lighting = lighting
        self.camera_hz = camera_hz
        self.coupling_limits = coupling_limits if coupling_limits is not None else CouplingLimits()
        self.events: list[SimEvent] = []
        self.truth = GroundTruth(self)
        self._robots: dict[str, SimRobot] = {}
        self._chairs: dict[str, Wheelchair] = {}
        self._lanes = {lane.id: lane for lane in hospital.lanes}
        self._chargers = [(s.pose.x, s.pose.y) for s in hospital.stations if s.kind == "charger"]
        self.bodies = FloorBodies(hospital)  # people, parked objects, other shards; contacts
        self._bodies_cache: list[Footprint] = []
        self._bodies_at = -1.0

    # --- population -------------------------------------------------------------------
    @property
    def t_s(self) -> float:
        return self.clock.t_s

    @property
    def dt_s(self) -> float:
        return self.clock.dt_s

    def add_robot(self, robot_id: str, pose: Pose2D, *, state_of_charge: float = 1.0) -> SimRobot:
        """Put a robot on the floor at ``pose`` (its T265 is anchored there)."""
        if robot_id in self._robots:
            raise WorldError(f"robot_id: a robot {robot_id!r} already exists")
        self._check_on_floor(f"robot {robot_id!r}", pose)
        parts = ("pose", "dock", "camera", "depth", "rangers")
        seeds = [self._seed_for("robot", robot_id, part) for part in parts]
        camera = CameraFeed(
            self.hospital,
            self.spec.camera,
            camera_hz=self.camera_hz,
            lighting=self.lighting,
            seed=seeds[2],
        )
        try:
            robot = SimRobot(
                robot_id,
                self.spec,
                pose,
                seeds=seeds,
                dt_s=self.dt_s,
                state_of_charge=state_of_charge,
                camera=camera,
            )
        except ValueError as exc:
            raise WorldError(f"robot {robot_id!r}: {exc}") from exc
        self._robots[robot_id] = robot
        camera.start(pose, self.t_s)
        return robot

    def place_wheelchair(
        self,
        model_name: str,
        pose: Pose2D,
        *,
        chair_id: str | None = None,
        occupant_mass_kg: float = DEFAULT_OCCUPANT_KG,
        brakes_on: bool = False,
        tolerance_m: float = DEFAULT_TOLERANCE_M,
    ) -> str:
        """Park a chair of a catalog model with its main-axle frame W at ``pose``."""
        model = WHEELCHAIR_CATALOG.get(model_name)
        if model is None:
            raise WorldError(
                f"model_name: unknown wheelchair model {model_name!r} "
                f"(known: {', '.join(WHEELCHAIR_CATALOG)})"
            )
        chair_id = chair_id or f"chair-{len(self._chairs) + 1}"
        if chair_id in self._chairs:
            raise WorldError(f"chair_id: a wheelchair {chair_id!r} already exists")
        self._check_on_floor(f"wheelchair {chair_id!r}", pose)
        seed = self._seed_for("chair", chair_id, "build")
        try:
            chair = Wheelchair(
                chair_id,
                model,
                pose,
                seed=seed,
                tolerance_m=tolerance_m,
                occupant_mass_kg=occupant_mass_kg,
                brakes_on=brakes_on,
            )
        except ValueError as exc:
            raise WorldError(f"wheelchair {chair_id!r}: {exc}") from exc
        self._chairs[chair_id] = chair
        return chair_id

    def remove_wheelchair(self, chair_id: str) -> None:
        """Take a chair off the floor (the patient was wheeled away); not while docked."""
        chair = self.wheelchair(chair_id)
        if chair.docked_to is not None or any(
            r.dock.deck_chair is chair for r in self._robots.values()
        ):
            raise WorldError(f"chair_id: wheelchair {chair_id!r} is on a robot's deck")
        del self._chairs[chair_id]

    def robot(self, robot_id: str) -> SimRobot:
        try:
            return self._robots[robot_id]
        except KeyError:
            raise WorldError(
                f"robot_id: unknown robot {robot_id!r} (known: {', '.join(self._robots) or 'none'})"
            ) from None

    def wheelchair(self, chair_id: str) -> Wheelchair:
        try:
            return self._chairs[chair_id]
        except KeyError:
            raise WorldError(
                f"chair_id: unknown wheelchair {chair_id!r} "
                f"(known: {', '.join(self._chairs) or 'none'})"
            ) from None

    def range_profile(self, robot_id: str) -> RangeProfile:
        """The robot's newest depth frame as a range profile, from everything on the floor."""
        robot = self.robot(robot_id)
        return robot.depth.read(
            self.t_s,
            robot.body.pose,
            lambda: [*self._chairs.values(), *self.bodies.remote_chairs(self.t_s)],
            lambda: self._solid_bodies(robot),
        )

    def ranger_reading(self, robot_id: str) -> RangerReading:
        """The robot's flank rangers' newest reading, from everything on the floor."""
        robot = self.robot(robot_id)
        return robot.rangers.read(self.t_s, robot.body.pose, robot_id, self.floor_bodies)

    def assign_chair(self, chair_id: str, robot_id: str) -> None:
        """The chair waits for ``robot_id``'s ride: the robot backing onto it is no collision."""
        self.wheelchair(chair_id)
        self.bodies.chair_owner[chair_id] = robot_id

    def own_footprints(self) -> list[Footprint]:
        """This world's robots and chairs as footprints, with their speeds in G."""
        drive = self.spec.drive
        out = [
            robot_footprint(r.robot_id, drive, r.body.pose, r.velocity_g)
            for r in self._robots.values()
        ]
        for chair in self._chairs.values():
            owner = chair.docked_to or self.bodies.chair_owner.get(chair.chair_id, "")
            carrier = self._robots.get(chair.docked_to) if chair.docked_to else None
            v = carrier.velocity_g if carrier is not None else (0.0, 0.0)
            out.append(
                chair_footprint(chair.chair_id, chair.true_model, chair.pose, v, owner=owner)
            )
        return out

    def floor_bodies(self) -> list[Footprint]:
        """Every body on the floor now: this world's robots and chairs, people, parked
        objects and other shards' bodies (computed once per step, kept until the next)."""
        if self._bodies_at != self.clock.t_s:
            self._bodies_cache = [*self.own_footprints(), *self.bodies.others(self.t_s)]
            self._bodies_at = self.clock.t_s
        return self._bodies_cache

    def nearest_ahead(self, robot_id: str, reach_m: float = 1.5) -> Footprint | None:
        """Ground truth for reports: the body nearest the robot in front of it."""
        robot = self.robot(robot_id)
        me = robot_footprint(robot_id, self.spec.drive, robot.body.pose, robot.velocity_g)
        ahead = [f for f in self._bodies_ahead(robot, reach_m, chairs=True) if f.owner != robot_id]
        return min(ahead, key=lambda f: clearance_m(me, f), default=None)

    def _camera_solids(self, robot: SimRobot) -> tuple[SolidView, ...]:
        """The bodies the colour camera may draw: in front of it and near enough (beyond
        CAMERA_REACH_M its top row sees the floor short of them)."""
        return tuple(solid_view(f) for f in self._bodies_ahead(robot, CAMERA_REACH_M, chairs=True))

    def _solid_bodies(self, robot: SimRobot) -> list[Footprint]:
        """What besides the chairs the depth camera may see: robots, people, objects."""
        return self._bodies_ahead(robot, VIEW_RANGE_M, chairs=False)

    def _bodies_ahead(self, robot: SimRobot, reach_m: float, *, chairs: bool) -> list[Footprint]:
        x, y, yaw = robot.body.pose
        c, s = math.cos(yaw), math.sin(yaw)
        out = []
        for f in self.floor_bodies():
            if f.body_id == robot.robot_id or (f.kind == "chair" and not chairs):
                continue
            dx, dy = f.x_m - x, f.y_m - y
            bound = f.bound_m
            if c * dx + s * dy > -bound and dx * dx + dy * dy < (reach_m + bound) ** 2:
                out.append(f)
        return out

    def lane(self, lane_id: str) -> Lane:
        try:
            return self._lanes[lane_id]
        except KeyError:
            raise WorldError(
                f"lane_id: unknown lane {lane_id!r} (known: {', '.join(self._lanes)})"
            ) from None

    @property
    def robot_ids(self) -> list[str]:
        return list(self._robots)

    @property
    def chair_ids(self) -> list[str]:
        return list(self._chairs)

    def _seed_for(self, *parts: Any) -> int:
        # str seeding hashes with SHA-512: stable across runs and Python processes
        return random.Random(":".join(str(p) for p in (self.seed, *parts))).getrandbits(63)

    def _check_on_floor(self, what: str, pose: Pose2D) -> None:
        width, height = self.hospital.floor.size_m
        values = (pose.x_m, pose.y_m, pose.yaw_rad)
        if not all(math.isfinite(v) for v in values):
            raise WorldError(f"pose: {what} pose {values} is not finite")
        if not (0.0 <= pose.x_m <= width and 0.0 <= pose.y_m <= height):
            raise WorldError(
                f"pose: {what} at ({pose.x_m:.2f}, {pose.y_m:.2f}) lies outside the floor "
                f"0..{width} x 0..{height} m"
            )

    # --- time -------------------------------------------------------------------------
    def step(self) -> None:
        """Advance every robot and chair by one ``dt_s`` (sleeps first when paced)."""
        dt, t = self.clock.dt_s, self.clock.t_s + self.clock.dt_s
        for robot in self._robots.values():
            self._step_robot(robot, dt, t)
        self.events.extend(self.bodies.step(t, self.own_footprints()))
        self._bodies_at = -1.0  # moved: the next floor_bodies() lists them again
        self.clock.tick()

    def run(self, duration_s: float) -> None:
        """Step for ``duration_s`` of simulated time."""
        for _ in range(round(duration_s / self.dt_s)):
            self.step()

    def drain_events(self) -> list[SimEvent]:
        """The events since the last drain, oldest first."""
        events, self.events = self.events, []
        return events

    def _step_robot(self, robot: SimRobot, dt: float, t: float) -> None:
        body = robot.body
        if robot.battery.empty:
            body.command((0.0, 0.0, 0.0, 0.0))
            if not robot.depleted_reported:
                robot.depleted_reported = True
                reason = "battery empty: drive cut; tow or push the robot to a charger"
                self.events.append(BatteryDepleted(t, robot.robot_id, reason))
        twist = body.update_wheels(dt)
        if robot.coupling is not None:
            twist = robot.coupling.constrain(twist)
        body.integrate(twist, dt)
        if robot.coupling is not None:
            self._carry(robot, dt, t)
        events = robot.dock.step(dt, t, body.pose, self._chairs_near(robot))
        self.events.extend(events)
        self._update_coupling(robot, t)
        robot.pose_sensor.update(body.pose, t)
        self._step_battery(robot, dt, twist)
        self._track(robot, twist)
        yaw = body.pose[2]
        c, s = math.cos(yaw), math.sin(yaw)
        robot.velocity_g = (c * twist[0] - s * twist[1], s * twist[0] + c * twist[1])
        if robot.camera.due(t):
            robot.camera.shutter(body.pose2d(), twist, t, self._camera_solids(robot))

    def _carry(self, robot: SimRobot, dt: float, t: float) -> None:
        """Move the coupled chair with the robot, or let it tear loose."""
        coupling = robot.coupling
        assert coupling is not None
        coupling.carry_chair(robot.body.pose)
        if coupling.accumulate(dt):
            self.events.append(coupling.fault(t))
            coupling.release()
            robot.dock.release()
            robot.coupling = None

    def _update_coupling(self, robot: SimRobot, t: float) -> None:
        """Couple when the pads grip, release when they let go."""
        dock, coupling = robot.dock, robot.coupling
        if coupling is None and dock.clamped and dock.deck_chair is not None:
            robot.coupling = Coupling(
                robot.robot_id,
                dock.deck_chair,
                robot.body.kinematics,
                robot.body.pose,
                self.coupling_limits,
            )
        elif coupling is not None and not dock.clamped:
            coupling.release()
            robot.coupling = None
            self.events.append(coupling.undocked(t))
        elif coupling is not None:
            coupling.refresh(robot.body.pose)

    def _chairs_near(self, robot: SimRobot) -> list[Wheelchair]:
        x, y, _ = robot.body.pose
        r2 = NEARBY_M * NEARBY_M
        return [
            c
            for c in self._chairs.values()
            if (c.docked_to is None or c.docked_to == robot.robot_id)
            and (c.pose[0] - x) ** 2 + (c.pose[1] - y) ** 2 < r2
        ]

    def _step_battery(self, robot: SimRobot, dt: float, twist: Twist) -> None:
        body = robot.body
        rolled = body.wheel_travel_m - robot.wheel_travel_seen_m
        robot.wheel_travel_seen_m = body.wheel_travel_m
        speed = math.hypot(twist[0], twist[1]) + abs(twist[2]) * self.spec.drive.half_track_m
        on_charger = parked_on_charger(body.pose[0], body.pose[1], speed, self._chargers)
        robot.battery.step(
            dt, rolled_m=rolled, towing=robot.coupling is not None, on_charger=on_charger
        )
        if not robot.battery.empty:
            robot.depleted_reported = False

    def _track(self, robot: SimRobot, twist: Twist) -> None:
        """Feed the ground-truth tracker the seat's (towing) or centre's velocity in G."""
        yaw = robot.body.pose[2]
        vx, vy, wz = twist
        coupling = robot.coupling
        if coupling is None:
            px = py = 0.0
            heading = yaw
        else:
            chair = coupling.chair
            sx, sy = chair.seat_point_w()
            wx, wy, wyaw = coupling.r_T_w
            px = wx + math.cos(wyaw) * sx - math.sin(wyaw) * sy
            py = wy + math.sin(wyaw) * sx + math.cos(wyaw) * sy
            heading = chair.pose[2]
        # velocity of the point p in R: v + w x p, then rotated into G
        ux, uy = vx - wz * py, vy + wz * px
        c, s = math.cos(yaw), math.sin(yaw)
        robot.tracker.update(
            (c * ux - s * uy, s * ux + c * uy), heading, "robot" if coupling is None else "seat"
        )
