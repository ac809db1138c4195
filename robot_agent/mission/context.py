"""What the mission's steps read, built once per robot and never changed.

A step (a run of edges, docking, undocking, a detour round a chair, a timed
action) reads the robot's parts and settings from one frozen context instead of
its caller's attributes, and reports how it ended with an outcome
(``outcomes.py``); only the executor changes the mission's state.

``MotionContext`` is what a move needs (docking and undocking run on it alone,
as the docking tests and ``towfleet trace`` do); ``MissionContext`` adds the
map, the fiducial localisation and the lane perception a run of edges needs.
"""

from __future__ import annotations

from dataclasses import dataclass

from protocol.hospital_map import HospitalMap
from protocol.robot import RobotSpec
from robot_agent.control.protective_field import FieldSettings, ProtectiveField
from robot_agent.hardware import Hardware
from robot_agent.mission.confirmation import NodeConfirmer
from robot_agent.mission.frame_tap import FrameTap
from robot_agent.mission.localization import Localization
from robot_agent.mission.motion import Drive
from robot_agent.mission.settings import MissionSettings
from robot_agent.perception import Perception, lane_perception
from robot_agent.settings import AgentSettings
from robot_agent.vision.settings import VisionSettings


@dataclass(frozen=True, slots=True, kw_only=True)
class MotionContext:
    """The robot's hardware, the drive on it, its description and the settings."""

    hardware: Hardware
    drive: Drive
    robot: RobotSpec
    agent: AgentSettings
    settings: MissionSettings


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionContext(MotionContext):
    """A ``MotionContext`` on a floor: the map, where the robot is on it, and its eyes."""

    hardware: FrameTap  # keeps the lane follower's frame for the fiducials (one read a tick)
    hospital: HospitalMap
    vision: VisionSettings
    localization: Localization
    confirmer: NodeConfirmer  # reporting only: which tag confirmed each node reached
    perception: Perception
    guard: ProtectiveField | None = None  # the depth camera's protective field while driving


def motion_context(
    hardware: Hardware,
    robot: RobotSpec,
    *,
    agent: AgentSettings | None = None,
    settings: MissionSettings | None = None,
) -> MotionContext:
    """The context of a move on its own (a docking without an order)."""
    return MotionContext(
        hardware=hardware,
        drive=Drive(hardware, robot.drive),
        robot=robot,
        agent=agent or AgentSettings(),
        settings=settings or MissionSettings(),
    )


def mission_context(
    hardware: Hardware,
    hospital: HospitalMap,
    robot: RobotSpec,
    *,
    agent: AgentSettings | None = None,
    settings: MissionSettings | None = None,
    vision: VisionSettings | None = None,
) -> MissionContext:
    """The executor's context; the localisation starts from the pose sensor's reading now,
    and the lane perception runs in a child process if ``agent.perception_process``."""
    agent = agent or AgentSettings()
    settings = settings or MissionSettings()
    vision = vision or VisionSettings()
    tap = FrameTap(hardware)
    localization = Localization(hospital, robot, settings)
    localization.update_pose(hardware.read_pose())
    confirmer = NodeConfirmer(localization, radius_m=settings.node_confirm_radius_m)
    return MissionContext(
        hardware=tap,
        drive=Drive(tap, robot.drive),
        robot=robot,
        agent=agent,
        settings=settings,
        hospital=hospital,
        vision=vision,
        localization=localization,
        confirmer=confirmer,
        perception=lane_perception(robot.camera, vision, separate_process=agent.perception_process),
        guard=ProtectiveField(
            robot.depth,
            FieldSettings(
                decel_mps2=agent.accel_long_max_mps2,
                jerk_mps3=agent.jerk_max_mps3,
                blocked_after_s=settings.blocked_report_s,
            ),
        )
        if settings.protective_field
        else None,
    )
