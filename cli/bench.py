"""``towfleet bench KIND``: benchmarks that print one JSON object on stdout."""

from __future__ import annotations

import argparse
import importlib
import sys

# kind -> (module, one-line help); each module exposes configure(parser)
BENCHES: dict[str, tuple[str, str]] = {
    "render": ("sim.commands.bench_render", "camera renderer milliseconds per frame"),
}


def configure(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="bench", metavar="KIND")
    chosen = _chosen_kind(sys.argv)
    for name, (module, help_text) in BENCHES.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name == chosen or chosen is None:
            importlib.import_module(module).configure(p)


def _chosen_kind(argv: list[str]) -> str | None:
    try:
        i = argv.index("bench")
    except ValueError:
        return None
    rest = [a for a in argv[i + 1 :] if not a.startswith("-")]
    return rest[0] if rest else None
