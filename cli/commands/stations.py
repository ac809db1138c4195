"""``towfleet stations --map FILE [--json] [--kind KIND]``: the stations of a hospital map.

With ``--json`` it prints one JSON list, one object per station::

    [{"name": "lobby-1", "kind": "pickup", "lane": "red-radiology", "color": "red",
      "x": 6.1, "y": 4.5, "yaw_rad": 1.570796, "area": "lobby"}, ...]

(metres and radians in the map frame). Without it, a table a person can read.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any, get_args

from cli.options import add_json, add_map
from protocol.hospital_map import HospitalMap, StationKind, load_map

COLUMNS = ("name", "kind", "lane", "color", "x", "y", "yaw_rad", "area")


def configure(parser: argparse.ArgumentParser) -> None:
    add_map(parser, default=None, what="map file (.yaml or .json)")
    add_json(parser, what="the stations (a list) instead of a table")
    parser.add_argument(
        "--kind", choices=get_args(StationKind), help="only the stations of this kind"
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    hospital = load_map(args.map)
    rows = station_rows(hospital, kind=args.kind)
    print(json.dumps(rows, indent=2) if args.json else format_table(rows))
    return 0


def station_rows(hospital: HospitalMap, *, kind: str | None = None) -> list[dict[str, Any]]:
    """One plain dict per station, in file order, with its lane's colour."""
    colors = {lane.id: lane.color for lane in hospital.lanes}
    return [
        {
            "name": st.name,
            "kind": st.kind,
            "lane": st.lane,
            "color": colors[st.lane],
            "x": st.pose.x,
            "y": st.pose.y,
            "yaw_rad": st.pose.yaw_rad,
            "area": st.area,
        }
        for st in hospital.stations
        if kind is None or st.kind == kind
    ]


def format_table(rows: list[dict[str, Any]]) -> str:
    """Aligned columns; yaw shown in degrees, which people read faster."""
    header = ["name", "kind", "lane", "color", "x [m]", "y [m]", "yaw [deg]", "area"]
    body = [
        [
            r["name"],
            r["kind"],
            r["lane"],
            r["color"],
            f"{r['x']:.2f}",
            f"{r['y']:.2f}",
            f"{math.degrees(r['yaw_rad']):.1f}",
            r["area"] or "-",
        ]
        for r in rows
    ]
    widths = [max(len(row[i]) for row in [header, *body]) for i in range(len(header))]
    numeric = {4, 5, 6}

    def line(cells: list[str]) -> str:
        return "  ".join(
            c.rjust(w) if i in numeric else c.ljust(w)
            for i, (c, w) in enumerate(zip(cells, widths, strict=True))
        ).rstrip()

    footer = f"{len(rows)} station{'s' if len(rows) != 1 else ''}"
    return "\n".join([line(header), *(line(r) for r in body), footer])
