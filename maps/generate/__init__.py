"""Procedurally generated hospital floors: ``towfleet map generate --seed N``.

``generate_map(seed, size_m=..., orient=orient_for_towing)`` returns map data
(docs/map-format.md) that ``parse_map`` accepts, the same for the same seed and size.
A floor varies what real floors vary: the corridor and the rooms off it, bundles of
one to three parallel tapes, taped corners of 45 to 135 degrees either way and arcs
of 0.4 to 3 m, T-junctions and spurs, stations at lane ends and mid-lane facing
either way, chargers in a row, turn-around areas where a ride needs one, tape colours
hospitals use (close pairs included), tags at some junctions and not at others, and
light, dark, checkered or speckled floors. ``survey(hospital)`` says which of these
a map has.

This package may import only ``maps`` and ``protocol``. Which way a station must face
and where a chair must turn round is the towing search's to say, so the caller hands
it in (``orient``: ``routing.orientation.orient_for_towing``); whether robots can work
on a floor is ``routing.map_check``'s (the command keeps only floors it passes).
"""

from __future__ import annotations

from maps.generate.build import (
    DEFAULT_SIZE_M,
    SIZE_LIMITS_M,
    GenerationFailed,
    Orient,
    Orientation,
    check_size,
    generate_map,
)
from maps.generate.floors import FLOOR_STYLES
from maps.generate.palette import CLOSE_PAIRS, TAPE_COLOURS
from maps.generate.survey import Survey, survey

__all__ = [
    "CLOSE_PAIRS",
    "DEFAULT_SIZE_M",
    "FLOOR_STYLES",
    "SIZE_LIMITS_M",
    "TAPE_COLOURS",
    "GenerationFailed",
    "Orient",
    "Orientation",
    "Survey",
    "check_size",
    "generate_map",
    "survey",
]
