"""The small messages: instant actions, visualization, connection (each with its header)."""

from __future__ import annotations

from protocol.agent_link import InstantAction, State
from protocol.vda5050.actions import INSTANT_TO_VDA
from protocol.vda5050.messages import (
    Action,
    BlockingType,
    ConnectionState,
    VdaConnection,
    VdaInstantActions,
    VdaVisualization,
    wrap_theta,
)

# The standard's blocking types for its own instant actions; TowFleet's own stop the robot.
_BLOCKING: dict[str, BlockingType] = {
    "cancelOrder": "NONE",
    "stateRequest": "NONE",
    "factsheetRequest": "NONE",
}


def vda_action(action: InstantAction) -> Action:
    """A TowFleet instant action as a VDA 5050 one (pause -> startPause, cancel -> cancelOrder)."""
    vda_type = INSTANT_TO_VDA[action.action_type]
    return Action(
        actionId=action.action_id,
        actionType=vda_type,
        blockingType=_BLOCKING.get(vda_type, "HARD"),
        actionDescription=action.reason,
    )


def request(action_id: str, action_type: str) -> Action:
    """stateRequest / factsheetRequest."""
    return Action(actionId=action_id, actionType=action_type, blockingType="NONE")


def instant_actions(header: dict[str, object], actions: list[Action]) -> VdaInstantActions:
    return VdaInstantActions.model_validate({**header, "actions": actions})


def visualization(state: State, header: dict[str, object], *, map_id: str) -> VdaVisualization:
    """Position and velocity only (vx along the robot's heading: the vehicle frame)."""
    return VdaVisualization.model_validate(visualization_body(state, header, map_id=map_id))


def visualization_body(
    state: State, header: dict[str, object], *, map_id: str
) -> dict[str, object]:
    """``visualization(...).wire()`` without the model: the JSON a robot sends ten times a second.

    ``state`` was validated (finite, bounded), so nothing here can break the schema;
    tests hold the two equal."""
    return {
        **header,
        "agvPosition": {
            "x": state.pose.x_m,
            "y": state.pose.y_m,
            "theta": wrap_theta(state.pose.yaw_rad),
            "mapId": map_id,
            "positionInitialized": True,
        },
        "velocity": {"vx": state.speed_mps, "vy": 0.0, "omega": 0.0},
    }


def connection(header: dict[str, object], state: ConnectionState) -> VdaConnection:
    return VdaConnection.model_validate({**header, "connectionState": state})
