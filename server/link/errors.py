"""Agent-link errors and the WebSocket close codes the link uses.

::

    LinkRefused           the link is closed with ``code`` and ``reason`` (auth, protocol)
    FrameRefused          a valid frame the dispatcher will not take (a pose off its floor,
                          an event out of its order's progress): an error frame, link kept
    AgentNotConnected     a message for a robot whose agent has no open link

Close codes (4000-4999 are the application's own range in RFC 6455):

====  =====================================================================
1000  normal closure (the agent said "offline", or the dispatcher let it go)
1001  the dispatcher is shutting down; reconnect with backoff
1011  the dispatcher failed to apply an event; reconnect and replay it
4400  protocol error before the link was up (no valid hello, wrong robot)
4401  no valid bearer token
4403  valid token, but not an agent token for this robot
4408  heartbeat timeout: nothing received for ``heartbeat_timeout_s``
4409  replaced by a newer link of the same robot
4410  closed by the dispatcher on purpose (its token was revoked)
====  =====================================================================
"""

from __future__ import annotations

from protocol.agent_link import (
    CLOSE_BY_DISPATCHER,
    CLOSE_FORBIDDEN,
    CLOSE_GOING_AWAY,
    CLOSE_HEARTBEAT_TIMEOUT,
    CLOSE_INTERNAL_ERROR,
    CLOSE_NORMAL,
    CLOSE_PROTOCOL_ERROR,
    CLOSE_REPLACED,
    CLOSE_UNAUTHENTICATED,
    FATAL_CLOSE_CODES,
)
from protocol.errors import TowFleetError

__all__ = [
    "CLOSE_BY_DISPATCHER",
    "CLOSE_FORBIDDEN",
    "CLOSE_GOING_AWAY",
    "CLOSE_HEARTBEAT_TIMEOUT",
    "CLOSE_INTERNAL_ERROR",
    "CLOSE_NORMAL",
    "CLOSE_PROTOCOL_ERROR",
    "CLOSE_REPLACED",
    "CLOSE_UNAUTHENTICATED",
    "FATAL_CLOSE_CODES",
    "AgentNotConnected",
    "FrameRefused",
    "LinkRefused",
]


class LinkRefused(Exception):
    """Close the link with ``code``; ``reason`` is sent in the close frame."""

    def __init__(self, code: int, reason: str) -> None:
        super().__init__(f"{code}: {reason}")
        self.code = code
        self.reason = reason


class FrameRefused(TowFleetError, ValueError):
    """A frame that validated but that the dispatcher refuses; ``field`` is the dotted path.

    The listener raises it; the hub answers with an ``error`` frame (``invalid_message``)
    naming the field, drops the frame, does not acknowledge an event, and keeps the link.
    """

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason


class AgentNotConnected(Exception):
    """The robot's agent has no open link, so an order or instant action cannot be sent."""

    def __init__(self, robot_id: str) -> None:
        super().__init__(f"robot {robot_id!r} has no open agent link")
        self.robot_id = robot_id
        self.reason = str(self)
