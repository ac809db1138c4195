"""The mission layer of the robot agent: orders executed node by node and edge by edge.

- ``executor``: the state machine that drives an agent-link ``Order``; it alone
  changes the mission's state, the chair on board and the events;
- ``context`` / ``outcomes``: what every step reads (built once) and how a step
  ended (returned to the executor, never applied by the step itself);
- ``activities``: the current step and the node's actions still to do;
- ``edge_run`` / ``run_plan``: driving a run of edges, and where that run goes;
- ``docking`` / ``undocking`` / ``detour``: the docking sequence onto a waiting
  wheelchair, leaving it, and going round it when the robot comes from behind;
- ``localization``: ArUco floor fiducials re-anchoring the drifting pose;
- ``instant_actions``: pause, resume, e-stop latch, cancel policy;
- ``watchdog``: wheels stopped when the control loop stalls.
"""
