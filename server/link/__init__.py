"""The agent link: one authenticated WebSocket per robot (docs/agent-link.md).

The app builds the hub and mounts the router::

    from server.link import LinkHub, LinkSettings, router
    app.state.link_hub = LinkHub(listener, db.read, settings=LinkSettings.from_settings(s))
    app.include_router(router)  # WebSocket /api/v1/agents/{robot_id}/link

Services then call ``hub.send_order(robot_id, order)`` with orders from
``routing.orders`` and ``hub.send_instant_action(robot_id, action)``.
"""

from __future__ import annotations

from server.link.errors import AgentNotConnected, FrameRefused, LinkRefused
from server.link.hub import LinkHub, LinkSettings
from server.link.listener import AgentListener
from server.link.routes import router
from server.link.seq_store import EventSeqStore, MemoryEventSeqStore

__all__ = [
    "AgentListener",
    "AgentNotConnected",
    "EventSeqStore",
    "FrameRefused",
    "LinkHub",
    "LinkRefused",
    "LinkSettings",
    "MemoryEventSeqStore",
    "router",
]
