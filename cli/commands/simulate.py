"""``towfleet simulate``: one complete ride, headless, as fast as the CPU allows.

To the pickup, dock, tow, undock, and back to the depot, with the real agent
(vision, control, fiducials, mission executor) against the simulator. Progress on
stderr; ``--json`` prints the ride's figures as one object; exit status 0 only
for a completed ride.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import get_args

from cli.errors import CliError
from cli.options import (
    add_agent_settings,
    add_json,
    add_map,
    add_seed,
    agent_settings,
    parse_sets,
    read_map,
)
from harness.rides.outputs import ProgressBar, plot_ride, write_trajectory
from harness.rides.runner import (
    RideReport,
    RideRequest,
    RideRunner,
    pick_demo_ride,
    ride_agent_values,
)
from protocol.hospital_map import HospitalMap
from protocol.robot import WHEELCHAIR_CATALOG
from routing import RouteError
from sim.lighting import LightingPreset

PRESETS: tuple[str, ...] = get_args(LightingPreset)


def configure(parser: argparse.ArgumentParser) -> None:
    add_map(parser)
    parser.add_argument("--from", dest="pickup", metavar="STATION", help="pickup station")
    parser.add_argument("--to", dest="destination", metavar="STATION", help="destination")
    parser.add_argument(
        "--robot-start",
        metavar="STATION",
        help="where the robot starts (default: a depot or charger)",
    )
    parser.add_argument(
        "--wheelchair",
        metavar="MODEL",
        help=f"chair model ({', '.join(WHEELCHAIR_CATALOG)}; default random)",
    )
    parser.add_argument("--lighting", default="nominal", choices=PRESETS)
    add_seed(parser)
    parser.add_argument(
        "--camera-hz", type=float, default=15.0, metavar="HZ", help="camera frame rate (default 15)"
    )
    add_agent_settings(parser)
    add_json(parser)
    parser.add_argument("--plot", type=Path, metavar="PNG", help="write the driven path and error")
    parser.add_argument(
        "--trajectory",
        type=Path,
        metavar="CSV",
        help="write one row per control tick (docs/missions.md)",
    )
    parser.set_defaults(run=run_simulate)  # fmt: skip


def request_from_args(args: argparse.Namespace, hospital: HospitalMap) -> RideRequest:
    names = {s.name for s in hospital.stations}
    start, pickup, destination = pick_demo_ride(hospital, args.seed)
    if (args.pickup is None) != (args.destination is None):
        raise CliError("--from and --to go together (or leave both out for a demo ride)")
    pickup = args.pickup or pickup
    destination = args.destination or destination
    start = args.robot_start or start
    for flag, name in (("--from", pickup), ("--to", destination), ("--robot-start", start)):
        if name not in names:
            raise CliError(f"{flag}: unknown station {name!r} (known: {', '.join(sorted(names))})")
    if args.wheelchair is not None and args.wheelchair not in WHEELCHAIR_CATALOG:
        raise CliError(
            f"--wheelchair: unknown model {args.wheelchair!r} "
            f"(known: {', '.join(WHEELCHAIR_CATALOG)})"
        )
    if not 1.0 <= args.camera_hz <= 50.0:
        raise CliError(f"--camera-hz: {args.camera_hz} must be in 1..50 Hz")
    if pickup == destination:
        raise CliError(f"--to: {destination!r} is the pickup station itself")
    return RideRequest(
        pickup=pickup,
        destination=destination,
        robot_start=start,
        wheelchair=args.wheelchair,
        lighting=args.lighting,
        seed=args.seed,
        camera_hz=args.camera_hz,
    )


def run_simulate(args: argparse.Namespace) -> int:
    hospital = read_map(args)
    request = request_from_args(args, hospital)
    record = args.plot is not None or args.trajectory is not None
    sets = parse_sets(args.sets)
    agent = (
        agent_settings(paper=args.paper, sets=sets, base=ride_agent_values(request.camera_hz))
        if args.paper or sets
        else None
    )
    try:
        runner = RideRunner(hospital, request, record=record, agent=agent)
        bar = ProgressBar(f"{request.pickup} -> {request.destination}")
        report = runner.run(bar)
    except RouteError as exc:
        raise CliError(f"no route: {exc}") from exc
    bar.close(
        f"{report.outcome} in {report.sim_time_s:.0f} s simulated, {report.wall_time_s:.1f} s wall"
    )
    write_outputs(args, hospital, report)
    summary = {**report.summary(), "profile": "paper-exact" if args.paper else "default"}
    if args.json:
        print(json.dumps(summary))
    else:
        print_summary(summary)
    return 0 if report.completed else 1


def write_outputs(args: argparse.Namespace, hospital: HospitalMap, report: RideReport) -> None:
    if args.trajectory is not None:
        write_trajectory(args.trajectory, report.rows)
        print(f"trajectory: {args.trajectory} ({len(report.rows)} rows)", file=sys.stderr)
    if args.plot is not None:
        r = report.request
        title = f"{r.robot_start} -> {r.pickup} -> {r.destination}: {report.outcome}"
        plot_ride(args.plot, hospital, report.rows, title)
        print(f"plot: {args.plot}", file=sys.stderr)


def print_summary(summary: dict[str, object]) -> None:
    width = max(len(k) for k in summary)
    for key, value in summary.items():
        print(f"{key:<{width}}  {value}")
