"""How many times in a row a run may look for a lost lane again before it gives up.

A loss the robot recovered from and then tracked ``clear_after_m`` past, with the
tape in view, is over: a later loss on the same edge is a new event with a fresh
budget. A budget per edge would not do: on a long edge, two losses recovered near
its start would leave none for an unrelated one far along it, which would then end
the ride as lane_lost without a single retry.
"""

from __future__ import annotations

from dataclasses import dataclass

MAX_RECOVERIES = 2  # re-acquisitions from standstill in a row before lane_lost
RECOVERED_AFTER_M = 2.0  # [m] tracked this far after a re-acquisition: the loss is over


@dataclass
class RecoveryBudget:
    """Re-acquisitions left; ``spend`` on a loss, ``track`` on every driving tick."""

    limit: int = MAX_RECOVERIES
    clear_after_m: float = RECOVERED_AFTER_M
    spent: int = 0

    def spend(self) -> bool:
        """One more re-acquisition, if the budget allows it (False: give up)."""
        if self.spent >= self.limit:
            return False
        self.spent += 1
        return True

    def track(self, *, travelled_m: float, tracking: bool, lane_in_view: bool) -> None:
        """The follower's state since its (re)start: far enough, on the tape, clears it."""
        if tracking and lane_in_view and travelled_m >= self.clear_after_m:
            self.spent = 0

    def reset(self) -> None:
        """A new edge: the full budget."""
        self.spent = 0
