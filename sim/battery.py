"""The robot's battery: drains by distance (more when towing) and by time, charges at chargers.

    dE/dt = -P_idle - e_m * v_rim + P_charge [parked on a charger]

with e_m = ``battery_wh_per_m`` or ``battery_wh_per_m_towing`` (Wh per metre the
wheels roll: turning on the spot and wheel slip cost energy too), P_idle
``battery_idle_w`` (computers, sensors) and P_charge ``charge_w``. A robot is
parked on a charger when its centre is within ``CHARGER_CAPTURE_M`` of the
charger station's pose and it is not moving. An empty battery cuts the drive.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from protocol.robot import RobotSpec
from robot_agent.hardware import BatteryReading

CHARGER_CAPTURE_M = 0.10  # [m] contacts meet within this of the station pose
PARKED_SPEED_MPS = 0.01  # [m/s] slower than this counts as parked
SECONDS_PER_HOUR = 3600.0


@dataclass(frozen=True, slots=True)
class BatteryDepleted:
    """The battery ran empty: the drive is cut until the robot is charged."""

    t_s: float
    robot_id: str
    reason: str


def parked_on_charger(
    x_m: float, y_m: float, speed_mps: float, chargers_xy: Sequence[tuple[float, float]]
) -> bool:
    """True when the robot centre rests within CHARGER_CAPTURE_M of a charger pose."""
    if speed_mps > PARKED_SPEED_MPS:
        return False
    r2 = CHARGER_CAPTURE_M * CHARGER_CAPTURE_M
    return any((x_m - cx) ** 2 + (y_m - cy) ** 2 <= r2 for cx, cy in chargers_xy)


class Battery:
    """Stored energy of one robot; see the module docstring for the energy balance."""

    def __init__(self, spec: RobotSpec, *, state_of_charge: float = 1.0) -> None:
        if not 0.0 <= state_of_charge <= 1.0:
            raise ValueError(f"state_of_charge: {state_of_charge} is outside 0..1")
        self.spec = spec
        self.capacity_wh = spec.battery_wh
        self.energy_wh = state_of_charge * spec.battery_wh
        self.charging = False

    @property
    def state_of_charge(self) -> float:
        return self.energy_wh / self.capacity_wh

    @property
    def empty(self) -> bool:
        return self.energy_wh <= 0.0

    def step(self, dt_s: float, *, rolled_m: float, towing: bool, on_charger: bool) -> None:
        """Apply one step of drain and charge; ``rolled_m`` is the wheels' rim distance."""
        spec = self.spec
        per_m = spec.battery_wh_per_m_towing if towing else spec.battery_wh_per_m
        drain_wh = spec.battery_idle_w * dt_s / SECONDS_PER_HOUR + per_m * rolled_m
        self.charging = on_charger and self.energy_wh < self.capacity_wh
        gain_wh = spec.charge_w * dt_s / SECONDS_PER_HOUR if on_charger else 0.0
        self.energy_wh = min(self.capacity_wh, max(0.0, self.energy_wh - drain_wh + gain_wh))

    def reading(self) -> BatteryReading:
        return BatteryReading(state_of_charge=self.state_of_charge, charging=self.charging)
