"""One complete ride, headless: to the pickup, dock, tow, undock, and back to the depot.

The orders are the dispatcher's own (``routing.orders``, routes from
``routing``); the agent is the real mission executor with its full vision
and control stack against ``SimHardware``; the world steps at its fixed dt and
the executor ticks at the agent's control rate, as fast as the CPU allows.
Ground truth (cross-track error, stop error, the seat's motion) is measured here,
on the simulator's side, never shown to the agent.
"""

from __future__ import annotations

import contextlib
import math
import random
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harness.rides.chairs import ChairPlacement, RideWorld
from harness.trace.runner import StepRow
from protocol.agent_link import Order
from protocol.geometry import PolylineProjector
from protocol.hospital_map import HospitalMap
from robot_agent.control.mecanum import body_twist
from robot_agent.mission.context import mission_context
from robot_agent.mission.edge_run import RunDriver
from robot_agent.mission.executor import MissionExecutor
from robot_agent.mission.settings import MissionSettings
from robot_agent.mission.states import MissionState
from robot_agent.perception import Perception, ProcessLanePerception
from robot_agent.settings import AgentSettings
from routing import Route, RouteError, plan_route, plan_route_from_pose
from routing.orders import OrderSegment, build_order, ride_order
from sim.contacts import Collision
from sim.hardware import SimHardware
from sim.lighting import LightingPreset
from sim.towing import CouplingFault
from sim.world import World

ROBOT_ID = "sim-1"
CORNER_CLEARANCE_M = 0.8  # [m] cross-track statistics leave out this much around turns
MEASURE_EVERY = 5  # cross-track samples every 5th control tick (10 Hz): enough for RMS
TIME_LIMIT_S = 1800.0  # [s] of simulated time for the whole ride
DELIVERY_TOLERANCE_M = 0.5  # [m] a chair left farther from the destination was not delivered
Progress = Callable[[float, str, float], None]  # (fraction done, phase, sim time)


@dataclass(frozen=True, slots=True)
class RideRequest:
    pickup: str
    destination: str
    robot_start: str
    wheelchair: str | None = None
    lighting: LightingPreset = "nominal"
    seed: int = 0
    camera_hz: float = 15.0


@dataclass
class RideReport:
    request: RideRequest
    completed: bool = False
    outcome: str = "timeout"
    reason: str = ""
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    distance_m: float = 0.0
    cross_track_m: list[float] = field(default_factory=list)
    lane_losses: int = 0
    coupling_faults: int = 0
    collisions: int = 0  # contacts of the robot or its chair with anything (sim.contacts)
    docking_attempts: int = 0
    stop_error_m: float | None = None
    max_lateral_accel_mps2: float = 0.0
    max_jerk_mps3: float = 0.0
    chair: ChairPlacement | None = None
    rows: list[tuple[str, StepRow]] = field(default_factory=list)
    tag_fixes: int = 0
    stops: int = 0  # arrived events: the runs' stops at stations
    stops_confirmed: int = 0  # of them, those a floor tag near the station confirmed
    setup_s: float = 0.0
    cpu_time_s: float = 0.0  # CPU time over the ride: every thread, and the vision process
    control_cpu_s: float = 0.0  # of it, the control loop's thread
    vision_process_cpu_s: float = 0.0  # of it, the lane-vision child process
    _ticks: int = 0

    def summary(self) -> dict[str, object]:
        xt = np.abs(np.array(self.cross_track_m)) if self.cross_track_m else np.zeros(1)
        wall = max(self.wall_time_s, 1e-9)
        return {
            "completed": self.completed,
            "outcome": self.outcome,
            "reason": self.reason,
            "pickup": self.request.pickup,
            "destination": self.request.destination,
            "robot_start": self.request.robot_start,
            "wheelchair": self.chair.model if self.chair else self.request.wheelchair,
            "lighting": self.request.lighting,
            "seed": self.request.seed,
            "sim_time_s": round(self.sim_time_s, 2),
            "wall_time_s": round(self.wall_time_s, 2),
            "real_time_factor": round(self.sim_time_s / wall, 2),
            "cpu_time_s": round(self.cpu_time_s, 2),
            "cpu_real_time_factor": round(self.sim_time_s / max(self.cpu_time_s, 1e-9), 2),
            "control_cpu_s": round(self.control_cpu_s, 2),
            "vision_process_cpu_s": round(self.vision_process_cpu_s, 2),
            "distance_m": round(self.distance_m, 2),
            "cross_track_rms_m": round(float(np.sqrt(np.mean(xt**2))), 4),
            "cross_track_max_m": round(float(xt.max()), 4),
            "lane_losses": self.lane_losses,
            "coupling_faults": self.coupling_faults,
            "collisions": self.collisions,
            "docking_attempts": self.docking_attempts,
            "stop_error_m": None if self.stop_error_m is None else round(self.stop_error_m, 4),
            "max_lateral_accel_mps2": round(self.max_lateral_accel_mps2, 3),
            "max_jerk_mps3": round(self.max_jerk_mps3, 3),
            "tag_fixes": self.tag_fixes,
            "stops": self.stops,
            "stops_confirmed": self.stops_confirmed,
            "setup_s": round(self.setup_s, 2),
            "chair_outside_capture": bool(self.chair and self.chair.outside_capture),
        }


def pick_demo_ride(hospital: HospitalMap, seed: int) -> tuple[str, str, str]:
    """(robot start, pickup, destination): a depot-side start, a pickup, a destination."""
    rng = random.Random(f"demo-ride:{seed}")
    pickups = sorted(s.name for s in hospital.stations if s.kind == "pickup")
    destinations = sorted(s.name for s in hospital.stations if s.kind == "destination")
    starts = sorted(s.name for s in hospital.stations if s.kind in ("depot", "charger"))
    return rng.choice(starts), rng.choice(pickups), rng.choice(destinations)


def ride_agent_values(camera_hz: float) -> dict[str, Any]:
    """The agent settings a simulated ride runs with, beyond the defaults."""
    # the agent may process up to twice the shutter rate, so it never skips a frame whose
    # stamp lands a simulator step early (stamps are multiples of dt); the lane pipeline
    # runs in a child process: vision on a core of its own
    return {
        "control_rate_hz": 50.0,
        "camera_rate_hz": min(50.0, 2.0 * camera_hz),
        "perception_process": True,
    }


class RideRunner:
    """Builds the world, the agent and the orders of one ride; ``run`` drives it."""

    def __init__(
        self,
        hospital: HospitalMap,
        request: RideRequest,
        *,
        record: bool = False,
        agent: AgentSettings | None = None,
        settings: MissionSettings | None = None,
    ) -> None:
        self.hospital = hospital
        self.request = request
        self.record = record
        self.agent = agent or AgentSettings(**ride_agent_values(request.camera_hz))
        self.world = World(
            hospital, seed=request.seed, lighting=request.lighting, camera_hz=request.camera_hz
        )
        self.world.add_robot(ROBOT_ID, hospital.station(request.robot_start).pose.pose())
        self.hw = SimHardware(self.world, ROBOT_ID)
        context = mission_context(
            self.hw, hospital, self.world.spec, agent=self.agent, settings=settings
        )
        self.executor = MissionExecutor(context)
        self.rides = RideWorld(self.world, seed=request.seed, model=request.wheelchair)
        self.report = RideReport(request)
        self._ticks_per_control = max(1, round(self.agent.control_dt_s / self.world.dt_s))
        self._planned_m = 1.0
        self._done_m = 0.0
        self._projectors: dict[str, PolylineProjector] = {}  # lane id -> true centreline

    def ride_order(self) -> Order:
        r = self.request
        to_pickup = plan_route(self.hospital, r.robot_start, r.pickup, mode="any")
        towing = plan_route(self.hospital, r.pickup, r.destination, mode="towing")
        self._planned_m = to_pickup.distance_m + 2.0 * towing.distance_m
        return ride_order(
            f"ride-{r.seed}",
            hospital=self.hospital,
            to_pickup=to_pickup,
            pickup=r.pickup,
            towing=towing,
            destination=r.destination,
            wheelchair_model=r.wheelchair,
        )

    def return_order(self) -> Order:
        """Back home from where the agent says it is: the nearest reachable depot, else charger."""
        pose = self.executor.robot_pose()
        routes: list[tuple[int, float, str, Route]] = []
        for rank, kind in enumerate(("depot", "charger")):
            for home in (s.name for s in self.hospital.stations if s.kind == kind):
                with contextlib.suppress(RouteError):
                    route = plan_route_from_pose(
                        self.hospital, pose.x_m, pose.y_m, home, mode="any"
                    )
                    routes.append((rank, route.distance_m, home, route))
        if not routes:
            raise RouteError(
                f"no lane connects ({pose.x_m:.2f}, {pose.y_m:.2f}) to a depot or charger"
            )
        _, _, home, route = min(routes, key=lambda r: r[:2])
        segment = OrderSegment(route, "standalone", home, ())
        return build_order(f"return-{self.request.seed}", [segment], hospital=self.hospital)

    def warm_up(self) -> float:
        """Build the floor raster and the renderer (once per map and process) and wait
        for the vision process to start and build its own; seconds."""
        start = time.perf_counter()
        camera = self.world.robot(ROBOT_ID).camera
        camera.renderer()
        if isinstance(self._perception, ProcessLanePerception):
            self._perception.wait_ready()
            # the child renders the frames the agent has not read here: its renderer too
            self._perception.prepare(camera.recipe_key, camera.maker).result(timeout=120.0)
        return time.perf_counter() - start

    @property
    def _perception(self) -> Perception:
        return self.executor.context.perception

    def _vision_cpu_s(self) -> float:
        perception = self._perception
        return perception.child_cpu_s() if isinstance(perception, ProcessLanePerception) else 0.0

    def run(self, progress: Progress | None = None) -> RideReport:
        try:
            return self._run(progress)
        finally:
            if isinstance(self._perception, ProcessLanePerception):
                self._perception.close()

    def _run(self, progress: Progress | None) -> RideReport:
        self.report.setup_s = self.warm_up()
        start, start_cpu = time.perf_counter(), time.process_time()
        start_control, start_vision = time.thread_time(), self._vision_cpu_s()
        order = self.ride_order()
        self.report.chair = self.rides.on_order(order)
        self.executor.accept_order(order)
        ok = self._drive_order(progress) and self._delivered()
        if ok:
            self.rides.wheel_away_undocked()
            self.executor.accept_order(self.return_order())
            ok = self._drive_order(progress)
            if ok:
                self.report.completed, self.report.outcome = True, "completed"
        if self.report.collisions and self.report.completed:
            first = self.world.bodies.contacts.log.collisions[0]
            self.report.completed, self.report.outcome = False, "collision"
            self.report.reason = first.reason
        self.report.sim_time_s = self.world.t_s
        self.report.wall_time_s = time.perf_counter() - start
        self.report.vision_process_cpu_s = self._vision_cpu_s() - start_vision
        self.report.cpu_time_s = time.process_time() - start_cpu + self.report.vision_process_cpu_s
        self.report.control_cpu_s = time.thread_time() - start_control
        self.report.tag_fixes = sum(f.accepted for f in self.executor.context.localization.fixes)
        arrivals = [e for e in self.executor.events if e.kind == "arrived"]
        self.report.stops = len(arrivals)
        self.report.stops_confirmed = sum(e.tag_id is not None for e in arrivals)
        return self.report

    def _drive_order(self, progress: Progress | None) -> bool:
        ex = self.executor
        last_report = -1.0
        while self.world.t_s < TIME_LIMIT_S:
            ex.tick()
            self._after_tick()
            if ex.state is MissionState.FINISHED:
                return True
            if ex.state in (MissionState.FAILED, MissionState.CANCELLED):
                self._failed()
                return False
            for _ in range(self._ticks_per_control):
                self._step_world()
            if progress is not None and self.world.t_s - last_report >= 1.0:
                last_report = self.world.t_s
                frac = min(0.99, self._done_m / max(self._planned_m, 1.0))
                progress(frac, ex.phase(), self.world.t_s)
        self.report.outcome, self.report.reason = "timeout", f"not done after {TIME_LIMIT_S:.0f} s"
        return False

    def _delivered(self) -> bool:
        """The towing order ended at the destination: the robot undocked within
        ``DELIVERY_TOLERANCE_M`` of its docking pose (ground truth). An agent that believes
        it arrived elsewhere has not delivered the patient, whatever its order says."""
        error = self.report.stop_error_m
        if error is not None and error <= DELIVERY_TOLERANCE_M:
            return True
        self.report.outcome = "off_target"
        where = "without undocking" if error is None else f"{error:.2f} m from its docking pose"
        self.report.reason = f"the order ended {where} at {self.request.destination}"
        return False

    def _failed(self) -> None:
        events = [
            e
            for e in self.executor.events
            if e.kind in ("dock_failed", "lane_lost", "coupling_fault", "order_failed", "cancelled")
        ]
        last = events[-1] if events else None
        self.report.outcome = last.kind if last else "failed"
        self.report.reason = (last.reason or "") if last else ""

    def _step_world(self) -> None:
        body = self.world.robot(ROBOT_ID).body  # ground truth, as ``world.truth`` reads it
        x0, y0, _ = body.pose
        self.world.step()
        x1, y1, _ = body.pose
        step = math.hypot(x1 - x0, y1 - y0)  # Pose2D.distance_to without the two poses
        self.report.distance_m += step
        self._done_m += step
        if self.world.events:
            for event in self.world.drain_events():
                if isinstance(event, CouplingFault):
                    self.report.coupling_faults += 1
                elif isinstance(event, Collision):
                    self.report.collisions += 1

    def _after_tick(self) -> None:
        ex = self.executor
        report = self.report
        runner = ex.activities.current
        phase = ex.phase()
        report.docking_attempts = sum(len(r.attempts) for r in ex.dock_results)
        report._ticks += 1
        if isinstance(runner, RunDriver):
            report.lane_losses = max(report.lane_losses, runner.lane_losses)
            if report._ticks % MEASURE_EVERY == 0:
                self._measure_tracking(runner)
        if phase == "undocking" and report.stop_error_m is None:
            station = self.hospital.station(self.request.destination).pose.pose()
            report.stop_error_m = station.distance_to(self.world.truth.robot_pose(ROBOT_ID))
        if phase == "towing":
            motion = self.world.truth.motion(ROBOT_ID)
            report.max_lateral_accel_mps2 = max(
                report.max_lateral_accel_mps2, abs(motion.lateral_accel_mps2)
            )
            report.max_jerk_mps3 = max(report.max_jerk_mps3, motion.jerk_mps3)
        if self.record:
            report.rows.append(self._row(phase, runner))

    def _measure_tracking(self, runner: RunDriver) -> None:
        edge = runner.edge
        if runner.status != "driving" or runner.follower is None:
            return
        if runner.follower.status not in ("tracking", "stopping"):
            return
        s_here = runner.edge_done_m()
        near_turn = any(abs(_edge_s(edge, t.s_m) - s_here) < CORNER_CLEARANCE_M for t in edge.turns)
        near_ends = s_here < CORNER_CLEARANCE_M or edge.distance_m - s_here < CORNER_CLEARANCE_M
        if near_turn or near_ends:
            return
        self.report.cross_track_m.append(self._true_projection(edge.lane_id)[0])

    def _true_projection(self, lane_id: str) -> tuple[float, float, float]:
        """The reference point (truth) on the lane's true centreline: (signed cross-track,
        arc length, heading), as ``protocol.geometry.project_onto_polyline``."""
        projector = self._projectors.get(lane_id)
        if projector is None:
            projector = PolylineProjector(self.world.lane(lane_id).centreline)
            self._projectors[lane_id] = projector
        return projector.project(np.array(self.world.truth.point_xy(ROBOT_ID, "reference")))

    def _row(self, phase: str, runner: object) -> tuple[str, StepRow]:
        """This tick as a ``towfleet trace`` trajectory row, tagged with the ride phase."""
        truth = self.world.truth
        body = self.world.robot(ROBOT_ID).body
        chair_id = truth.towed_chair(ROBOT_ID)
        spec = self.world.spec.drive
        cmd = body_twist(np.array(body.command_radps), spec)
        actual = body_twist(np.array(body.wheel_radps), spec)
        target: tuple[float, float] | None = None
        xt, lane_s = math.nan, math.nan
        status = phase
        if isinstance(runner, RunDriver):
            xt, lane_s, _ = self._true_projection(runner.edge.lane_id)
            follower, last = runner.follower, runner.last_step
            if follower is not None and last is not None:
                status = follower.status
                wps = follower.tracker.waypoints_g
                if len(wps):
                    i = min(last.tracker.target_index, len(wps) - 1)
                    g = self.executor.context.localization.g_T_o.apply(wps[i : i + 1])[0]
                    target = (float(g[0]), float(g[1]))
        motion = truth.motion(ROBOT_ID)
        row = StepRow(
            t_s=self.world.t_s,
            mode=self.executor.mode(),
            status=status,
            true_robot=truth.robot_pose(ROBOT_ID),
            true_chair=truth.chair_pose(chair_id) if chair_id else None,
            est_robot=self.executor.robot_pose(),
            cmd_twist=(float(cmd[0]), float(cmd[1]), float(cmd[2])),
            actual_twist=(float(actual[0]), float(actual[1]), float(actual[2])),
            target_xy=target,
            cross_track_m=xt,
            lane_s_m=lane_s,
            lateral_accel_mps2=motion.lateral_accel_mps2,
            jerk_mps3=motion.jerk_mps3,
            slip_mps=motion.chair_slip_mps,
        )
        return phase, row


def _edge_s(edge: object, lane_s_m: float) -> float:
    """A turn hint's lane arc length as a distance along the edge."""
    start = getattr(edge, "start_s_m", 0.0)
    return abs(lane_s_m - start)
