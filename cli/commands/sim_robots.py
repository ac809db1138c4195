"""What ``towfleet agent`` and ``towfleet floor`` share: the simulated floor's options,
the floor itself, and a robot agent on it.

Both run the real agent (vision, control, fiducials, mission executor) on the real
agent link or VDA 5050; only the robot under it is simulated, on a
``harness.fleet.sim_floor.SimFloor`` paced at ``--speed`` times real time.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from cli.commands.vda_options import add_vda_options
from cli.errors import CliError
from cli.options import add_map, add_population, add_seed
from protocol.hospital_map import HospitalMap
from robot_agent.agent import RobotAgent
from robot_agent.link_client import LinkClientSettings
from robot_agent.settings import AgentSettings
from robot_agent.transport import TransportFactory
from sim.hardware import SimHardware

if TYPE_CHECKING:
    from harness.fleet.sim_floor import SimFloor


def add_link_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--dispatcher",
        metavar="URL",
        help="dispatcher address, e.g. http://127.0.0.1:8000 (--transport ws); several "
        "replicas comma-separated, tried in turn when one cannot be reached",
    )
    add_vda_options(parser)


def add_floor_options(parser: argparse.ArgumentParser) -> None:
    """The simulated floor: map, pace, world seed, camera, lighting, people and objects."""
    add_map(parser)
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
    add_population(parser)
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


def make_floor(args: argparse.Namespace, hospital: HospitalMap, name: str) -> SimFloor:
    """The ``SimFloor`` the options describe, publishing itself if asked; CliError names the
    option that cannot work."""
    from harness.fleet.sim_floor import SimFloor  # the robots under the agents are simulated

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
        print(f"towfleet {name}: floor at {url}", file=sys.stderr)
    return floor


def make_agent(
    args: argparse.Namespace,
    floor: SimFloor,
    robot_id: str,
    hw: SimHardware,
    *,
    token: str,
    transport: TransportFactory | None,
) -> RobotAgent:
    """The robot agent of ``robot_id`` (already on ``floor``), wired to the floor."""
    agent = RobotAgent(
        robot_id,
        hw,
        floor.world.hospital,
        floor.world.spec,
        dispatcher_url=[u.strip() for u in (args.dispatcher or "ws://unused").split(",")],
        token=token,
        agent=AgentSettings(control_rate_hz=50.0, camera_rate_hz=2.0 * args.camera_hz),
        link=LinkClientSettings(state_rate_hz=args.state_hz, backoff_max_s=2.0),
        transport=transport,
    )
    floor.attach(agent)
    return agent
