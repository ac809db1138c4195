"""What the link hub tells the rest of the dispatcher (the ride and robot services).

The hub calls these in the order frames arrive on one robot's link, one at a
time: ``on_connect`` (after a valid hello, before any replayed event), then any
mix of ``on_state`` / ``on_event`` / ``on_telemetry``, then ``on_disconnect``
once the link is gone (closed, silent past the heartbeat timeout, or broken).
Events reach ``on_event`` at most once per (robot, agent session, seq) while the
hub's sequence store remembers them; an event is acknowledged to the agent only
after ``on_event`` returns, so raising there makes the agent deliver it again.
Raising ``server.link.errors.FrameRefused`` from ``on_state``, ``on_event`` or
``on_telemetry`` refuses that one frame: the agent gets an error frame naming the
field, an event is not acknowledged, and the link stays up.
"""

from __future__ import annotations

from typing import Protocol

from protocol.agent_link import Event, Hello, State, Telemetry


class AgentListener(Protocol):
    async def on_connect(self, robot_id: str, hello: Hello) -> None:
        """A robot's agent is online; ``hello.progress`` is its own view of its order."""

    async def on_disconnect(self, robot_id: str) -> None:
        """The robot's link is gone: show it offline, mark its ride stalled."""

    async def on_state(self, robot_id: str, state: State) -> None:
        """About 5 Hz; errors raised here are logged and the link stays up (``FrameRefused``:
        the agent is told)."""

    async def on_event(self, robot_id: str, event: Event) -> None:
        """A new event (never a duplicate); raise to refuse it (the link is closed; with
        ``FrameRefused`` the agent gets an error frame and the link stays up)."""

    async def on_telemetry(self, robot_id: str, telemetry: Telemetry) -> None:
        """Optional dashboard extras; errors are logged and the link stays up."""
