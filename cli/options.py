"""Options every command spells the same way: ``--map``, ``--json``, ``--seed``.

Written once so that ``towfleet X --help`` reads alike across commands and a bad
map file gets one message everywhere: ``load_map`` raises ``MapError`` (a
``TowFleetError``) naming the file and field, and ``cli.main`` prints it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from maps import DEMO_HOSPITAL, MAPS_DIR, TAPE_COURSES, TEST_COURSES
from protocol.hospital_map import HospitalMap, load_map

__all__ = [
    "DEMO_HOSPITAL",
    "TAPE_COURSES",
    "TEST_COURSES",
    "add_json",
    "add_map",
    "add_seed",
    "read_map",
]


def add_map(
    parser: argparse.ArgumentParser,
    *,
    default: Path | None = DEMO_HOSPITAL,
    what: str = "hospital map",
) -> None:
    """``--map FILE``; ``default=None`` makes it required."""
    shown = f"maps/{default.relative_to(MAPS_DIR)}" if default is not None else None
    parser.add_argument(
        "--map",
        type=Path,
        default=default,
        required=default is None,
        metavar="FILE",
        help=what if shown is None else f"{what} (default: {shown})",
    )


def read_map(args: argparse.Namespace) -> HospitalMap:
    """The map named by ``--map`` (a ``MapError`` names the file and the field at fault)."""
    return load_map(args.map)


def add_json(parser: argparse.ArgumentParser, *, what: str = "the figures") -> None:
    parser.add_argument("--json", action="store_true", help=f"print {what} as one JSON object")


def add_seed(
    parser: argparse.ArgumentParser, *, default: int = 0, what: str = "random seed"
) -> None:
    parser.add_argument(
        "--seed", type=int, default=default, metavar="N", help=f"{what} (default {default})"
    )
