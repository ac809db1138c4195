"""The action types TowFleet speaks over VDA 5050, and instant actions both ways.

Standard instant actions (VDA 5050 2.1, section 6.8): ``startPause``, ``stopPause``,
``cancelOrder``, ``stateRequest``, ``factsheetRequest``. TowFleet's own, documented
in docs/vda5050.md and listed in the factsheet:

==============  ========  ====================================================
actionType      scope     meaning
==============  ========  ====================================================
dock            node      dock onto the wheelchair parked at this station
                          (parameter ``wheelchairModel``, optional)
undock          node      lower the wheelchair here and retract
startCharging   node      charge at this station (the standard's action)
wait            node      stand still ``durationS`` seconds
followLane      edge      the coloured floor lane of this edge (parameters
                          ``laneId``, ``laneDirection``, ``startS``, ``endS``,
                          ``driveMode``, ``turns``); blocking NONE
eStop           instant   emergency stop: wheels and expander hold
eStopRelease    instant   release the e-stop (the order stays paused)
retryDocking    instant   try a failed docking again once staff fixed the chair
==============  ========  ====================================================

A vehicle of another vendor reading ``pick`` / ``drop`` at a station (the
standard's load actions) is told the same as ``dock`` / ``undock``.
"""

from __future__ import annotations

from typing import Literal

from protocol.link_parts import InstantActionType, NodeActionType

ActionScope = Literal["INSTANT", "NODE", "EDGE"]
FOLLOW_LANE = "followLane"
NODE_ACTION_TO_VDA: dict[str, str] = {
    "dock": "dock",
    "undock": "undock",
    "charge": "startCharging",
    "stop": "wait",
}
NODE_ACTION_FROM_VDA: dict[str, NodeActionType] = {
    "dock": "dock",
    "pick": "dock",
    "undock": "undock",
    "drop": "undock",
    "startCharging": "charge",
    "wait": "stop",
}
INSTANT_TO_VDA: dict[str, str] = {
    "pause": "startPause",
    "resume": "stopPause",
    "cancel": "cancelOrder",
    "estop": "eStop",
    "release_estop": "eStopRelease",
    "retry_docking": "retryDocking",
}
INSTANT_FROM_VDA: dict[str, InstantActionType] = {v: k for k, v in INSTANT_TO_VDA.items()}  # type: ignore[misc]
REPORT_REQUESTS = frozenset({"stateRequest", "factsheetRequest"})


# (actionType, scopes, description, parameters as (key, valueDataType, optional))
ActionSpec = tuple[str, tuple[ActionScope, ...], str, tuple[tuple[str, str, bool], ...]]
SUPPORTED_ACTIONS: tuple[ActionSpec, ...] = (
    ("startPause", ("INSTANT",), "pause the order; the robot stops where it is", ()),
    ("stopPause", ("INSTANT",), "resume the paused order", ()),
    ("cancelOrder", ("INSTANT",), "cancel the order (held at a safe point if towing)", ()),
    ("stateRequest", ("INSTANT",), "publish a state now", ()),
    ("factsheetRequest", ("INSTANT",), "publish the factsheet now", ()),
    ("eStop", ("INSTANT",), "TowFleet: emergency stop, wheels and expander hold", ()),
    ("eStopRelease", ("INSTANT",), "TowFleet: release the emergency stop", ()),
    ("retryDocking", ("INSTANT",), "TowFleet: retry a docking staff have fixed", ()),
    (
        "dock",
        ("NODE",),
        "TowFleet: dock onto the wheelchair at this station",
        (("wheelchairModel", "STRING", True),),
    ),
    ("undock", ("NODE",), "TowFleet: lower the wheelchair and retract", ()),
    ("pick", ("NODE",), "the standard's load pick: the same as dock", ()),
    ("drop", ("NODE",), "the standard's load drop: the same as undock", ()),
    ("startCharging", ("NODE",), "charge at this station", ()),
    ("wait", ("NODE",), "TowFleet: stand still", (("durationS", "NUMBER", False),)),
    (
        FOLLOW_LANE,
        ("EDGE",),
        "TowFleet: follow this coloured floor lane",
        (
            ("laneId", "STRING", False),
            ("laneDirection", "INTEGER", False),
            ("startS", "NUMBER", False),
            ("endS", "NUMBER", False),
            ("driveMode", "STRING", False),
            ("turns", "ARRAY", True),
        ),
    ),
)
