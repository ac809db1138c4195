"""``towfleet snapshot``: the camera frame a robot would see at a station or pose.

    towfleet snapshot --map maps/demo_hospital.yaml --station "Ward A bed 1" --out a.png
    towfleet snapshot --map FILE --pose 12.5,3.0,1.57 --lighting harsh --out b.png
    towfleet snapshot --map FILE --all-stations --out DIR/

The pose is the robot centre in the map frame G (metres, radians); at a
station it is the station's docking pose, so the camera looks along its lane.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from cli.errors import CliError
from cli.options import add_map, add_seed
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap, load_map
from protocol.robot import CameraSpec
from sim.camera import CameraRenderer
from sim.lighting import LIGHTING_PRESETS

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


def configure(parser: argparse.ArgumentParser) -> None:
    add_map(parser, default=None)
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--station", metavar="NAME", help="render at this station's docking pose")
    where.add_argument("--pose", metavar="X,Y,YAW", help="robot pose in metres and radians")
    where.add_argument(
        "--all-stations", action="store_true", help="one image per station into the --out folder"
    )
    parser.add_argument("--lighting", default="nominal", choices=LIGHTING_PRESETS)
    add_seed(parser, what="disturbance seed")
    parser.add_argument(
        "--time",
        type=float,
        default=0.0,
        dest="t_s",
        metavar="S",
        help="time on the exposure/white-balance drift clock, seconds",
    )
    parser.add_argument(
        "--twist",
        default="0,0,0",
        metavar="VX,VY,WZ",
        help="robot velocity in its own frame (m/s, m/s, rad/s) for motion blur",
    )
    parser.add_argument(
        "--out",
        required=True,
        type=Path,
        metavar="PNG|DIR",
        help="image file, or a folder with --all-stations",
    )
    parser.set_defaults(run=run_snapshot)


def parse_triple(text: str, flag: str, form: str, example: str) -> tuple[float, float, float]:
    """'a,b,c' -> three floats, or a CliError that names the flag and the form."""
    parts = text.split(",")
    try:
        if len(parts) != 3:
            raise ValueError
        a, b, c = (float(p) for p in parts)
    except ValueError:
        raise CliError(f"{flag}: expected {form}, e.g. {example}; got {text!r}") from None
    return (a, b, c)


def slug(name: str) -> str:
    """A file-name-safe lowercase version of a station name."""
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-") or "station"


def _station_pose(hospital: HospitalMap, name: str, map_path: Path) -> Pose2D:
    try:
        return hospital.station(name).pose.pose()
    except KeyError:
        known = ", ".join(repr(s.name) for s in hospital.stations) or "(none)"
        raise CliError(f"unknown station {name!r} in {map_path}; known stations: {known}") from None


def _write(path: Path, image: NDArray[np.uint8]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), image):
        raise CliError(f"--out: could not write {path}")


def run_snapshot(args: argparse.Namespace) -> int:
    hospital = load_map(args.map)
    twist = parse_triple(args.twist, "--twist", "VX,VY,WZ in m/s, m/s, rad/s", "0.8,0,0.2")
    if not args.all_stations and args.out.suffix.lower() not in IMAGE_SUFFIXES:
        raise CliError(f"--out: expected an image file ending in .png or .jpg, got {args.out}")
    renderer = CameraRenderer(hospital, CameraSpec(), lighting=args.lighting, seed=args.seed)
    if args.all_stations:
        return _snapshot_all(hospital, renderer, args, twist)
    if args.station is not None:
        pose = _station_pose(hospital, args.station, args.map)
        label = f"station {args.station!r}"
    else:
        x, y, yaw = parse_triple(
            args.pose, "--pose", "X,Y,YAW in metres and radians", "12.5,3,1.57"
        )
        pose = Pose2D(x, y, yaw)
        label = f"pose ({x:g}, {y:g}, {yaw:g})"
    _write(args.out, renderer.render(pose, t_s=args.t_s, twist_r=twist))
    print(f"wrote {args.out} ({label}, lighting {args.lighting}, seed {args.seed})")
    return 0


def _snapshot_all(
    hospital: HospitalMap,
    renderer: CameraRenderer,
    args: argparse.Namespace,
    twist: tuple[float, float, float],
) -> int:
    if args.out.suffix.lower() in IMAGE_SUFFIXES:
        raise CliError(f"--out: with --all-stations give a folder, not an image file ({args.out})")
    if not hospital.stations:
        raise CliError(f"{args.map} has no stations to render")
    for i, station in enumerate(hospital.stations, start=1):
        print(f"rendering {i}/{len(hospital.stations)}: {station.name}", file=sys.stderr)
        path = args.out / f"{slug(station.name)}_{args.lighting}.png"
        _write(path, renderer.render(station.pose.pose(), t_s=args.t_s, twist_r=twist))
        print(f"{path}\t{station.name}")
    print(f"wrote {len(hospital.stations)} snapshots to {args.out}/", file=sys.stderr)
    return 0
