"""``towfleet map generate|check``: generated hospital floors, and whether robots can drive one.

    towfleet map generate --seed 7 [--size 40x28] --out floor.yaml
    towfleet map check floor.yaml [--json] [--min-arc-radius 1.25]

``generate`` writes a floor (``maps.generate``, its stations faced and turn-arounds
marked by the towing search, ``routing.orientation``) that ``load_map`` accepts and the
map check passes with no errors; the same seed and size always give the same file.
``check`` runs the drivability rules (``routing.map_check``, docs/map-check.md) and
exits 2 on errors, 0 on warnings only. With ``--json`` it prints one object::

    {"errors": [{"rule": "towing-yaw", "where": {"station": "lab-1", "lanes": ["blue-lab"],
                 "point": [28.0, 6.0]}, "message": "destination 'lab-1' faces ..."}],
     "warnings": [...]}
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from cli.errors import CliError
from cli.options import add_json, add_seed
from maps.generate import DEFAULT_SIZE_M, GenerationFailed, check_size, generate_map, survey
from maps.tools.mapgen import to_yaml
from protocol.hospital_map import HospitalMap, load_map, parse_map
from protocol.robot import TOW_ARC_RADIUS_GOAL_M, TOW_PROVEN_ARC_RADIUS_M
from routing.map_check import CheckLimits, MapCheck, check_map
from routing.orientation import orient_for_towing

MAX_ATTEMPTS = 8  # floors drawn for one seed before giving up on it


def configure(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="map_command", metavar="ACTION", required=True)
    gen = sub.add_parser(
        "generate",
        help="write a procedurally generated hospital floor",
        description="Write a generated hospital floor that passes the map check.",
    )
    add_seed(gen, what="floor seed: the same seed and size give the same floor")
    gen.add_argument(
        "--size",
        type=parse_size,
        default=DEFAULT_SIZE_M,
        metavar="WxH",
        help=f"floor extent in metres (default {DEFAULT_SIZE_M[0]:g}x{DEFAULT_SIZE_M[1]:g})",
    )
    gen.add_argument("--out", type=Path, required=True, metavar="FILE", help=".yaml or .json")
    gen.set_defaults(run=run_generate)
    chk = sub.add_parser(
        "check",
        help="check that robots can drive a map (exit 2 on errors)",
        description="The drivability rules beyond load_map: errors exit 2, warnings 0.",
    )
    chk.add_argument("file", type=Path, metavar="FILE", help="map file (.yaml or .json)")
    add_json(chk, what='the problems ({"errors": [...], "warnings": [...]})')
    chk.add_argument(
        "--min-arc-radius",
        type=float,
        default=TOW_PROVEN_ARC_RADIUS_M,
        metavar="M",
        help="the agent's proven minimum arc radius: tighter arcs warn (default "
        f"{TOW_PROVEN_ARC_RADIUS_M} m); below {TOW_ARC_RADIUS_GOAL_M} m they are errors",
    )
    chk.set_defaults(run=run_check)


def parse_size(text: str) -> tuple[float, float]:
    try:
        w, h = (float(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected WxH in metres, e.g. 40x28, got {text!r}"
        ) from None
    return (w, h)


def run_check(args: argparse.Namespace) -> int:
    if not args.min_arc_radius > 0:
        raise CliError(f"--min-arc-radius: must be positive, got {args.min_arc_radius}")
    hospital = load_map(args.file)
    report = check_map(hospital, limits=CheckLimits(proven_arc_radius_m=args.min_arc_radius))
    if args.json:
        print(json.dumps(report.to_json(), indent=2))
    else:
        print("\n".join([f"{args.file}: {report.summary()}", *report.lines()]))
    return 2 if report.errors else 0


def run_generate(args: argparse.Namespace) -> int:
    try:
        size = check_size(args.size)
    except GenerationFailed as exc:
        raise CliError(f"--size: {exc}") from None
    if args.out.suffix not in (".yaml", ".yml", ".json"):
        raise CliError(f"--out: {args.out} must end in .yaml, .yml or .json")
    data, hospital, report = generate_checked(args.seed, size)
    text = json.dumps(data, indent=1) + "\n" if args.out.suffix == ".json" else to_yaml(data)
    try:
        args.out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise CliError(f"--out: cannot write {args.out}: {exc.strerror}") from None
    print(f"wrote {args.out}: {describe(hospital)}; map check: {report.summary()}", file=sys.stderr)
    return 0


def generate_checked(
    seed: int, size_m: tuple[float, float]
) -> tuple[dict[str, Any], HospitalMap, MapCheck]:
    """The first floor of ``seed`` the map check finds no error in, every station reachable.

    The towing search faces the stations and marks the turn-arounds, so the first
    floor (``attempt`` 0) should pass; this keeps a seed from ever writing one that does
    not. A seed's floors are drawn in a fixed order, so the result is the same every
    time."""
    for attempt in range(MAX_ATTEMPTS):
        data = generate_map(seed, size_m=size_m, attempt=attempt, orient=orient_for_towing)
        hospital = parse_map(data, f"<generated {seed}>")
        report = check_map(hospital)
        if not report.errors and not any(p.rule == "unreachable-station" for p in report.problems):
            return data, hospital, report
    raise GenerationFailed(f"seed {seed}: no floor of {MAX_ATTEMPTS} passed the map check")


def describe(hospital: HospitalMap) -> str:
    """``40 x 28 m, 5 tapes (a bundle of 3), 14 stations, 1 turn-around, 20 tags, dark
    floor`` (turn-arounds only where the floor marks some)."""
    s = survey(hospital)
    w, h = hospital.floor.size_m
    count = len(hospital.turnarounds)
    turns = f"{count} turn-around{'s' * (count != 1)}, " if count else ""
    return (
        f"{w:g} x {h:g} m, {len(hospital.lanes)} tapes (a bundle of {s.max_bundle}), "
        f"{len(hospital.stations)} stations, {turns}{len(hospital.fiducials)} tags, "
        f"{s.floor_style} floor"
    )
