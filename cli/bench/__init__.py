"""``towfleet bench KIND``: benchmarks that print one JSON object on stdout."""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Sequence

# kind -> (module, one-line help); each module exposes configure(parser)
BENCHES: dict[str, tuple[str, str]] = {
    "render": ("cli.bench.render", "camera renderer milliseconds per frame"),
    "tracking": (
        "cli.bench.tracking",
        "every test course x controller x lighting x chair",
    ),
    "api": ("cli.bench.api", "dispatcher ride creations per second vs bare FastAPI"),
    "vision": ("cli.bench.vision", "lane-tracing vision fps, fast vs reference"),
    "sim-step": (
        "cli.bench.sim_step",
        "simulator microseconds per step, towing ride real-time factor",
    ),
    "rides": (
        "cli.bench.rides",
        "N seeded random complete rides: success rate, stop error",
    ),
    "docking": (
        "cli.bench.docking",
        "N dockings alone, chairs up to 15 cm / 10 deg off: success, attempts, estimate error",
    ),
    "floor": (
        "cli.bench.floor",
        "shared floor: contact checks and people per step, protective-field frame cost",
    ),
    "fleet": ("cli.bench.fleet", "N live agents on one floor with a real dispatcher: RTF"),
    "dashboard": (
        "cli.bench.dashboard",
        "dashboard ms per frame and bytes/s to a browser",
    ),
    "routing": ("cli.bench.routing", "lane-graph build and colour-route planning milliseconds"),
    "link": ("cli.bench.link", "agent-link hub: robots served, state rate, event latency"),
}


def configure_nested(parser: argparse.ArgumentParser, argv: Sequence[str]) -> None:
    """Add one subparser per benchmark; only the chosen one is imported."""
    sub = parser.add_subparsers(dest="bench", metavar="KIND")
    chosen = argv[0] if argv else None
    for name, (module, help_text) in BENCHES.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name == chosen:
            importlib.import_module(module).configure(p)
