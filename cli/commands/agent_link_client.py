"""``towfleet agent-link-client``: a scripted fake robot on the real agent link.

It lets a person exercise a dispatcher before (or without) the real agent: the
robot (``harness.scripted_robot``, the same one the dispatcher's tests drive)
accepts orders and walks each edge's lane points at a set speed, reports state
at 5 Hz and the events a real agent would send, and obeys instant actions.
Scripts (``--script``):

- ``rides``: everything succeeds;
- ``dock-fail``: docking fails (``dock_failed``, the order fails);
- ``lane-lost``: halfway along the first towing edge the lane is lost.

This module is the command line alone: flags, the start pose, the process.
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import os
import sys
from typing import get_args

from cli.errors import CliError
from harness.scripted_robot import ScriptedRobot, ScriptName, named_script
from protocol.agent_link import Pose
from robot_agent.link_client import AgentLinkClient, LinkClosedError


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--url", required=True, help="dispatcher, e.g. ws://127.0.0.1:8000")
    parser.add_argument("--robot", required=True, help="robot id (the agent token's robot)")
    parser.add_argument(
        "--token",
        default=os.environ.get("TOWFLEET_AGENT_TOKEN"),
        help="agent token (default: $TOWFLEET_AGENT_TOKEN)",
    )
    parser.add_argument(
        "--script", choices=get_args(ScriptName), default="rides", help="behaviour (default: rides)"
    )
    parser.add_argument(
        "--pose", nargs=3, type=float, metavar=("X_M", "Y_M", "YAW_RAD"), help="start pose in G"
    )
    parser.add_argument(
        "--map", help="hospital map; with --station, start docked-pose at that station"
    )
    parser.add_argument("--station", help="start station (default: the map's first charger)")
    parser.add_argument("--battery-soc", type=float, default=0.9, help="start state of charge 0..1")
    parser.add_argument(
        "--time-scale", type=float, default=1.0, help="simulated seconds per second"
    )
    parser.add_argument("--duration-s", type=float, help="exit after this many seconds")
    parser.set_defaults(run=run)


def _start_pose(args: argparse.Namespace) -> Pose:
    if args.pose:
        return Pose(x_m=args.pose[0], y_m=args.pose[1], yaw_rad=args.pose[2])
    if not args.map:
        raise CliError("give a start: --pose X Y YAW, or --map FILE [--station NAME]")
    from protocol.hospital_map import load_map

    hospital = load_map(args.map)
    names = [s.name for s in hospital.stations]
    chargers = [s.name for s in hospital.stations if s.kind == "charger"]
    name = args.station or next(iter(chargers + names), None)
    if name not in names:
        raise CliError(f"--station: unknown station {name!r} (known: {', '.join(names) or 'none'})")
    p = hospital.station(name).pose
    return Pose(x_m=p.x, y_m=p.y, yaw_rad=p.yaw_rad)


def run(args: argparse.Namespace) -> int:
    if not args.token:
        raise CliError("--token: an agent token is required (or set TOWFLEET_AGENT_TOKEN)")
    if not 0.0 <= args.battery_soc <= 1.0 or args.time_scale <= 0:
        raise CliError("--battery-soc must be in 0..1 and --time-scale positive")
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(asctime)s %(message)s")
    script = named_script(args.script, time_scale=args.time_scale)
    robot = ScriptedRobot(
        args.robot, _start_pose(args), battery_soc=args.battery_soc, script=script
    )
    try:
        client = AgentLinkClient(
            args.url, args.robot, args.token, robot, agent_version="towfleet-fake/0.1"
        )
    except ValueError as exc:
        raise CliError(f"--url: {exc}") from None
    robot.client = client
    try:
        asyncio.run(_serve(robot, client, args.duration_s))
    except LinkClosedError as exc:
        raise CliError(
            f"the dispatcher refused robot {args.robot!r} ({exc.code}): {exc.reason}"
        ) from None
    return 0


async def _serve(robot: ScriptedRobot, client: AgentLinkClient, duration_s: float | None) -> None:
    """The link until the dispatcher refuses it, ``duration_s`` is up or Ctrl-C."""
    task = asyncio.create_task(client.run())
    extras = asyncio.create_task(robot.stream_telemetry())
    try:
        await asyncio.wait_for(asyncio.shield(task), duration_s)
    except TimeoutError:
        pass
    finally:
        extras.cancel()
        await client.close()
        await task
