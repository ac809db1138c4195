"""What stands on the floor besides the fleet: people, and beds and carts left on a tape.

A real deployment does not know this: its robots report only what blocks them (the
protective field's ``blocked`` event, docs/agent-link.md). A simulator does, and
publishes it so the dashboard can draw the world the robots drive in (the demo, a
fleet bench): a ``FloorSnapshot`` of every person and parked object at one instant
of the simulated clock. Units are the map's (metres in G, radians).
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

FloorObjectKind = Literal["person", "bed", "cart"]
MAX_FLOOR_OBJECTS = 500


class FloorObject(BaseModel):
    """One body on the floor: a person is a circle of ``radius_m``, a bed or cart a
    rectangle ``length_m`` x ``width_m`` (its length along ``yaw_rad``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    id: str = Field(min_length=1, max_length=64)
    kind: FloorObjectKind
    x_m: float = Field(ge=-1e4, le=1e4)
    y_m: float = Field(ge=-1e4, le=1e4)
    yaw_rad: float = Field(default=0.0, ge=-10.0, le=10.0)
    length_m: float = Field(default=0.0, ge=0, le=10.0, description="beds and carts")
    width_m: float = Field(default=0.0, ge=0, le=10.0, description="beds and carts")
    radius_m: float = Field(default=0.0, ge=0, le=2.0, description="people")
    height_m: float = Field(default=1.0, gt=0, le=3.0)
    speed_mps: float = Field(default=0.0, ge=0, le=10.0)


class FloorSnapshot(BaseModel):
    """Everything on the floor at ``t_s`` of the simulated clock."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    t_s: float = Field(ge=0)
    objects: list[FloorObject] = Field(default_factory=list, max_length=MAX_FLOOR_OBJECTS)
