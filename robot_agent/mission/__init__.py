"""The mission layer of the robot agent: orders executed node by node and edge by edge.

- ``executor``: the state machine that drives an agent-link ``Order``;
- ``docking`` / ``undocking``: the docking sequence onto a waiting wheelchair;
- ``localization``: ArUco floor fiducials re-anchoring the drifting pose;
- ``instant_actions``: pause, resume, e-stop latch, cancel policy;
- ``watchdog``: wheels stopped when the control loop stalls.
"""
