"""Ride requests: create, list, read with history, cancel (staff or admin)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, HTTPException, Path, Query, Request, Response, status

from protocol.states import RidePriority, RideStatus
from server.api.deps import DispatcherDep, StaffDep, ViewerDep, get_dispatcher_of
from server.api.errors import AUTH, WITH_BODY, InvalidParameter, responses
from server.domain.errors import InvalidRequest
from server.schemas import RideCreate, RideDetail, RidePage, RidePublic
from server.services.rides import MAX_PAGE, RideFilter, parse_ride_id

router = APIRouter(prefix="/rides", tags=["rides"])

IdempotencyKey = Annotated[
    str | None,
    Header(
        alias="Idempotency-Key",
        min_length=1,
        max_length=128,
        pattern=r"^[\x21-\x7e]+$",
        description="retrying with the same key returns the first ride instead of a new one",
    ),
]
RideId = Annotated[str, Path(max_length=32, description="opaque ride id")]


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=RidePublic,
    responses=responses(*WITH_BODY),
)
async def create_ride(
    body: RideCreate,
    principal: StaffDep,
    request: Request,
    idempotency_key: IdempotencyKey = None,
) -> Response:
    """Queue a ride from ``pickup`` to ``destination``; urgent rides are served first."""
    # The hottest endpoint: the dispatcher straight from the app (one dependency fewer)
    # and the answer encoded once by pydantic, not validated again by FastAPI.
    created = await get_dispatcher_of(request).create_ride(
        body, principal=principal, idempotency_key=idempotency_key
    )
    headers = {"Location": f"/api/v1/rides/{created.ride.id}"}
    if created.replayed:
        headers["Idempotent-Replayed"] = "true"
    return Response(
        created.ride.model_dump_json(),
        status_code=status.HTTP_201_CREATED,
        media_type="application/json",
        headers=headers,
    )


@router.get("", response_model=RidePage, responses=responses(*AUTH, 422))
async def list_rides(
    _principal: ViewerDep,
    dispatcher: DispatcherDep,
    status_: Annotated[list[RideStatus] | None, Query(alias="status")] = None,
    priority: RidePriority | None = None,
    robot_id: Annotated[str | None, Query(max_length=64)] = None,
    limit: Annotated[int, Query(ge=1, le=MAX_PAGE)] = 50,
    cursor: Annotated[str | None, Query(max_length=64)] = None,
) -> RidePage:
    """Rides, newest first; repeat ``status`` to match several."""
    where = RideFilter(statuses=status_ or (), priority=priority, robot_id=robot_id)
    try:
        return await dispatcher.rides.list(where, limit=limit, cursor=cursor)
    except InvalidRequest as exc:  # the cursor: a query parameter, not a body field
        raise InvalidParameter("query", exc) from exc


@router.get("/{ride_id}", response_model=RideDetail, responses=responses(*AUTH, 404, 422))
async def read_ride(
    ride_id: RideId, _principal: ViewerDep, dispatcher: DispatcherDep
) -> RideDetail:
    """One ride with its transitions (who, when, why), oldest first."""
    ride = await dispatcher.rides.read(parse_ride_id(ride_id))
    if ride is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"ride {ride_id} not found")
    return ride


@router.post(
    "/{ride_id}/cancel",
    response_model=RidePublic,
    responses=responses(*AUTH, 404, 409, 422),
)
async def cancel_ride(
    ride_id: RideId, principal: StaffDep, dispatcher: DispatcherDep
) -> RidePublic:
    """Cancel a ride that is not towing yet (409 with the reason otherwise)."""
    return await dispatcher.cancel_ride(parse_ride_id(ride_id), actor=principal.actor)


@router.post(
    "/{ride_id}/retry-docking",
    response_model=RidePublic,
    responses=responses(*AUTH, 404, 409, 422),
)
async def retry_docking(
    ride_id: RideId, principal: StaffDep, dispatcher: DispatcherDep
) -> RidePublic:
    """The chair its robot reported out of reach (``docking_blocked``) has been moved onto
    the floor marks: the robot measures it again and docks, or reports it again.
    409 with the reason when the ride's docking does not wait for staff."""
    return await dispatcher.retry_docking(parse_ride_id(ride_id), actor=principal.actor)
