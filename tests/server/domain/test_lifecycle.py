"""The ride and robot transition tables: every legal move, and every illegal one refused."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from protocol.states import ACTIVE_RIDE_STATUSES, RideStatus, RobotStatus
from server.domain.errors import IllegalTransition
from server.domain.lifecycle import (
    RIDE_TRANSITIONS,
    ROBOT_TRANSITIONS,
    check_ride,
    check_robot,
    ride_can,
)

R = RideStatus


def test_every_state_has_a_row_and_terminal_states_have_no_exit() -> None:
    assert set(RIDE_TRANSITIONS) == set(RideStatus)
    assert set(ROBOT_TRANSITIONS) == set(RobotStatus)
    for status in (R.COMPLETED, R.CANCELLED, R.FAILED):
        assert status.is_terminal and RIDE_TRANSITIONS[status] == frozenset()


def test_the_happy_path_is_allowed_in_order() -> None:
    path = [R.QUEUED, R.ASSIGNED, R.TO_PICKUP, R.DOCKING, R.TOWING, R.UNDOCKING, R.COMPLETED]
    for a, b in itertools.pairwise(path):
        check_ride(7, a, b)


def test_cancelling_a_towing_ride_is_refused_with_the_reason() -> None:
    with pytest.raises(IllegalTransition) as err:
        check_ride(12, R.TOWING, R.CANCELLED)
    assert err.value.reason == (
        "ride 12 cannot go from towing to cancelled: "
        "a patient is being towed; pause or e-stop the robot instead"
    )


def test_an_e_stopped_robot_must_be_released_before_it_drives_again() -> None:
    with pytest.raises(IllegalTransition) as err:
        check_robot("tow-1", RobotStatus.ESTOPPED, RobotStatus.BUSY)
    assert "release the e-stop first" in err.value.reason
    check_robot("tow-1", RobotStatus.ESTOPPED, RobotStatus.PAUSED)


def test_a_busy_robot_cannot_be_taken_out_of_service() -> None:
    with pytest.raises(IllegalTransition, match="it holds a ride"):
        check_robot("tow-1", RobotStatus.BUSY, RobotStatus.OUT_OF_SERVICE)


def test_the_active_statuses_are_those_between_assignment_and_the_end() -> None:
    assert set(ACTIVE_RIDE_STATUSES) == {
        R.ASSIGNED,
        R.TO_PICKUP,
        R.DOCKING,
        R.TOWING,
        R.UNDOCKING,
        R.STALLED,
    }
    assert all(s.holds_robot for s in ACTIVE_RIDE_STATUSES)
    assert not any(s.holds_robot for s in (R.QUEUED, R.COMPLETED, R.CANCELLED, R.FAILED))


# Where the dispatcher lets a stalled ride go (services/progress.py): a ride that stalled
# with a patient on board resumes at or after the phase it stalled in, or fails; the
# table alone allows more out of STALLED because it does not know that phase.
_AFTER_BOARDING = frozenset({R.TOWING, R.UNDOCKING, R.COMPLETED, R.FAILED})


@given(st.lists(st.sampled_from(list(RideStatus)), max_size=30))
@example([R.ASSIGNED, R.STALLED, R.TOWING, R.STALLED, R.QUEUED, R.ASSIGNED])  # found by CI
def test_no_walk_through_the_table_requeues_a_ride_once_a_patient_is_on_board(
    proposals: list[RideStatus],
) -> None:
    """Apply random proposals, keeping the legal ones (the table's, and out of STALLED
    the dispatcher's rule): after towing, never queued, cancelled or sent back again."""
    status, boarded, stalled_boarded = R.QUEUED, False, False
    for target in proposals:
        if not ride_can(status, target):
            continue
        if status is R.STALLED and stalled_boarded and target not in _AFTER_BOARDING:
            continue  # the dispatcher never makes this move
        boarded = boarded or status.patient_on_board
        if boarded:
            assert target not in (R.QUEUED, R.CANCELLED, R.ASSIGNED, R.TO_PICKUP, R.DOCKING)
        if target is R.STALLED:
            stalled_boarded = status.patient_on_board
        status = target
        if status.is_terminal:
            assert RIDE_TRANSITIONS[status] == frozenset()


def test_out_of_stalled_the_table_alone_would_requeue_a_ride_that_stalled_towing() -> None:
    """Why the walk above applies the dispatcher's rule: the table cannot tell where a
    stalled ride stalled, so that guard lives in services/progress.py."""
    assert ride_can(R.TOWING, R.STALLED) and ride_can(R.STALLED, R.QUEUED)
    assert not ride_can(R.TOWING, R.QUEUED)
