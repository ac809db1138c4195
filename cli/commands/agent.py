"""``towfleet agent``: one robot agent, its full stack, against a simulated robot.

The agent (vision, control, fiducials, mission executor) talks to the
dispatcher over the real agent link; the robot under it is simulated on a
floor of its own (``harness.fleet.sim_floor``), paced at ``--speed`` times real
time. The token comes from ``--token`` or ``TOWFLEET_AGENT_TOKEN``.
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import os
import signal

from cli.commands.sim_robots import add_floor_options, add_link_options, make_agent, make_floor
from cli.commands.vda_options import vda_link, vda_transport
from cli.errors import CliError
from cli.heap import settle_heap
from protocol.agent_link import ROBOT_ID_PATTERN
from protocol.hospital_map import load_map
from robot_agent.agent import RobotAgent, Stepper
from robot_agent.link_client import LinkClosedError


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--transport",
        choices=["ws", "mqtt"],
        default="ws",
        help="ws: TowFleet's agent link to --dispatcher; mqtt: VDA 5050 2.1 over --broker",
    )
    add_link_options(parser)
    parser.add_argument("--robot-id", required=True, metavar="ID")
    parser.add_argument(
        "--token",
        metavar="TOKEN",
        default=os.environ.get("TOWFLEET_AGENT_TOKEN"),
        help="agent bearer token (default: $TOWFLEET_AGENT_TOKEN)",
    )
    parser.add_argument(
        "--start",
        metavar="STATION",
        default="depot",
        help="station the simulated robot starts at (default depot)",
    )
    add_floor_options(parser)
    parser.set_defaults(run=run_agent)  # fmt: skip


def run_agent(args: argparse.Namespace) -> int:
    import re

    logging.basicConfig(level=args.log_level.upper(), format="%(asctime)s %(name)s %(message)s")
    if args.transport == "ws" and not args.dispatcher:
        raise CliError("--dispatcher: the dispatcher's URL is required with --transport ws")
    if args.transport == "mqtt" and not args.broker:
        raise CliError("--broker: the MQTT broker's URL is required with --transport mqtt")
    if args.transport == "ws" and not args.token:
        raise CliError("--token: an agent token is required (or set TOWFLEET_AGENT_TOKEN)")
    if not re.match(ROBOT_ID_PATTERN, args.robot_id):
        raise CliError(f"--robot-id: {args.robot_id!r} is not a valid robot id")
    vda = vda_link(args) if args.transport == "mqtt" else None
    hospital = load_map(args.map)
    if args.start not in {s.name for s in hospital.stations}:
        raise CliError(f"--start: unknown station {args.start!r}")
    floor = make_floor(args, hospital, args.robot_id)
    hw = floor.add_robot(args.robot_id, args.start)
    transport = vda_transport(args.robot_id, vda, hospital, floor.world.spec) if vda else None
    agent = make_agent(args, floor, args.robot_id, hw, token=args.token or "", transport=transport)
    settle_heap()
    try:
        asyncio.run(_serve(agent, floor))
    except LinkClosedError as exc:
        raise CliError(str(exc)) from exc
    except ValueError as exc:
        raise CliError(str(exc)) from exc
    finally:
        if floor.publisher is not None:
            floor.publisher.close()
    return 0


async def _serve(agent: RobotAgent, floor: Stepper) -> None:
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, agent.stop)
    await agent.run(floor)
