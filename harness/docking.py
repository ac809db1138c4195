"""One docking on its own, judged by ground truth (``towfleet bench docking``).

A floor with one pickup; its chair stands off the pickup's pose by a given offset
of its caster midpoint (along, lateral, and a yaw about that midpoint), the way a
porter parks it. The robot starts where a run along the lane leaves it, in front
of the chair and facing it, a little off (``START_SIGMA_M``), and its pose estimate
in G is off too (``ESTIMATE_SIGMA_M``: the fiducial localisation is good to about
that at a station), so only what the robot measures relative to itself can put it
on the chair. The agent's ``DockingSequence`` runs against ``SimHardware`` alone,
as on a robot; the judge reads the truth: every measurement of the chair against
the chair's true pose seen from the robot's true pose at that moment, and the
mechanism's state at the end.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass, field

from protocol.geometry import Pose2D, wrap_angle
from protocol.hospital_map import HospitalMap
from protocol.robot import WHEELCHAIR_CATALOG
from robot_agent.mission.chair_look import ChairSighting, look_pose
from robot_agent.mission.context import motion_context
from robot_agent.mission.docking import DockingSequence
from robot_agent.mission.outcomes import Docked, Failed, NeedsStaff
from robot_agent.mission.settings import MissionSettings
from robot_agent.settings import AgentSettings
from sim.hardware import SimHardware
from sim.world import World

ROBOT_ID = "dock-1"
PICKUP = Pose2D(6.0, 4.0, 0.0)  # the pickup's docking pose on the trial floor
START_SIGMA_M = 0.02  # [m] where the run to the pickup stopped, per axis
START_YAW_SIGMA_RAD = math.radians(1.5)
ESTIMATE_SIGMA_M = 0.02  # [m] the robot's pose estimate in G at the pickup, per axis
ESTIMATE_YAW_SIGMA_RAD = math.radians(0.5)
TIME_LIMIT_S = 600.0  # [s] of simulated time for one docking
CONTROL_RATE_HZ = 50.0  # the ride harness's control rate
BENCH_OFFSET_M = 0.15  # [m] bench placements: the caster midpoint within this of its place
BENCH_YAW_RAD = math.radians(10.0)
FAR_LATERAL_M = (0.25, 0.35)  # [m] bench placements out of reach, to either side

Staff = Callable[[World, str, NeedsStaff], bool]  # (world, chair id, notice) -> retry sent


def trial_floor() -> HospitalMap:
    """12 x 8 m with a straight lane along y = 4 and one pickup on it facing +x."""
    return HospitalMap.model_validate(
        {
            "format_version": 1,
            "name": "docking trial",
            "floor": {"size_m": [12.0, 8.0]},
            "lanes": [{"id": "blue", "color": "blue", "rgb": [30, 60, 200], "path": [[1, 4], [11, 4]]}],
            "stations": [
                {"name": "pickup", "kind": "pickup", "lane": "blue",
                 "pose": {"x": PICKUP.x_m, "y": PICKUP.y_m, "yaw_rad": PICKUP.yaw_rad}},
            ],
        }
    )  # fmt: skip


@dataclass(frozen=True, slots=True)
class DockPlacement:
    """A chair parked off its pickup: the caster midpoint moved ``along_m`` forward and
    ``lateral_m`` to the patient's left of where it belongs, the chair turned ``yaw_rad``
    about it."""

    model: str
    along_m: float
    lateral_m: float
    yaw_rad: float

    @property
    def offset_m(self) -> float:
        return math.hypot(self.along_m, self.lateral_m)

    def chair_pose(self, station: Pose2D) -> Pose2D:
        """W of the chair in G."""
        m = WHEELCHAIR_CATALOG[self.model]
        mid = station.compose(
            Pose2D(m.caster_offset_m - m.l_v_m + self.along_m, self.lateral_m, self.yaw_rad)
        )
        return mid.compose(Pose2D(-m.caster_offset_m, 0.0, 0.0))


def random_placement(
    rng: random.Random, models: list[str], *, offset_m: tuple[float, float], yaw_rad: float
) -> DockPlacement:
    """Caster midpoint uniform over the ring ``offset_m`` (min, max radius) around its
    place, yaw uniform in +-``yaw_rad`` (a disc when the ring's inner radius is 0)."""
    low, high = offset_m
    radius = math.sqrt(rng.uniform(low**2, high**2))  # uniform over the area
    bearing = rng.uniform(-math.pi, math.pi)
    return DockPlacement(
        rng.choice(models),
        radius * math.cos(bearing),
        radius * math.sin(bearing),
        rng.uniform(-yaw_rad, yaw_rad),
    )


def bench_case(
    seed: int, models: list[str], *, far: bool = False
) -> tuple[DockPlacement, str | None]:
    """``bench docking``'s trial ``seed``: a placement and the model the order names (half
    the orders name none). Within reach: the caster midpoint within ``BENCH_OFFSET_M``
    and the yaw within ``BENCH_YAW_RAD``; ``far``: 25-35 cm to a side, out of reach."""
    rng = random.Random(f"bench-docking:{seed}:{'far' if far else 'near'}")
    if far:
        near = random_placement(rng, models, offset_m=(0.0, 0.05), yaw_rad=BENCH_YAW_RAD)
        side = rng.choice((-1.0, 1.0)) * rng.uniform(*FAR_LATERAL_M)
        placement = DockPlacement(near.model, near.along_m, side, near.yaw_rad)
    else:
        placement = random_placement(
            rng, models, offset_m=(0.0, BENCH_OFFSET_M), yaw_rad=BENCH_YAW_RAD
        )
    return placement, placement.model if rng.random() < 0.5 else None


@dataclass(frozen=True, slots=True)
class SightingError:
    """One measurement of the chair against the truth at that moment (robot frame R)."""

    position_m: float  # caster midpoint
    lateral_m: float  # of it, across the chair (what decides the ramp's capture)
    yaw_rad: float
    measured_offset: Pose2D  # what the robot told staff (or used)
    model_right: bool


@dataclass
class DockTrial:
    placement: DockPlacement
    seed: int
    order_model: str | None
    success: bool = False
    outcomes: list[str] = field(default_factory=list)  # each attempt's, in order
    reason: str = ""
    blocked: list[str] = field(default_factory=list)  # the reasons staff were shown
    sightings: list[SightingError] = field(default_factory=list)
    towed: bool = False  # the truth: the chair is coupled to the robot
    sim_time_s: float = 0.0

    @property
    def attempts(self) -> int:
        return len(self.outcomes)


class DockingTrial:
    """Builds the floor, the chair and the robot of one trial; ``run`` docks."""

    def __init__(
        self,
        placement: DockPlacement,
        *,
        seed: int,
        order_model: str | None,
        settings: MissionSettings | None = None,
    ) -> None:
        self.report = DockTrial(placement, seed, order_model)
        rng = random.Random(f"dock-trial:{seed}")
        self.world = World(trial_floor(), seed=seed, camera_hz=15.0)
        settings = settings or MissionSettings()
        start = look_pose(PICKUP, settings.dock_look_m).compose(
            _noise(rng, START_SIGMA_M, START_YAW_SIGMA_RAD)
        )
        self.world.add_robot(ROBOT_ID, start)
        self.chair_id = self.world.place_wheelchair(placement.model, placement.chair_pose(PICKUP))
        self.hw = SimHardware(self.world, ROBOT_ID)
        self.agent = AgentSettings(control_rate_hz=CONTROL_RATE_HZ, camera_rate_hz=30.0)
        context = motion_context(self.hw, self.world.spec, agent=self.agent, settings=settings)
        self.sequence = DockingSequence(context, PICKUP, wheelchair_model=order_model)
        self._c2_T_r = self.world.spec.pose_sensor.robot_T_c2().inverse()
        # the estimate's error: off by the noise at the start pose, G_T_O = S N S^-1
        error = _noise(rng, ESTIMATE_SIGMA_M, ESTIMATE_YAW_SIGMA_RAD)
        self._g_T_o = start.compose(error).compose(start.inverse())

    def estimated_pose(self) -> Pose2D:
        """The agent's pose in G: the T265 reading, off by the localisation's error."""
        return self._g_T_o.compose(self.hw.read_pose().g_T_c2.compose(self._c2_T_r))

    def run(self, staff: Staff | None = None) -> DockTrial:
        """Dock; ``staff`` answers a chair out of reach (None: nobody comes, the trial
        ends with the notice)."""
        dt = self.agent.control_dt_s
        ticks = max(1, round(dt / self.world.dt_s))
        seq, report = self.sequence, self.report
        while self.world.t_s < TIME_LIMIT_S:
            outcome = seq.step(self.estimated_pose(), dt)
            if len(seq.sightings) > len(report.sightings):
                report.sightings.append(self._judge(seq.sightings[-1]))
            if isinstance(outcome, NeedsStaff):
                report.blocked.append(outcome.reason)
                if staff is None or not staff(self.world, self.chair_id, outcome):
                    report.reason = outcome.reason
                    break
                seq.retry()
            elif isinstance(outcome, Docked | Failed):
                report.success = isinstance(outcome, Docked)
                report.reason = seq.result.reason if seq.result else ""
                break
            for _ in range(ticks):
                self.world.step()
        else:
            report.reason = f"not docked after {TIME_LIMIT_S:.0f} s"
        report.outcomes = [a.outcome for a in seq.attempts]
        report.towed = self.world.truth.towed_chair(ROBOT_ID) == self.chair_id
        report.sim_time_s = self.world.t_s
        return report

    def _judge(self, sighting: ChairSighting) -> SightingError:
        """The fit against the chair's true caster midpoint seen from the true robot pose."""
        chair = self.world.wheelchair(self.chair_id)
        truth = (
            self.world.truth.robot_pose(ROBOT_ID)
            .inverse()
            .compose(chair.pose2d().compose(Pose2D(chair.true_model.caster_offset_m, 0.0, 0.0)))
        )
        fit = sighting.fit
        dx, dy = fit.mid_x_m - truth.x_m, fit.mid_y_m - truth.y_m
        lateral = -math.sin(truth.yaw_rad) * dx + math.cos(truth.yaw_rad) * dy
        return SightingError(
            math.hypot(dx, dy),
            lateral,
            wrap_angle(fit.yaw_rad - truth.yaw_rad),
            sighting.offset,
            fit.model.name == chair.model.name,
        )


def _noise(rng: random.Random, sigma_m: float, sigma_yaw_rad: float) -> Pose2D:
    return Pose2D(rng.gauss(0.0, sigma_m), rng.gauss(0.0, sigma_m), rng.gauss(0.0, sigma_yaw_rad))
