"""Tape colours hospitals use, and colouring the tapes of a floor so that tapes in
view of each other stay apart.

Close pairs (red beside orange, blue beside purple, green beside teal) are drawn on
purpose: hospitals use them, and the agent must tell them apart. A pair whose hues
the agent would confuse under some lighting preset (``protocol.lighting.hue_clearance``
at most 0, orange and yellow here) is never put in view of each other.
"""

from __future__ import annotations

import numpy as np

from protocol.lighting import hue_clearance
from protocol.robot import LANE_HUE_MARGIN_DEG

RGB = tuple[int, int, int]

TAPE_COLOURS: dict[str, RGB] = {
    "red": (200, 30, 40),
    "orange": (235, 120, 30),
    "yellow": (235, 185, 20),
    "green": (20, 150, 70),
    "teal": (0, 140, 140),
    "blue": (25, 90, 200),
    "purple": (110, 60, 180),
    "pink": (220, 60, 150),
}
CLOSE_PAIRS: tuple[tuple[str, str], ...] = (
    ("red", "orange"),
    ("blue", "purple"),
    ("green", "teal"),
)
CLOSE_PAIR_CHANCE = 0.6  # a tape beside one of a close pair takes its partner this often


def confusable(a: str, b: str) -> bool:
    """Whether the agent may take one of the two colours for the other."""
    clearance = hue_clearance(TAPE_COLOURS[a], TAPE_COLOURS[b], LANE_HUE_MARGIN_DEG)
    return clearance.clearance_deg <= 0.0


def partner(colour: str) -> str | None:
    for a, b in CLOSE_PAIRS:
        if colour in (a, b):
            return b if colour == a else a
    return None


def colour_tapes(
    order: list[str], in_view: dict[str, set[str]], rng: np.random.Generator
) -> dict[str, str]:
    """A colour name per tape, in ``order``: never one a tape in view already has or
    would be confused with; a colour no tape has yet when one is left (hospitals give
    each department its own), and then the close-pair partner of a tape in view
    ``CLOSE_PAIR_CHANCE`` of the time."""
    out: dict[str, str] = {}
    names = list(TAPE_COLOURS)
    for key in order:
        near = [out[k] for k in sorted(in_view.get(key, ())) if k in out]
        allowed = [c for c in names if c not in near and not any(confusable(c, n) for n in near)]
        if not allowed:
            raise ValueError(f"no tape colour fits beside {', '.join(near)}")
        fresh = [c for c in allowed if c not in out.values()] or allowed
        partners = [p for n in near if (p := partner(n)) in fresh]
        if partners and rng.random() < CLOSE_PAIR_CHANCE:
            out[key] = partners[int(rng.integers(len(partners)))]
        else:
            out[key] = fresh[int(rng.integers(len(fresh)))]
    return out
