"""The ``towfleet`` command: one entry point, subcommands loaded lazily.

Each subcommand is a module of ``cli.commands`` (benchmarks: ``cli.bench``) and
exposes ``configure(parser)``, which adds its arguments and sets ``run`` with
``parser.set_defaults(run=...)``; ``run(args)`` returns the exit status. Only the
chosen subcommand is imported, so ``towfleet --help`` is quick.

This is the one place that turns errors into exit codes: a ``TowFleetError``
(``protocol.errors``: a bad map, an unknown station, a refused request) is one
line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Callable, Sequence

from cli.errors import CliError
from cli.secret_files import load_secret_files
from protocol.errors import TowFleetError

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "stations": ("cli.commands.stations", "list the stations of a hospital map"),
    "map": ("cli.commands.map", "generate a hospital floor, or check that robots can drive one"),
    "snapshot": ("cli.commands.snapshot", "render the camera frame a robot would see"),
    "trace": ("cli.commands.trace", "lane tracing alone on one lane, judged by the simulator"),
    "simulate": ("cli.commands.simulate", "one complete simulated ride: pickup, dock, tow, return"),
    "agent": ("cli.commands.agent", "run one robot agent against a simulated robot"),
    "floor": ("cli.commands.floor", "several robot agents on one shared simulated floor"),
    "bench": ("cli.bench", "benchmarks that print JSON"),
    "serve": ("cli.commands.serve", "run the dispatcher: REST API, event stream, agent link"),
    "tokens": ("cli.commands.tokens", "create, list or revoke API bearer tokens"),
    "setup": (
        "cli.commands.setup",
        "a deployment's database, agent and dashboard token files, and first admin",
    ),
    "users": ("cli.commands.users", "create, list, disable people who sign in; set passwords"),
    "dashboard": ("cli.commands.dashboard", "serve the 3D fleet dashboard of a dispatcher"),
    "demo": ("cli.commands.demo", "dispatcher, simulated robots and dashboard on this machine"),
    "agent-link-client": (
        "cli.commands.agent_link_client",
        "a scripted fake robot on the agent link (test the dispatcher without an agent)",
    ),
}


def build_parser(argv: Sequence[str]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="towfleet",
        description="TowFleet: fleet service for hospital wheelchair-towing robots.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    chosen = argv[0] if argv else None
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name == chosen:
            mod = importlib.import_module(module)
            if hasattr(mod, "configure_nested"):
                mod.configure_nested(p, argv[1:])
            else:
                mod.configure(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    try:
        load_secret_files()  # before the commands read their environment
    except CliError as exc:
        print(f"towfleet: error: {exc}", file=sys.stderr)
        return 2
    parser = build_parser(args_list)
    args = parser.parse_args(args_list)
    run: Callable[[argparse.Namespace], int] | None = getattr(args, "run", None)
    if run is None:
        parser.print_help()
        return 2
    try:
        return int(run(args) or 0)
    except TowFleetError as exc:
        print(f"towfleet {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # the reader went away (``towfleet stations | head``): exit quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
