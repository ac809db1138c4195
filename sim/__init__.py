"""The 2D kinematic simulator: hospital floor, mecanum robots, wheelchairs, docking, towing.

Public API (everything else is internal)::

    world = World(hospital, seed=0)              # sim.world
    world.add_robot("r1", Pose2D(x, y, yaw))
    chair_id = world.place_wheelchair("standard-18", pose_of_w)
    hw = SimHardware(world, "r1")                # the agent's robot_agent.hardware.Hardware
    world.step()                                 # one fixed dt_s; world.events collects SimEvent
    world.truth.cross_track_error_m("r1", "red") # ground truth, for reports and tests only

The camera renderer (``sim.camera``) is imported only when a frame is read.
"""

from __future__ import annotations

from sim.battery import BatteryDepleted
from sim.clock import SimClock
from sim.docking import DockFault, DockOutcome
from sim.hardware import SimHardware
from sim.towing import CouplingFault, CouplingLimits, Undocked
from sim.truth import GroundTruth, MotionSample
from sim.world import SimEvent, World, WorldError

__all__ = [
    "BatteryDepleted",
    "CouplingFault",
    "CouplingLimits",
    "DockFault",
    "DockOutcome",
    "GroundTruth",
    "MotionSample",
    "SimClock",
    "SimEvent",
    "SimHardware",
    "Undocked",
    "World",
    "WorldError",
]
