"""E-stop and pause switched on the robot itself act on changes, not on levels."""

from __future__ import annotations

from protocol.states import RobotStatus
from server.db.models import Robot
from server.services.state_reconciler import stop_flag_change

B = RobotStatus
NONE: frozenset[str] = frozenset()


def _robot(status: RobotStatus, *, ride_id: int | None = None) -> Robot:
    return Robot(id="tow-1", name="tow-1", status=status.value, ride_id=ride_id)


def test_an_e_stop_on_the_robot_stops_it_and_its_release_leaves_it_paused() -> None:
    assert stop_flag_change(_robot(B.BUSY, ride_id=3), None, (True, False, NONE)) == (
        B.ESTOPPED,
        "e-stop on the robot",
    )
    released = stop_flag_change(_robot(B.ESTOPPED), (True, False, NONE), (False, True, NONE))
    assert released == (B.PAUSED, "e-stop released on the robot")


def test_a_pause_the_dispatcher_just_recorded_is_not_undone_by_a_stale_state() -> None:
    # Paused by an operator; the agent's next state was sent before it saw the pause.
    assert stop_flag_change(_robot(B.PAUSED), (False, False, NONE), (False, False, NONE)) is None


def test_resuming_on_the_robot_returns_to_the_ride_or_to_idle() -> None:
    before, after = (False, True, NONE), (False, False, NONE)
    assert stop_flag_change(_robot(B.PAUSED, ride_id=9), before, after) == (
        B.BUSY,
        "resumed on the robot",
    )
    assert stop_flag_change(_robot(B.PAUSED), before, after) == (B.IDLE, "resumed on the robot")
    assert stop_flag_change(_robot(B.IDLE), None, (False, True, NONE)) == (
        B.PAUSED,
        "paused on the robot",
    )
    assert stop_flag_change(_robot(B.OFFLINE), None, (True, False, NONE)) is None
