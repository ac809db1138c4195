"""One scripted fake robot on the real agent link, for people and tests alike.

``towfleet agent-link-client`` runs it so a person can try a dispatcher without
an agent; the dispatcher's tests run the same robot behind the same link client.
It is not the agent (no vision, no control): it keeps the agent's order rules,
written once in ``robot.py``, and reports what a real agent would.

- ``script``: ``Script``, its pace (node by node, or walking the lanes) and the
  trouble it is told to have; ``named_script`` for the command's ``--script``;
- ``robot``: ``ScriptedRobot``, the ``LinkHandler`` that follows orders;
- ``lane_walk``: the pose along an edge's lane points.
"""

from __future__ import annotations

from harness.scripted_robot.robot import ScriptedRobot
from harness.scripted_robot.script import Script, ScriptName, named_script

__all__ = ["Script", "ScriptName", "ScriptedRobot", "named_script"]
