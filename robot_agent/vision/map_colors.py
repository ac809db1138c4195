"""Lane colours calibrated against every tape of the map (issue 13: close colours).

A tape's hue range is its own hue +- ``hue_margin``, narrowed so that it never
reaches half way to the hue of any other colour on the floor (``calibrate``):
red (hue 178) beside orange (13) keeps 171..5 and orange 9..17, where the fixed
margin alone would give both the hues 5 and 6. The saturation and value floors
are the vision settings' (``VisionSettings.s_min`` and ``v_min``).
"""

from __future__ import annotations

from protocol.hospital_map import HospitalMap, Lane
from robot_agent.vision.lane_mask import LaneColor, LaneColorError, calibrate
from robot_agent.vision.settings import VisionSettings


def map_lane_color(hospital: HospitalMap, lane: Lane, settings: VisionSettings) -> LaneColor:
    """The followed ``lane``'s colour, its hue range kept apart from every other
    colour name's tape on the map (the first lane of each name stands for it).

    Two colours of the same hue cannot be kept apart (``towfleet map check`` flags
    them); then the tape's own hue +- ``hue_margin`` is used, as without a map.
    """
    tapes = {other.color: other.rgb for other in hospital.lanes if other.color != lane.color}
    tapes = {**tapes, lane.color: lane.rgb}
    try:
        colors = calibrate(
            tapes, max_margin=settings.hue_margin, s_min=settings.s_min, v_min=settings.v_min
        )
    except LaneColorError:
        return LaneColor.from_rgb(
            lane.color,
            lane.rgb,
            hue_margin=settings.hue_margin,
            s_min=settings.s_min,
            v_min=settings.v_min,
        )
    return colors[lane.color]
