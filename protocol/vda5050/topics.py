"""VDA 5050 topic names and per-topic header ids.

``{interface}/{majorVersion}/{manufacturer}/{serialNumber}/{topic}``, for example
``uagv/v2/TowFleet/tow-1/state``. TowFleet's robot id is the serial number.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from datetime import datetime
from typing import Literal

from protocol.errors import TowFleetError
from protocol.vda5050.messages import MAJOR_VERSION, VDA_VERSION, vda_timestamp

TopicName = Literal["order", "instantActions", "state", "visualization", "connection", "factsheet"]
TOPICS: tuple[TopicName, ...] = (
    "order",
    "instantActions",
    "state",
    "visualization",
    "connection",
    "factsheet",
)
DEFAULT_INTERFACE = "uagv"
DEFAULT_MANUFACTURER = "TowFleet"
# MQTT forbids + # / in a topic level; the standard also asks for plain characters.
_LEVEL = re.compile(r"^[A-Za-z0-9_.:-]{1,64}$")


class TopicError(TowFleetError, ValueError):
    """A topic level or a received topic that does not fit the VDA 5050 layout."""


def check_level(value: str, what: str) -> str:
    if not _LEVEL.match(value):
        raise TopicError(
            f"{what}: {value!r} is not a valid MQTT topic level (letters, digits, _ . : -)"
        )
    return value


@dataclass(frozen=True)
class VdaNamespace:
    """The first two topic levels, shared by a master control and its vehicles."""

    interface: str = DEFAULT_INTERFACE
    major: str = MAJOR_VERSION

    def __post_init__(self) -> None:
        check_level(self.interface, "interface")
        check_level(self.major, "major version")

    def topic(self, manufacturer: str, serial: str, name: TopicName) -> str:
        return f"{self.interface}/{self.major}/{manufacturer}/{serial}/{name}"

    def all_vehicles(self, name: TopicName) -> str:
        """The subscription filter for ``name`` of every vehicle of every manufacturer."""
        return f"{self.interface}/{self.major}/+/+/{name}"

    def parse(self, topic: str) -> tuple[str, str, str]:
        """(manufacturer, serial number, topic name) of a received topic."""
        parts = topic.split("/")
        if len(parts) != 5 or parts[0] != self.interface or parts[1] != self.major:
            raise TopicError(f"topic {topic!r} is not {self.interface}/{self.major}/M/S/NAME")
        if parts[4] not in TOPICS:
            raise TopicError(f"topic {topic!r}: unknown subtopic {parts[4]!r}")
        return parts[2], parts[3], parts[4]


@dataclass
class HeaderCounter:
    """One sender's header fields: ``headerId`` counts per topic from 0 (the standard)."""

    manufacturer: str
    serial_number: str
    version: str = VDA_VERSION
    _next: dict[str, int] = field(default_factory=dict)

    def header(self, topic: TopicName, when: datetime | None = None) -> dict[str, object]:
        header_id = self._next.get(topic, 0)
        self._next[topic] = header_id + 1
        return {
            "headerId": header_id,
            "timestamp": vda_timestamp(when),
            "version": self.version,
            "manufacturer": self.manufacturer,
            "serialNumber": self.serial_number,
        }
