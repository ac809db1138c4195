"""An operator's stop command against the agent's reports of its stop flags.

A pause, resume, e-stop or release from the API is sent to the agent and then
recorded, but states the agent sent before it took the command are still on
the way and still show the old flags (a stale ``estopped`` right after a
release would put the robot back to ``estopped`` and refuse the next resume).
So the command is authoritative until a state shows the flag it sets: a state
that contradicts it is read with the commanded value, and no stop-flag change
is derived from it; a command sent while an earlier one is still unshown expects
both (``Commanded.after``). A robot that has not shown the flag after
``timeout_s`` (``TOWFLEET_COMMAND_ACK_TIMEOUT_S``) did not take the command; from then on its reports win again
(read as a change from the commanded flags, so the status follows them at once).
"""

from __future__ import annotations

from dataclasses import dataclass

from protocol.agent_link import InstantActionType

Flags = tuple[bool, bool, frozenset[str]]  # (estopped, paused, fatal error codes)

# instant action -> (estopped, paused) it sets; None: that flag is not its business
_SETS: dict[str, tuple[bool | None, bool | None]] = {
    "pause": (None, True),
    "resume": (None, False),
    "estop": (True, None),
    # the agent stays paused after a release (a resume is needed): a state still showing the
    # robot running is older than the pause and the e-stop, not an answer to the release
    "release_estop": (False, True),
}


@dataclass(frozen=True, slots=True)
class Commanded:
    """The stop flags a command sent at some moment sets, until ``until_monotonic``."""

    action: str
    estopped: bool | None
    paused: bool | None
    until_monotonic: float

    @classmethod
    def of(
        cls, action: InstantActionType, *, now_monotonic: float, timeout_s: float
    ) -> Commanded | None:
        """The expectation an instant action creates; None for one that sets no flag."""
        sets = _SETS.get(action)
        if sets is None:
            return None
        return cls(action, sets[0], sets[1], now_monotonic + timeout_s)

    def after(self, earlier: Commanded | None, *, now_monotonic: float) -> Commanded:
        """This command, sent while ``earlier`` is not shown yet (nor timed out).

        The agent takes the two in order, so no state shows this one before it shows
        what ``earlier`` set and this one leaves alone: a resume sent before the agent
        took the release is shown only by a state neither e-stopped nor paused (a state
        still e-stopped reports ``paused`` false, which alone would pass for the resume).
        """
        if earlier is None or now_monotonic >= earlier.until_monotonic:
            return self
        return Commanded(
            self.action,
            earlier.estopped if self.estopped is None else self.estopped,
            earlier.paused if self.paused is None else self.paused,
            self.until_monotonic,
        )

    def shown_by(self, flags: Flags) -> bool:
        """True once a reported state has the flag the command sets."""
        estopped, paused, _ = flags
        return (self.estopped is None or estopped == self.estopped) and (
            self.paused is None or paused == self.paused
        )

    def applied_to(self, flags: Flags) -> Flags:
        """``flags`` with the commanded values in place of the reported ones."""
        estopped, paused, fatal = flags
        return (
            estopped if self.estopped is None else self.estopped,
            paused if self.paused is None else self.paused,
            fatal,
        )


@dataclass(frozen=True, slots=True)
class FlagReading:
    """How one state's flags are to be read (``stale``: no stop-flag change from it)."""

    previous: Flags | None
    flags: Flags
    pending: Commanded | None
    stale: bool


def read_flags(
    previous: Flags | None, reported: Flags, pending: Commanded | None, *, now_monotonic: float
) -> FlagReading:
    """Read ``reported`` against the last flags and a command still waiting to be shown."""
    if pending is None or pending.shown_by(reported):
        return FlagReading(previous, reported, None, stale=False)
    before = None if previous is None else pending.applied_to(previous)
    if now_monotonic < pending.until_monotonic:
        return FlagReading(before, pending.applied_to(reported), pending, stale=True)
    return FlagReading(before, reported, None, stale=False)
