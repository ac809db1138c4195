"""An operator's stop command outweighs the agent's states until one shows it (or time runs out)."""

from __future__ import annotations

from server.services.commanded import Commanded, read_flags

NONE: frozenset[str] = frozenset()
TIMEOUT_S = 3.0
ESTOPPED_PAUSED = (True, True, NONE)  # what the agent reports while e-stopped
RELEASED = (False, True, NONE)  # after release_estop: paused until resumed


def test_a_state_sent_before_the_release_is_read_as_released_and_changes_nothing() -> None:
    release = Commanded.of("release_estop", now_monotonic=100.0, timeout_s=TIMEOUT_S)
    assert release is not None and release.until_monotonic == 100.0 + TIMEOUT_S
    reading = read_flags(ESTOPPED_PAUSED, ESTOPPED_PAUSED, release, now_monotonic=100.5)
    assert reading.stale and reading.pending is release
    assert reading.previous == RELEASED and reading.flags == RELEASED


def test_the_first_state_showing_the_command_ends_it() -> None:
    release = Commanded.of("release_estop", now_monotonic=100.0, timeout_s=TIMEOUT_S)
    reading = read_flags(RELEASED, RELEASED, release, now_monotonic=100.2)
    assert not reading.stale and reading.pending is None and reading.flags == RELEASED


def test_a_robot_that_never_takes_the_command_is_believed_after_the_timeout() -> None:
    release = Commanded.of("release_estop", now_monotonic=100.0, timeout_s=TIMEOUT_S)
    late = 100.0 + TIMEOUT_S + 0.01
    reading = read_flags(ESTOPPED_PAUSED, ESTOPPED_PAUSED, release, now_monotonic=late)
    # Read as a change from the commanded flags, so the robot shows e-stopped again at once.
    assert not reading.stale and reading.pending is None
    assert reading.previous == RELEASED and reading.flags == ESTOPPED_PAUSED


def test_each_command_sets_only_its_own_flag_and_fatal_errors_pass_through() -> None:
    fatal = frozenset({"lane_lost"})
    pause = Commanded.of("pause", now_monotonic=0.0, timeout_s=TIMEOUT_S)
    resume = Commanded.of("resume", now_monotonic=0.0, timeout_s=TIMEOUT_S)
    estop = Commanded.of("estop", now_monotonic=0.0, timeout_s=TIMEOUT_S)
    assert pause is not None and resume is not None and estop is not None
    assert pause.applied_to((True, False, fatal)) == (True, True, fatal)
    assert resume.applied_to((False, True, NONE)) == (False, False, NONE)
    assert estop.applied_to((False, False, fatal)) == (True, False, fatal)
    assert estop.shown_by((True, False, NONE)) and not estop.shown_by((False, True, NONE))
    assert Commanded.of("cancel", now_monotonic=0.0, timeout_s=TIMEOUT_S) is None
    assert read_flags(None, RELEASED, None, now_monotonic=0.0).flags == RELEASED


def test_a_state_from_before_the_pause_does_not_end_a_release() -> None:
    """Pause, e-stop, release, and then a state sent before the pause arrives (a backlog)."""
    release = Commanded.of("release_estop", now_monotonic=100.0, timeout_s=TIMEOUT_S)
    running = (False, False, NONE)
    reading = read_flags(RELEASED, running, release, now_monotonic=100.3)
    assert reading.stale and reading.pending is release and reading.flags == RELEASED


def test_a_resume_sent_before_the_agent_took_the_release_waits_for_both() -> None:
    """A state still e-stopped reports paused false; it must not pass for the resume."""
    release = Commanded.of("release_estop", now_monotonic=100.0, timeout_s=TIMEOUT_S)
    resume = Commanded.of("resume", now_monotonic=100.4, timeout_s=TIMEOUT_S)
    assert release is not None and resume is not None
    both = resume.after(release, now_monotonic=100.4)
    assert (both.action, both.estopped, both.paused) == ("resume", False, False)
    assert both.until_monotonic == 100.4 + TIMEOUT_S
    estopped = (True, False, NONE)  # sent before the agent took the release
    reading = read_flags(RELEASED, estopped, both, now_monotonic=100.5)
    assert reading.stale and reading.pending is both and reading.flags == (False, False, NONE)
    reading = read_flags(RELEASED, RELEASED, both, now_monotonic=100.6)  # took the release
    assert reading.stale and reading.pending is both
    running = (False, False, NONE)
    assert not read_flags(RELEASED, running, both, now_monotonic=100.7).stale


def test_a_command_after_one_timed_out_or_shown_expects_only_its_own_flag() -> None:
    release = Commanded.of("release_estop", now_monotonic=100.0, timeout_s=TIMEOUT_S)
    resume = Commanded.of("resume", now_monotonic=104.0, timeout_s=TIMEOUT_S)
    assert release is not None and resume is not None
    assert resume.after(release, now_monotonic=104.0) is resume
    assert resume.after(None, now_monotonic=104.0) is resume
