"""Robots: list, read, register (admin) and operator commands.

Staff may pause and e-stop a robot (stopping is always allowed to the people
around it); resuming, releasing an e-stop, charging and service changes are admin.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Path, Response, status

from server.api.deps import AdminDep, DispatcherDep, StaffDep, ViewerDep
from server.api.errors import AUTH, WITH_BODY, responses
from server.schemas import RobotCreate, RobotPublic
from server.services.robots import Command

router = APIRouter(prefix="/robots", tags=["robots"])
_COMMAND_ERRORS = responses(*AUTH, 404, 409, 422)
_RENAMED: dict[int | str, dict[str, Any]] = {
    200: {"model": RobotPublic, "description": "an existing robot renamed"}
}
RobotId = Annotated[str, Path(max_length=64, description="robot id")]


@router.get("", response_model=list[RobotPublic], responses=responses(*AUTH))
async def list_robots(_principal: ViewerDep, dispatcher: DispatcherDep) -> list[RobotPublic]:
    return await dispatcher.robots.list()


@router.post(
    "",
    response_model=RobotPublic,
    status_code=201,
    responses={**_RENAMED, **responses(*WITH_BODY)},
)
async def create_robot(
    body: RobotCreate, principal: AdminDep, dispatcher: DispatcherDep, response: Response
) -> RobotPublic:
    """Register a robot id (it stays offline until its agent connects); 200 renames one."""
    robot, created = await dispatcher.robots.register(body, actor=principal.actor)
    if not created:
        response.status_code = status.HTTP_200_OK
    return robot


@router.get("/{robot_id}", response_model=RobotPublic, responses=responses(*AUTH, 404, 422))
async def read_robot(
    robot_id: RobotId, _principal: ViewerDep, dispatcher: DispatcherDep
) -> RobotPublic:
    robot = await dispatcher.robots.read(robot_id)
    if robot is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"robot {robot_id} not found")
    return robot


async def _command(
    dispatcher: DispatcherDep, robot_id: str, command: Command, actor: str
) -> RobotPublic:
    return await dispatcher.command_robot(robot_id, command, actor=actor)


@router.post("/{robot_id}/pause", response_model=RobotPublic, responses=_COMMAND_ERRORS)
async def pause_robot(
    robot_id: RobotId, principal: StaffDep, dispatcher: DispatcherDep
) -> RobotPublic:
    """Stop driving and hold (the ride, if any, is kept)."""
    return await _command(dispatcher, robot_id, "pause", principal.actor)


@router.post("/{robot_id}/resume", response_model=RobotPublic, responses=_COMMAND_ERRORS)
async def resume_robot(
    robot_id: RobotId, principal: AdminDep, dispatcher: DispatcherDep
) -> RobotPublic:
    return await _command(dispatcher, robot_id, "resume", principal.actor)


@router.post("/{robot_id}/estop", response_model=RobotPublic, responses=_COMMAND_ERRORS)
async def estop_robot(
    robot_id: RobotId, principal: StaffDep, dispatcher: DispatcherDep
) -> RobotPublic:
    """Emergency stop: motors off until an admin releases it."""
    return await _command(dispatcher, robot_id, "estop", principal.actor)


@router.post("/{robot_id}/release", response_model=RobotPublic, responses=_COMMAND_ERRORS)
async def release_robot(
    robot_id: RobotId, principal: AdminDep, dispatcher: DispatcherDep
) -> RobotPublic:
    """Release an e-stop; the robot stays paused until resumed."""
    return await _command(dispatcher, robot_id, "release", principal.actor)


@router.post("/{robot_id}/charge", response_model=RobotPublic, responses=_COMMAND_ERRORS)
async def charge_robot(
    robot_id: RobotId, principal: AdminDep, dispatcher: DispatcherDep
) -> RobotPublic:
    """Send an idle robot to its nearest free charger."""
    return await _command(dispatcher, robot_id, "charge", principal.actor)


@router.post("/{robot_id}/out-of-service", response_model=RobotPublic, responses=_COMMAND_ERRORS)
async def take_robot_out_of_service(
    robot_id: RobotId, principal: AdminDep, dispatcher: DispatcherDep
) -> RobotPublic:
    return await _command(dispatcher, robot_id, "out-of-service", principal.actor)


@router.post("/{robot_id}/in-service", response_model=RobotPublic, responses=_COMMAND_ERRORS)
async def put_robot_in_service(
    robot_id: RobotId, principal: AdminDep, dispatcher: DispatcherDep
) -> RobotPublic:
    """Back in service after out_of_service or a fault."""
    return await _command(dispatcher, robot_id, "in-service", principal.actor)
