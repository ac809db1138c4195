"""Liveness and readiness (no token: for load balancers), Prometheus metrics (a token).

``/metrics`` names robots, rides by status and request rates: it wants an admin
token or ``TOWFLEET_METRICS_TOKEN``, the one a Prometheus scrape job is given
(``authorization: {credentials: ...}``), which is checked without a database lookup.
"""

from __future__ import annotations

import logging

from fastapi import APIRouter, Response, status
from prometheus_client import CONTENT_TYPE_LATEST

from server.api.deps import DispatcherDep, MetricsReaderDep
from server.api.errors import responses

router = APIRouter(tags=["health"])
log = logging.getLogger("towfleet.api")


@router.get("/healthz")
async def read_health() -> dict[str, str]:
    """The process answers."""
    return {"status": "ok"}


@router.get("/readyz", responses={503: {"description": "database unreachable"}})
async def read_readiness(dispatcher: DispatcherDep, response: Response) -> dict[str, str]:
    """Ready to serve: the database answers and the map is loaded."""
    try:
        await dispatcher.db.ping()
    except Exception as exc:  # any driver error means "not ready", never a 500
        log.warning("readiness: database unreachable: %s", type(exc).__name__)
        response.status_code = status.HTTP_503_SERVICE_UNAVAILABLE
        return {"status": "unavailable", "database": "unreachable"}
    ready = {
        "status": "ready",
        "database": dispatcher.db.dialect,
        "map": dispatcher.floor.hospital.name,
        # which replica runs the fleet loops (docs/deployment.md); SQLite: always this one
        "fleet_loops": "leader" if dispatcher.leads else "follower",
    }
    if dispatcher.replica is not None and dispatcher.replica.id is not None:
        ready["replica"] = str(dispatcher.replica.id)
    return ready


@router.get(
    "/metrics",
    response_class=Response,
    dependencies=[MetricsReaderDep],
    responses=responses(401, 403, 429),
)
async def read_metrics(dispatcher: DispatcherDep) -> Response:
    """Prometheus text format."""
    return Response(await dispatcher.refresh_metrics(), media_type=CONTENT_TYPE_LATEST)
