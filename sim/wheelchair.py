"""A manual wheelchair on the floor: catalog model, true (as-built) geometry, pose of W.

Frame W (DESIGN.md): origin at the midpoint of the main axle, x toward the front
casters, y left. The catalog (protocol.robot.WHEELCHAIR_CATALOG) is what the
agent knows; the chair in the simulator is built to it within a seeded
manufacturing tolerance, so docking and towing see the true geometry, not the
brochure. The catalog's ``l_v_m - caster_offset_m`` is where the caster axles
come to rest in front of the robot's stopper; a caster-offset error therefore
moves l_v by the same amount.
"""

from __future__ import annotations

import math
import random

from protocol.geometry import Pose2D, wrap_angle
from protocol.robot import WheelchairModel
from sim.robot_body import Pose

CASTER_WIDTH_M = 0.05  # [m] caster tyre width; the pads press the inner faces
DEFAULT_TOLERANCE_M = 0.003  # [m] manufacturing tolerance on spacings and offsets
DEFAULT_OCCUPANT_KG = 75.0  # [kg] a seated patient
CASTER_LOAD_FRACTION = 0.3  # share of the chair + occupant weight on the casters
LATERAL_FRICTION_BRAKES_OFF = 0.15  # caster swivel scrub, main wheels free to roll
LATERAL_FRICTION_BRAKES_ON = 0.6  # parking brakes lock the main wheels
GRAVITY_MPS2 = 9.81
SEAT_X_FRACTION = 0.5  # seat centre, as a fraction of the axle-to-caster distance


def manufactured_model(
    nominal: WheelchairModel, rng: random.Random, tolerance_m: float
) -> WheelchairModel:
    """The as-built chair: each dimension off by N(0, (tol/2)^2) clipped to +-tol."""

    def err() -> float:
        return max(-tolerance_m, min(tolerance_m, rng.gauss(0.0, tolerance_m / 2.0)))

    offset_err = err()
    return nominal.model_copy(
        update={
            "caster_spacing_m": nominal.caster_spacing_m + err(),
            "caster_offset_m": nominal.caster_offset_m + offset_err,
            "l_v_m": nominal.l_v_m + offset_err,
            "main_wheel_track_m": nominal.main_wheel_track_m + err(),
        }
    )


class Wheelchair:
    """One chair: its catalog model, its true geometry and the true pose of W in G."""

    def __init__(
        self,
        chair_id: str,
        model: WheelchairModel,
        pose: Pose2D,
        *,
        seed: int,
        tolerance_m: float = DEFAULT_TOLERANCE_M,
        occupant_mass_kg: float = DEFAULT_OCCUPANT_KG,
        brakes_on: bool = False,
    ) -> None:
        if not 0.0 <= tolerance_m <= 0.02:
            raise ValueError(f"tolerance_m: {tolerance_m} m is outside 0..0.02 m")
        if not 0.0 <= occupant_mass_kg <= 300.0:
            raise ValueError(f"occupant_mass_kg: {occupant_mass_kg} kg is outside 0..300 kg")
        self.chair_id = chair_id
        self.model = model
        self.true_model = manufactured_model(model, random.Random(seed), tolerance_m)
        self.pose: Pose = (pose.x_m, pose.y_m, wrap_angle(pose.yaw_rad))
        self.occupant_mass_kg = occupant_mass_kg
        self.brakes_on = brakes_on
        self.docked_to: str | None = None

    def pose2d(self) -> Pose2D:
        return Pose2D(*self.pose)

    def caster_points_w(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """(left, right) caster centres in W, true geometry."""
        m = self.true_model
        half = m.caster_spacing_m / 2.0
        return (m.caster_offset_m, half), (m.caster_offset_m, -half)

    def seat_point_w(self) -> tuple[float, float]:
        """Where the occupant sits, in W: between the main axle and the casters."""
        return (SEAT_X_FRACTION * self.true_model.caster_offset_m, 0.0)

    def total_mass_kg(self) -> float:
        return self.true_model.mass_kg + self.occupant_mass_kg

    def lateral_breakaway_n(self) -> float:
        """Side force on the caster pair that starts the chair's front sliding sideways.

        F = mu * f_caster * (m_chair + m_occupant) g; with the brakes off the main
        wheels roll and the front swings about the main axle against caster scrub.
        """
        mu = LATERAL_FRICTION_BRAKES_ON if self.brakes_on else LATERAL_FRICTION_BRAKES_OFF
        return mu * CASTER_LOAD_FRACTION * self.total_mass_kg() * GRAVITY_MPS2

    def swing_front(self, lateral_m: float) -> None:
        """Yaw W about its origin so the caster midpoint moves ``lateral_m`` along W's y."""
        x, y, yaw = self.pose
        self.pose = (x, y, wrap_angle(yaw + lateral_m / self.true_model.caster_offset_m))

    def shift(self, dx_m: float, dy_m: float) -> None:
        """Translate W in G (the chair rolled or was pushed)."""
        x, y, yaw = self.pose
        self.pose = (x + dx_m, y + dy_m, yaw)

    def __repr__(self) -> str:
        x, y, yaw = self.pose
        return (
            f"Wheelchair({self.chair_id!r}, {self.model.name}, "
            f"pose=({x:.3f}, {y:.3f}, {math.degrees(yaw):.1f} deg))"
        )
