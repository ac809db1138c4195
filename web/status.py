"""How the dashboard names and colours robot and ride states.

The states are ``protocol.states`` (what the dispatcher writes in robots' and
rides' ``status``); the dashboard only needs to know which colour a state gets and
whether a ride is finished or still waiting for its robot. Unknown states (a newer
dispatcher) get a neutral colour and count as active, so nothing disappears.
"""

from __future__ import annotations

import colorsys
import zlib
from datetime import datetime, timedelta

from protocol.states import RideStatus, RobotStatus
from web.models import BlockedInfo

RGB = tuple[int, int, int]

ROBOT_STATUS_RGB: dict[str, RGB] = {
    RobotStatus.IDLE: (46, 160, 67),
    RobotStatus.BUSY: (31, 111, 235),
    RobotStatus.CHARGING: (210, 170, 20),
    RobotStatus.PAUSED: (230, 126, 34),
    RobotStatus.ESTOPPED: (215, 38, 38),
    RobotStatus.FAULT: (170, 30, 120),
    RobotStatus.OUT_OF_SERVICE: (90, 90, 90),
    RobotStatus.OFFLINE: (150, 150, 150),
}
UNKNOWN_RGB: RGB = (120, 120, 140)

# The colour of the small "mode light" on top of each robot: what it is doing now.
ROBOT_MODE_RGB: dict[str, RGB] = {
    "standalone": (80, 200, 255),
    "towing": (255, 255, 255),
    "docking": (255, 200, 0),
    "undocking": (255, 150, 0),
    "idle": (60, 60, 60),
    "charging": (210, 170, 20),
    "stopped": (215, 38, 38),
}

# A ride in one of these states has a patient waiting at the pickup station
# (while docking the chair still stands there until the agent reports it docked).
RIDE_AWAITING_PICKUP = frozenset(
    {RideStatus.QUEUED, RideStatus.ASSIGNED, RideStatus.TO_PICKUP, RideStatus.DOCKING}
)
RIDE_STATUS_RGB: dict[str, RGB] = {
    RideStatus.QUEUED: (150, 150, 150),
    RideStatus.ASSIGNED: (31, 111, 235),
    RideStatus.TO_PICKUP: (31, 111, 235),
    RideStatus.DOCKING: (210, 170, 20),
    RideStatus.TOWING: (46, 160, 67),
    RideStatus.UNDOCKING: (210, 170, 20),
    RideStatus.COMPLETED: (46, 160, 67),
    RideStatus.CANCELLED: (90, 90, 90),
    RideStatus.FAILED: (215, 38, 38),
    RideStatus.STALLED: (230, 126, 34),
}


# Robots in these states are executing (or holding) an order, so its route is live.
ROBOT_WITH_ORDER = frozenset(
    {RobotStatus.BUSY, RobotStatus.CHARGING, RobotStatus.PAUSED, RobotStatus.ESTOPPED}
)


def robot_has_order(status: str) -> bool:
    return status in ROBOT_WITH_ORDER


def robot_status_rgb(status: str) -> RGB:
    return ROBOT_STATUS_RGB.get(status, UNKNOWN_RGB)


def robot_mode_rgb(mode: str | None) -> RGB:
    if mode is None:
        return UNKNOWN_RGB
    return ROBOT_MODE_RGB.get(mode, stable_rgb(mode))


def ride_status_rgb(status: str) -> RGB:
    return RIDE_STATUS_RGB.get(status, UNKNOWN_RGB)


def ride_is_terminal(status: str) -> bool:
    try:
        return RideStatus(status).is_terminal
    except ValueError:
        return False


def ride_awaits_pickup(status: str) -> bool:
    return status in RIDE_AWAITING_PICKUP


def ride_has_patient(status: str) -> bool:
    """The wheelchair is coupled to the robot (towing, undocking)."""
    try:
        return RideStatus(status).patient_on_board
    except ValueError:
        return False


def stable_rgb(name: str) -> RGB:
    """A saturated colour derived from a name, the same in every process and run."""
    hue = (zlib.crc32(name.encode()) % 360) / 360.0
    r, g, b = colorsys.hsv_to_rgb(hue, 0.65, 0.95)
    return (round(r * 255), round(g * 255), round(b * 255))


def css_rgb(rgb: RGB) -> str:
    return f"rgb({rgb[0]},{rgb[1]},{rgb[2]})"


def blocked_caption(blocked: BlockedInfo, *, now: datetime) -> str:
    """ "blocked by a person since 09:32:05 (2 min)": what, and since when (UTC)."""
    kind = blocked.obstacle
    what = f"an {kind}" if kind[:1] in "aeiou" else f"a {kind}"
    since = blocked.since_time()
    return f"blocked by {what} since {since:%H:%M:%S} ({held_for(now - since)})"


def held_for(delta: timedelta) -> str:
    """A wait in seconds, from two minutes on in minutes."""
    seconds = max(0.0, delta.total_seconds())
    if seconds < 120.0:
        return f"{seconds:.0f} s"
    return f"{seconds / 60.0:.0f} min"
