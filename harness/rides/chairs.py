"""The world around a ride: when a ride is assigned, its wheelchair waits at the pickup.

The chair is the requested catalog model, or a random one the robot's Expander
can grip (a hospital sends a towing robot only for chairs it can take; the
extra-wide model is used only when asked for). A porter parks it roughly where
the floor marks say, so its W frame is placed at the station's nominal chair pose
(docked pose moved l_v back) with a seeded error:

    lateral ~ N(0, 1.2 cm), yaw ~ N(0, 1 deg), along ~ N(0, 2 cm)

and with probability ``P_LATERAL_OUTLIER`` the lateral error is 5.5-8 cm (outside
the ramp's +-5 cm capture: the casters miss and the robot must search), with
``P_YAW_OUTLIER`` the yaw error is 9-11 deg (outside the +-8 deg capture).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from protocol.agent_link import Order
from protocol.geometry import Pose2D
from protocol.robot import WHEELCHAIR_CATALOG, RobotSpec
from sim.wheelchair import CASTER_WIDTH_M
from sim.world import World, WorldError

LATERAL_SIGMA_M = 0.012
YAW_SIGMA_RAD = math.radians(1.0)
ALONG_SIGMA_M = 0.02
P_LATERAL_OUTLIER = 0.04
P_YAW_OUTLIER = 0.005


@dataclass(frozen=True, slots=True)
class ChairPlacement:
    chair_id: str
    model: str
    station: str
    lateral_m: float
    yaw_rad: float
    along_m: float

    @property
    def outside_capture(self) -> bool:
        return abs(self.lateral_m) > 0.05 or abs(self.yaw_rad) > math.radians(8.0)


def grippable_models(spec: RobotSpec) -> list[str]:
    """Catalog models whose caster inner faces the pads can reach and press."""
    dock = spec.dock
    return [
        name
        for name, m in WHEELCHAIR_CATALOG.items()
        if dock.expander_min_span_m < m.caster_spacing_m - CASTER_WIDTH_M < dock.expander_max_span_m
    ]


def nominal_chair_pose(station_pose: Pose2D, model: str) -> Pose2D:
    """W of a chair exactly where a docked robot at ``station_pose`` would hold it."""
    return station_pose.compose(Pose2D(-WHEELCHAIR_CATALOG[model].l_v_m, 0.0, 0.0))


def placement_error(rng: random.Random, *, outliers: bool = True) -> tuple[float, float, float]:
    """(lateral m, yaw rad, along m) of a porter's parking, module docstring; without
    ``outliers`` every chair lands within the ramp's capture (careful porters)."""
    lateral = rng.gauss(0.0, LATERAL_SIGMA_M)
    yaw = rng.gauss(0.0, YAW_SIGMA_RAD)
    if rng.random() < P_LATERAL_OUTLIER and outliers:
        lateral = rng.choice((-1.0, 1.0)) * rng.uniform(0.055, 0.08)
    if rng.random() < P_YAW_OUTLIER and outliers:
        yaw = rng.choice((-1.0, 1.0)) * math.radians(rng.uniform(9.0, 11.0))
    along = max(-0.05, min(0.05, rng.gauss(0.0, ALONG_SIGMA_M)))
    return lateral, yaw, along


class RideWorld:
    """Places a chair at the pickup of every ride order a robot receives."""

    def __init__(
        self, world: World, *, seed: int, model: str | None = None, outliers: bool = True
    ) -> None:
        if model is not None and model not in WHEELCHAIR_CATALOG:
            raise ValueError(
                f"wheelchair: unknown model {model!r} (known: {', '.join(WHEELCHAIR_CATALOG)})"
            )
        self.world = world
        self._rng = random.Random(f"ride-world:{seed}")
        self._model = model
        self._outliers = outliers
        self.placements: list[ChairPlacement] = []

    def place(self, station: str, *, model: str | None = None) -> ChairPlacement:
        st = self.world.hospital.station(station)
        name = model or self._model or self._rng.choice(grippable_models(self.world.spec))
        lateral, yaw, along = placement_error(self._rng, outliers=self._outliers)
        m = WHEELCHAIR_CATALOG[name]
        # yaw about the caster midpoint, so the casters' lateral offset is ``lateral``
        mid = Pose2D(m.caster_offset_m - m.l_v_m - along, lateral, yaw)
        w_pose = st.pose.pose().compose(mid).compose(Pose2D(-m.caster_offset_m, 0.0, 0.0))
        self._clear_station(station)
        chair_id = self.world.place_wheelchair(
            name, w_pose, chair_id=f"chair-{station}-{len(self.placements) + 1}"
        )
        placement = ChairPlacement(chair_id, name, station, lateral, yaw, along)
        self.placements.append(placement)
        return placement

    def _clear_station(self, station: str) -> None:
        """A chair left from an earlier ride at this station is wheeled away first."""
        for p in self.placements:
            if p.station == station:
                self.wheel_away(p.chair_id)

    def wheel_away(self, chair_id: str) -> bool:
        """Staff take a delivered (or never docked) chair off the floor; not one on a deck."""
        if chair_id not in self.world.chair_ids:
            return False
        try:
            self.world.remove_wheelchair(chair_id)
        except WorldError:
            return False
        return True

    def wheel_away_undocked(self) -> None:
        """After a delivery: every chair no robot holds leaves the floor with its patient."""
        for chair_id in list(self.world.chair_ids):
            self.wheel_away(chair_id)

    def on_order(self, order: Order) -> ChairPlacement | None:
        """A ride order: its chair waits at the dock node's station."""
        for node in order.nodes:
            for action in node.actions:
                if action.action_type == "dock" and node.station is not None:
                    return self.place(node.station, model=action.wheelchair_model)
        return None
