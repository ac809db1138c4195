"""Options every command spells the same way: ``--map``, ``--json``, ``--seed``.

Written once so that ``towfleet X --help`` reads alike across commands and a bad
map file gets one message everywhere: ``load_map`` raises ``MapError`` (a
``TowFleetError``) naming the file and field, and ``cli.main`` prints it.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from cli.errors import CliError
from maps import DEMO_HOSPITAL, MAPS_DIR, TAPE_COURSES, TEST_COURSES
from protocol.hospital_map import HospitalMap, load_map
from robot_agent.settings import AgentSettings

__all__ = [
    "DEMO_HOSPITAL",
    "TAPE_COURSES",
    "TEST_COURSES",
    "add_agent_settings",
    "add_json",
    "add_map",
    "add_seed",
    "agent_settings",
    "parse_sets",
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


def add_population(parser: argparse.ArgumentParser) -> None:
    """``--people`` and ``--obstacles``: who and what shares a simulated floor with the robots."""
    parser.add_argument(
        "--people", type=int, default=0, metavar="N", help="people walking the floor (default 0)"
    )
    parser.add_argument(
        "--obstacles", type=int, default=0, metavar="N",
        help="beds and carts parked on its tapes for minutes (default 0)",
    )  # fmt: skip


def add_agent_settings(parser: argparse.ArgumentParser) -> None:
    """``--paper`` (Algorithm 1 as published) and ``--set FIELD=VALUE`` (any agent
    setting, e.g. one of our additions back on: ``--paper --set waypoint_memory=true``)."""
    parser.add_argument(
        "--paper",
        action="store_true",
        help="the paper's Algorithm 1 as published: no map prior, no waypoint memory, "
        "no curve prediction, its advance rule (AgentSettings.paper_exact)",
    )
    parser.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override one agent setting (robot_agent/settings.py); repeatable",
    )


def parse_sets(items: list[str]) -> dict[str, str | None]:
    """``["a=1", "b=x"]`` -> ``{"a": "1", "b": "x"}``; a bad item names itself."""
    fields = AgentSettings.model_fields
    sets: dict[str, str | None] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip().replace("-", "_")
        if not sep or not name:
            raise CliError(f"--set: {item!r} is not FIELD=VALUE")
        if name not in fields:
            raise CliError(f"--set: unknown agent setting {name!r} (see robot_agent/settings.py)")
        value = value.strip()
        # an optional setting is turned off by naming nothing
        sets[name] = None if value.lower() in ("none", "null") else value
    return sets


def agent_settings(
    *, paper: bool, sets: dict[str, str | None], base: dict[str, Any] | None = None
) -> AgentSettings:
    """The agent's settings: ``base`` (the command's own defaults), then the paper's
    profile if asked, then ``--set``; a bad value names the field."""
    values: dict[str, Any] = {**(base or {}), **sets}
    try:
        return AgentSettings.paper_exact(**values) if paper else AgentSettings(**values)
    except ValidationError as exc:
        problems = "; ".join(
            f"{'.'.join(str(p) for p in e['loc']) or 'settings'}: {e['msg']}" for e in exc.errors()
        )
        raise CliError(f"--set: {problems}") from None
