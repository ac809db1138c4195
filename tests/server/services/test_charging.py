"""Charging policy: the thresholds and the nearest free charger."""

from __future__ import annotations

import math

from server.services.charging import charge_complete, nearest_free_charger, needs_charge


def test_charging_policy_thresholds_and_the_nearest_free_charger() -> None:
    assert needs_charge(0.2, charge_below_soc=0.25)
    assert not needs_charge(0.3, charge_below_soc=0.25)
    assert not needs_charge(None, charge_below_soc=0.25)
    assert charge_complete(0.95, charge_until_soc=0.95)
    distances = {"C1": 12.0, "C2": 4.0, "C3": math.inf}
    assert nearest_free_charger(distances, set()) == "C2"
    assert nearest_free_charger(distances, {"C2"}) == "C1"
    assert nearest_free_charger(distances, {"C1", "C2"}) is None
