"""The VDA 5050 link's fixed-rate ticks (state at 1 Hz, visualization at 10 Hz) keep their phase."""

from __future__ import annotations

import pytest

from robot_agent.vda5050_client import next_tick


def test_a_tick_on_time_is_one_period_later() -> None:
    assert next_tick(10.0, 0.1, now=10.05) == pytest.approx(10.1)


def test_a_late_loop_skips_the_missed_ticks_and_keeps_the_grid() -> None:
    # due at 10.0 on a 0.1 s grid, the loop comes back at 10.37: the ticks at 10.1, 10.2
    # and 10.3 are skipped (no burst), the next is 10.4, on the grid, not 10.47
    due = next_tick(10.0, 0.1, now=10.37)
    assert due == pytest.approx(10.4)
    assert due > 10.37


def test_links_started_apart_stay_apart_through_a_stall() -> None:
    # two links 30 ms apart on a 100 ms grid; the loop stalls 0.55 s; they stay 30 ms apart
    # (a tick snapped to "now" would give both the same phase for good)
    a, b = 0.00, 0.03
    a, b = next_tick(a, 0.1, now=0.55), next_tick(b, 0.1, now=0.55)
    for _ in range(20):
        a, b = next_tick(a, 0.1, now=a), next_tick(b, 0.1, now=b)
    assert b - a == pytest.approx(0.03)
