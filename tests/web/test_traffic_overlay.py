"""The traffic overlay's drawing: reservations in their robot's colour, waits in red."""

from __future__ import annotations

import numpy as np

from web.traffic_overlay import LIFT_M, WAIT_RGB, robot_rgb, traffic_parts

TRAFFIC = {
    "reservations": [
        {"robot_id": "a", "resource": "segment:1", "outline": [[1.0, 2.0], [2.0, 2.0], [3.0, 2.0]]},
        {"robot_id": "a", "resource": "slot:Lobby", "outline": [[3.0, 2.0], [4.0, 2.0]]},
        {"robot_id": "b", "resource": "segment:7", "outline": [[9.0, 1.0], [9.0, 3.0]]},
    ],
    "waits": [{"robot_id": "b", "resource": "slot:Lobby", "blocked_by": ["a"]}],
}


def test_each_robots_reservations_are_one_part_in_its_colour_above_the_tapes() -> None:
    held, waits = traffic_parts(TRAFFIC)
    points, colors = held["a"]
    assert points.shape == (3, 2, 3)  # two segments of the first outline, one of the second
    assert np.allclose(points[:, :, 2], LIFT_M)
    assert {tuple(c) for c in colors.reshape(-1, 3)} == {robot_rgb("a")}
    assert robot_rgb("a") != robot_rgb("b")
    wait_points, wait_colors = waits["b"]
    assert np.allclose(wait_points[0, :, :2], [[3.0, 2.0], [4.0, 2.0]])
    assert {tuple(c) for c in wait_colors.reshape(-1, 3)} == {WAIT_RGB}
    assert "a" not in waits


def test_nothing_is_drawn_for_a_dispatcher_with_traffic_off() -> None:
    assert traffic_parts({"enabled": False, "reservations": [], "waits": []}) == ({}, {})
