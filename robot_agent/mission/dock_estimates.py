"""What the pad load cells and the Expander's travel say about the chair on the deck.

All quantities are in the robot frame R at the end of an attempt (x forward, y
left). With the pads at +-S/2 (S the pad span) pressing the casters' inner faces
with stiffness k, the left and right loads are L = k (S/2 - y_l) and
R = k (y_r + S/2) for inner faces at y_l > 0 > y_r, so

    inner spacing  y_l - y_r = S - (L + R) / k
    caster offset  m = (y_l + y_r) / 2 = (R - L) / (2 k)                     (1)

The first pad to touch (load above the contact threshold) does so when its
caster's inner face sits at +-S_1/2, before anything moved: the offset then was

    m_0 = +(w_in / 2 - S_1 / 2)  if the right pad touched first (chair left of centre)
    m_0 = -(w_in / 2 - S_1 / 2)  if the left pad touched first                (2)

Pushing on one side swings a free chair's front about its main axle until the
imbalance drops below its breakaway force; moving the caster midpoint by
m - m_0 yaws W by (m - m_0) / c with c the chair's caster offset (3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from protocol.geometry import Pose2D
from protocol.robot import WHEELCHAIR_CATALOG, DockSpec, WheelchairModel

FirstContact = Literal["left", "right", "both"]


@dataclass(frozen=True, slots=True)
class PadContact:
    """Pad span (m) when a pad first touched, and which pad it was."""

    span_m: float
    side: FirstContact


@dataclass(frozen=True, slots=True)
class GripEstimate:
    """The chair on the pads, estimated from the loads and the contact history."""

    inner_spacing_m: float  # caster inner faces apart, Eq. (1)
    offset_m: float  # caster midpoint along R's y now, Eq. (1)
    offset_at_contact_m: float  # before the pads moved anything, Eq. (2)
    chair_yaw_rad: float  # W's yaw in R caused by the pads' swing, Eq. (3)
    model: WheelchairModel  # the catalog model used for c and l_v


def pad_span_m(spec: DockSpec, travel_m: float) -> float:
    """Pad-to-pad width for a per-side travel from fully retracted."""
    return spec.expander_min_span_m + 2.0 * travel_m


def identify_model(inner_spacing_m: float, tyre_width_m: float) -> WheelchairModel:
    """The catalog model whose caster spacing is nearest the measured one."""
    spacing = inner_spacing_m + tyre_width_m
    return min(WHEELCHAIR_CATALOG.values(), key=lambda m: abs(m.caster_spacing_m - spacing))


def estimate_grip(
    spec: DockSpec,
    *,
    travel_m: float,
    left_load_n: float,
    right_load_n: float,
    contact: PadContact | None,
    model: WheelchairModel | None,
    tyre_width_m: float,
) -> GripEstimate:
    """Eq. (1)-(3) from the held loads; ``model`` None: identified from the spacing."""
    k = spec.pad_stiffness_n_per_m
    span = pad_span_m(spec, travel_m)
    inner = span - (left_load_n + right_load_n) / k
    offset = (right_load_n - left_load_n) / (2.0 * k)
    chosen = model if model is not None else identify_model(inner, tyre_width_m)
    if contact is None or contact.side == "both":
        at_contact = offset
    else:
        magnitude = max(0.0, inner / 2.0 - contact.span_m / 2.0)
        at_contact = magnitude if contact.side == "right" else -magnitude
    yaw = (offset - at_contact) / chosen.caster_offset_m
    return GripEstimate(inner, offset, at_contact, yaw, chosen)


def realigned_target(robot_pose: Pose2D, grip: GripEstimate) -> Pose2D:
    """The docking pose parallel to the chair as it now stands, from the robot's pose.

    The casters sit at y = m in R and W is yawed by phi; W's origin lies c behind the
    caster midpoint along W's x, the robot's docked centre l_v ahead of it:
    y_dock = m + (l_v - c) sin(phi), yaw_dock = phi (in R).
    """
    m = grip.model
    phi = grip.chair_yaw_rad
    lateral = grip.offset_m + (m.l_v_m - m.caster_offset_m) * math.sin(phi)
    return robot_pose.compose(Pose2D(0.0, lateral, phi))


def search_offset_m(attempt_index: int, step_m: float) -> float:
    """Lateral search after the casters missed: 0, +s, -s, +2s, -2s, ..."""
    if attempt_index == 0:
        return 0.0
    k = (attempt_index + 1) // 2
    return k * step_m if attempt_index % 2 == 1 else -k * step_m
