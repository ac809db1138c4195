"""Where a run changes lanes: does the old tape turn a corner on the transfer node."""

from __future__ import annotations

import numpy as np

from robot_agent.mission.edge_path import EdgePath
from robot_agent.mission.transfers import turns_at_node


def _edge_north_to(y_end: float) -> EdgePath:
    return EdgePath(np.column_stack([np.full(5, 2.0), np.linspace(0.0, y_end, 5)]))


def test_an_old_tape_turning_east_at_the_node_is_a_corner() -> None:
    x = np.arange(2.01, 3.5, 0.01)
    beyond = np.column_stack([x, np.full(len(x), 4.0)])
    assert turns_at_node(_edge_north_to(4.0), beyond)


def test_an_old_tape_going_on_or_ending_is_not() -> None:
    y = np.arange(4.01, 5.5, 0.01)
    on = np.column_stack([np.full(len(y), 2.0), y])
    assert not turns_at_node(_edge_north_to(4.0), on)
    assert not turns_at_node(_edge_north_to(4.0), np.zeros((0, 2)))
    # a gentle bend (20 deg) is followed on, not stopped at
    bend = np.array([2.0, 4.0]) + np.outer(np.arange(0.01, 1.0, 0.01), [0.342, 0.940])
    assert not turns_at_node(_edge_north_to(4.0), bend)
