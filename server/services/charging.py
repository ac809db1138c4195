"""When an idle robot goes to charge, where, and when it is done. Pure functions.

An idle robot whose state of charge is below ``charge_below_soc`` is sent to the
nearest free charger (by lane-route distance); a charging robot becomes idle again
once it reports ``charge_until_soc``. A charger is taken while a robot is charging
at it or on its way there.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Set


def needs_charge(soc: float | None, *, charge_below_soc: float) -> bool:
    return soc is not None and soc < charge_below_soc


def charge_complete(soc: float | None, *, charge_until_soc: float) -> bool:
    return soc is not None and soc >= charge_until_soc


def nearest_free_charger(distance_to_m: Mapping[str, float], taken: Set[str]) -> str | None:
    """The reachable charger with the shortest route that no other robot holds."""
    options = [
        (d, name) for name, d in distance_to_m.items() if name not in taken and math.isfinite(d)
    ]
    return min(options)[1] if options else None
