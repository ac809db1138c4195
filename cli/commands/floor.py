"""``towfleet floor``: several robot agents on one simulated floor.

``towfleet agent`` gives its robot a floor of its own; here every robot, every
chair, every person and parked bed are on one ``World``. The robots see one
another in their cameras and depth streams and stop for one another, and a
contact between two footprints is a collision: counted, and listed when the floor
stops. The demo runs its robots this way. Each robot has its own agent and its own
link: ``--robot ID[@STATION]`` on TowFleet's WebSocket link (its token from
``$TOWFLEET_AGENT_TOKENS``, a JSON object of robot id to token), ``--mqtt-robot
ID[@STATION]`` on VDA 5050 over ``--broker``. A robot without a station, or beyond
the depot and chargers, wakes up on a free spot along a lane
(``harness.fleet.start_spots``).

One process steps the world and ticks every agent each control period
(``--threads`` threads overlap their OpenCV work), paced at ``--speed`` times real
time; a floor that cannot keep up runs slower and says so every
``REPORT_EVERY_S``. When it stops (SIGINT, SIGTERM) it prints one JSON line: the
robots, simulated seconds, real-time factor, collisions and near misses.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import os
import re
import signal
import sys
import time
from dataclasses import asdict
from typing import TYPE_CHECKING

from cli.commands.sim_robots import add_floor_options, add_link_options, make_agent, make_floor
from cli.commands.vda_options import vda_link, vda_transport
from cli.errors import CliError
from cli.heap import settle_heap
from harness.fleet.shard import AgentStepper
from harness.fleet.start_spots import NoRoomError, start_poses
from protocol.agent_link import ROBOT_ID_PATTERN
from protocol.hospital_map import HospitalMap, load_map
from protocol.vda5050.broker import Broker
from robot_agent.agent import RobotAgent
from robot_agent.link_client import LinkClosedError
from robot_agent.vda5050_client import VdaClientSettings

if TYPE_CHECKING:
    from harness.fleet.sim_floor import SimFloor

log = logging.getLogger("towfleet.floor")
REPORT_EVERY_S = 30.0  # [s] of real time between two pace reports
TOKENS_ENV = "TOWFLEET_AGENT_TOKENS"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--robot", action="append", default=[], metavar="ID[@STATION]",
        help="a robot on TowFleet's agent link to --dispatcher (repeat for more)",
    )  # fmt: skip
    parser.add_argument(
        "--mqtt-robot", action="append", default=[], metavar="ID[@STATION]",
        help="a robot on VDA 5050 over --broker (repeat for more)",
    )  # fmt: skip
    add_link_options(parser)
    parser.add_argument(
        "--threads", type=int, default=2, metavar="N",
        help="threads ticking the agents (default 2: OpenCV's work overlaps)",
    )  # fmt: skip
    add_floor_options(parser)
    parser.set_defaults(run=run)


def parse_robots(args: argparse.Namespace, hospital: HospitalMap) -> list[tuple[str, str, str]]:
    """(robot id, station or "", transport) of every robot; CliError names the bad one."""
    robots: list[tuple[str, str, str]] = []
    names = {s.name for s in hospital.stations}
    for flag, transport, values in (("--robot", "ws", args.robot),
                                    ("--mqtt-robot", "mqtt", args.mqtt_robot)):  # fmt: skip
        for value in values:
            robot_id, _, station = value.partition("@")
            if not re.match(ROBOT_ID_PATTERN, robot_id):
                raise CliError(f"{flag} {value!r}: {robot_id!r} is not a valid robot id")
            if station and station not in names:
                raise CliError(f"{flag} {value!r}: unknown station {station!r}")
            robots.append((robot_id, station, transport))
    if not robots:
        raise CliError("--robot or --mqtt-robot: name at least one robot")
    ids = [r[0] for r in robots]
    if dup := sorted({r for r in ids if ids.count(r) > 1}):
        raise CliError(f"--robot: robot ids {', '.join(dup)} are given twice")
    starts = [r[1] for r in robots if r[1]]
    if dup := sorted({s for s in starts if starts.count(s) > 1}):
        raise CliError(f"--robot: two robots cannot wake up at one station ({', '.join(dup)})")
    return robots


def agent_tokens(robots: list[tuple[str, str, str]]) -> dict[str, str]:
    """The WebSocket robots' tokens from ``$TOWFLEET_AGENT_TOKENS``; CliError says what lacks."""
    wanted = [r for r, _, transport in robots if transport == "ws"]
    if not wanted:
        return {}
    raw = os.environ.get(TOKENS_ENV, "")
    try:
        tokens = json.loads(raw) if raw else {}
    except json.JSONDecodeError as exc:
        raise CliError(f"${TOKENS_ENV}: not JSON ({exc.msg} at {exc.pos})") from None
    if not isinstance(tokens, dict):
        raise CliError(f"${TOKENS_ENV}: must be a JSON object of robot id to agent token")
    if missing := [r for r in wanted if not isinstance(tokens.get(r), str) or not tokens[r]]:
        raise CliError(f"${TOKENS_ENV}: no agent token for {', '.join(missing)}")
    return {r: tokens[r] for r in wanted}


def run(args: argparse.Namespace) -> int:
    logging.basicConfig(level=args.log_level.upper(), format="%(asctime)s %(name)s %(message)s")
    hospital = load_map(args.map)
    robots = parse_robots(args, hospital)
    if not 1 <= args.threads <= 16:
        raise CliError(f"--threads: {args.threads} must be in 1..16")
    if any(t == "ws" for *_, t in robots) and not args.dispatcher:
        raise CliError("--dispatcher: the dispatcher's URL is required for --robot")
    if any(t == "mqtt" for *_, t in robots) and not args.broker:
        raise CliError("--broker: the MQTT broker's URL is required for --mqtt-robot")
    tokens = agent_tokens(robots)
    vda = vda_link(args) if any(t == "mqtt" for *_, t in robots) else None
    floor = make_floor(args, hospital, "floor")
    agents = _place(args, floor, robots, tokens, vda)
    settle_heap()
    try:
        summary = asyncio.run(_serve(agents, floor, args.threads))
    except (LinkClosedError, ValueError) as exc:
        raise CliError(str(exc)) from exc
    finally:
        if floor.publisher is not None:
            floor.publisher.close()
    print(json.dumps(summary), file=sys.stderr)
    return 0


def _place(
    args: argparse.Namespace,
    floor: SimFloor,
    robots: list[tuple[str, str, str]],
    tokens: dict[str, str],
    vda: tuple[Broker, VdaClientSettings] | None,
) -> list[RobotAgent]:
    hospital = floor.world.hospital
    taken = [hospital.station(s).pose.pose() for _, s, _ in robots if s]
    try:
        spots = iter(start_poses(hospital, sum(1 for _, s, _ in robots if not s), taken=taken))
    except NoRoomError as exc:
        raise CliError(f"--robot: {exc}") from None
    agents = []
    for robot_id, station, transport in robots:
        hw = (
            floor.add_robot(robot_id, station)
            if station
            else floor.place_robot(robot_id, next(spots))
        )
        link = (vda_transport(robot_id, vda, hospital, floor.world.spec)
                if transport == "mqtt" and vda is not None else None)  # fmt: skip
        agents.append(make_agent(args, floor, robot_id, hw, token=tokens.get(robot_id, ""),
                                 transport=link))  # fmt: skip
    return agents


async def _serve(agents: list[RobotAgent], floor: SimFloor, threads: int) -> dict[str, object]:
    """Tick every agent and step the floor until SIGINT or SIGTERM; the floor's figures."""
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    for agent in agents:
        agent.start_link()
    stepper = AgentStepper(agents, threads)
    dt = agents[0].executor.context.agent.control_dt_s
    wall0, sim0 = time.monotonic(), floor.world.t_s
    report_at = wall0 + REPORT_EVERY_S
    try:
        while not stop.is_set():
            stepper.step()
            await floor.advance(dt)
            for agent in agents:
                agent.check_link()
            if time.monotonic() >= report_at:
                report_at += REPORT_EVERY_S
                rtf = floor.real_time_factor()
                if floor.speed > 0 and rtf < 0.9 * floor.speed:
                    log.warning("floor of %d robots runs at %.2f x real time, not %.2f: the "
                                "machine cannot keep up", len(agents), rtf, floor.speed)  # fmt: skip
    finally:
        stepper.close()
        for agent in agents:
            await agent.close()
    contacts = floor.world.bodies.contacts.log
    wall_s = max(time.monotonic() - wall0, 1e-9)
    return {
        "robots": len(agents),
        "sim_s": round(floor.world.t_s - sim0, 2),
        "real_time_factor": round((floor.world.t_s - sim0) / wall_s, 3),
        "collisions": [asdict(c) for c in contacts.collisions],
        "near_misses": len(contacts.near_misses),
    }
