"""The agent-link WebSocket endpoint: ``/api/v1/agents/{robot_id}/link``.

The app provides the hub as ``app.state.link_hub`` (a ``LinkHub``), built with
its ``AgentListener`` and session factory; this module only finds the token.
"""

from __future__ import annotations

from fastapi import APIRouter, WebSocket

from server.link.auth import bearer_token
from server.link.connection import close_reason
from server.link.errors import CLOSE_INTERNAL_ERROR
from server.link.hub import LinkHub

router = APIRouter(prefix="/api/v1", tags=["agent link"])


@router.websocket("/agents/{robot_id}/link")
async def agent_link(websocket: WebSocket, robot_id: str) -> None:
    """One robot agent's link; authenticate with ``Authorization: Bearer <agent token>``.

    ``?token=`` works for clients that cannot set headers, but puts the token in
    URLs that proxies may log: prefer the header.
    """
    hub: LinkHub | None = getattr(websocket.app.state, "link_hub", None)
    if hub is None:
        await websocket.accept()
        await websocket.close(CLOSE_INTERNAL_ERROR, close_reason("agent link is not configured"))
        return
    token = bearer_token(
        websocket.headers.get("authorization"), websocket.query_params.get("token")
    )
    await hub.serve(websocket, robot_id, token)
