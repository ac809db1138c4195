"""The VDA 5050 factsheet of a TowFleet robot, from its ``RobotSpec``.

OMNI kinematics (four mecanum wheels, X rollers), the body's dimensions, speed
and acceleration limits from the wheels (v = R_w * omega_max), and every action
type TowFleet understands (``protocol.vda5050.actions.SUPPORTED_ACTIONS``).
"""

from __future__ import annotations

from protocol.robot import RobotSpec
from protocol.vda5050.actions import SUPPORTED_ACTIONS
from protocol.vda5050.messages import VdaFactsheet

MIN_STATE_INTERVAL_S = 0.1  # [s] the agent's fastest state rate (10 Hz)
DEFAULT_STATE_INTERVAL_S = 1.0  # [s] state without changes, at least (the standard: <= 30 s)
VISUALIZATION_INTERVAL_S = 0.1  # [s] position at 10 Hz
BODY_HEIGHT_M = 0.30  # [m] platform height with the ramp folded
MAX_PATIENT_AND_CHAIR_KG = 200.0  # [kg] a manual wheelchair with its occupant


def factsheet(
    spec: RobotSpec, header: dict[str, object], *, series: str = "TowFleet tow robot"
) -> VdaFactsheet:
    m = spec.drive
    lx, ly, r = m.half_wheelbase_m, m.half_track_m, m.wheel_radius_m
    wheels = [
        {
            "type": "MECANUM",
            "isActiveDriven": True,
            "isActiveSteered": False,
            "position": {"x": x, "y": y},
            "diameter": 2 * r,
            "width": 0.05,
            "constraints": "rollers at 45 degrees, X configuration",
        }
        for x, y in ((lx, ly), (lx, -ly), (-lx, ly), (-lx, -ly))
    ]
    half_l, half_w = m.body_length_m / 2, m.body_width_m / 2
    actions = [
        {
            "actionType": name,
            "actionDescription": text,
            "actionScopes": list(scopes),
            "actionParameters": [
                {"key": k, "valueDataType": t, "isOptional": optional} for k, t, optional in params
            ],
        }
        for name, scopes, text, params in SUPPORTED_ACTIONS
    ]
    return VdaFactsheet.model_validate(
        {
            **header,
            "typeSpecification": {
                "seriesName": series,
                "seriesDescription": "hospital wheelchair-towing robot, lane following",
                "agvKinematic": "OMNI",
                "agvClass": "TUGGER",
                "maxLoadMass": MAX_PATIENT_AND_CHAIR_KG,
                "localizationTypes": ["NATURAL", "DMC"],
                "navigationTypes": ["VIRTUAL_LINE_GUIDED"],
            },
            "physicalParameters": {
                "speedMin": 0.0,
                "speedMax": round(r * m.max_wheel_speed_radps, 3),
                "accelerationMax": round(r * m.max_wheel_accel_radps2, 3),
                "decelerationMax": round(r * m.max_wheel_accel_radps2, 3),
                "heightMax": BODY_HEIGHT_M,
                "width": m.body_width_m,
                "length": m.body_length_m,
            },
            "protocolLimits": {
                "maxStringLens": {"idLen": 64, "topicSerialLen": 64},
                "maxArrayLens": {"order.nodes": 256, "order.edges": 255, "node.actions": 8},
                "timing": {
                    "minOrderInterval": 0.1,
                    "minStateInterval": MIN_STATE_INTERVAL_S,
                    "defaultStateInterval": DEFAULT_STATE_INTERVAL_S,
                    "visualizationInterval": VISUALIZATION_INTERVAL_S,
                },
            },
            "protocolFeatures": {
                "optionalParameters": [
                    {"parameter": "order.edges.trajectory", "support": "SUPPORTED"},
                    {"parameter": "order.nodes.nodePosition", "support": "REQUIRED"},
                ],
                "agvActions": actions,
            },
            "agvGeometry": {
                "wheelDefinitions": wheels,
                "envelopes2d": [
                    {
                        "set": "body",
                        "polygonPoints": [
                            {"x": half_l, "y": half_w},
                            {"x": half_l, "y": -half_w},
                            {"x": -half_l, "y": -half_w},
                            {"x": -half_l, "y": half_w},
                        ],
                    }
                ],
            },
            "loadSpecification": {"loadPositions": ["ramp"]},
        }
    )
