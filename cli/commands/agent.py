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
import sys

from cli.commands.vda_options import add_vda_options, vda_link, vda_transport
from cli.errors import CliError
from cli.heap import settle_heap
from cli.options import add_map, add_seed
from protocol.agent_link import ROBOT_ID_PATTERN
from protocol.hospital_map import load_map
from robot_agent.agent import RobotAgent, Stepper
from robot_agent.link_client import LinkClientSettings, LinkClosedError
from robot_agent.settings import AgentSettings


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--transport",
        choices=["ws", "mqtt"],
        default="ws",
        help="ws: TowFleet's agent link to --dispatcher; mqtt: VDA 5050 2.1 over --broker",
    )
    parser.add_argument(
        "--dispatcher",
        metavar="URL",
        help="dispatcher address, e.g. http://127.0.0.1:8000 (--transport ws); several "
        "replicas comma-separated, tried in turn when one cannot be reached",
    )
    add_vda_options(parser)
    parser.add_argument("--robot-id", required=True, metavar="ID")
    parser.add_argument(
        "--token",
        metavar="TOKEN",
        default=os.environ.get("TOWFLEET_AGENT_TOKEN"),
        help="agent bearer token (default: $TOWFLEET_AGENT_TOKEN)",
    )
    add_map(parser)
    parser.add_argument(
        "--start",
        metavar="STATION",
        default="depot",
        help="station the simulated robot starts at (default depot)",
    )
    parser.add_argument(
        "--speed",
        type=float,
        default=1.0,
        metavar="X",
        help="simulated time per real second (default 1; 0: as fast as possible)",
    )
    add_seed(parser, what="seed of the simulated world")
    parser.add_argument("--camera-hz", type=float, default=15.0, metavar="HZ")
    parser.add_argument("--lighting", default="nominal")
    parser.add_argument(
        "--careful-porters",
        action="store_true",
        help="chairs always parked within the ramp's capture (no outliers)",
    )
    parser.add_argument(
        "--people", type=int, default=0, metavar="N", help="people walking the floor (default 0)"
    )
    parser.add_argument(
        "--obstacles",
        type=int,
        default=0,
        metavar="N",
        help="beds and carts parked on its tapes for minutes (default 0)",
    )
    parser.add_argument(
        "--publish-floor",
        type=int,
        default=None,
        metavar="PORT",
        help="serve the simulated floor's people and parked objects on this loopback "
        "port for the dashboard (towfleet dashboard --floor-feed; 0: any free port)",
    )
    parser.add_argument(
        "--state-hz",
        type=float,
        default=5.0,
        metavar="HZ",
        help="state messages per second of real time (default 5)",
    )
    parser.add_argument(
        "--log-level", default="warning", choices=["debug", "info", "warning", "error"]
    )
    parser.set_defaults(run=run_agent)  # fmt: skip


def run_agent(args: argparse.Namespace) -> int:
    import re

    from harness.fleet.sim_floor import SimFloor  # the robot under the agent is simulated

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
    if args.people < 0 or args.obstacles < 0:
        raise CliError("--people, --obstacles: counts must be >= 0")
    if args.publish_floor is not None and not 0 <= args.publish_floor <= 65535:
        raise CliError(f"--publish-floor: {args.publish_floor} is not a port number")
    try:
        floor = SimFloor(hospital, seed=args.seed, lighting=args.lighting,
                         camera_hz=args.camera_hz, speed=args.speed,
                         chair_outliers=not args.careful_porters,
                         people=args.people, obstacles=args.obstacles)  # fmt: skip
    except ValueError as exc:
        raise CliError(str(exc)) from exc
    if args.publish_floor is not None:
        try:
            url = floor.publish_floor(port=args.publish_floor)
        except OSError as exc:
            raise CliError(f"--publish-floor: port {args.publish_floor}: {exc.strerror}") from exc
        print(f"towfleet agent {args.robot_id}: floor at {url}", file=sys.stderr)
    hw = floor.add_robot(args.robot_id, args.start)
    transport = vda_transport(args.robot_id, vda, hospital, floor.world.spec) if vda else None
    agent = RobotAgent(
        args.robot_id,
        hw,
        hospital,
        floor.world.spec,
        dispatcher_url=[u.strip() for u in (args.dispatcher or "ws://unused").split(",")],
        token=args.token or "",
        agent=AgentSettings(control_rate_hz=50.0, camera_rate_hz=2.0 * args.camera_hz),
        link=LinkClientSettings(state_rate_hz=args.state_hz, backoff_max_s=2.0),
        transport=transport,
    )
    floor.attach(agent)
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
