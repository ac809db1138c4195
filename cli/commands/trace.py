"""``towfleet trace``: lane tracing alone, one lane, judged by the simulator's truth."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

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
from protocol.robot import DEFAULT_WHEELCHAIR
from robot_agent.settings import CONTROLLER_NAMES

CONTROLLERS = CONTROLLER_NAMES
PRESETS = ("nominal", "dim", "glare", "harsh")


def configure(parser: argparse.ArgumentParser) -> None:
    add_map(parser, default=None)
    parser.add_argument("--course", help="a course of the map (test_courses.yaml)")
    parser.add_argument("--color", help="lane colour to follow (with --from/--to)")
    parser.add_argument("--from", dest="start", metavar="STATION", help="start station")
    parser.add_argument("--to", dest="end", metavar="STATION", help="end station")
    parser.add_argument("--mode", choices=("towing", "standalone"), default="towing")
    parser.add_argument(
        "--controller",
        choices=CONTROLLERS,
        help="lane-tracking law (default: the agent settings' choice for the mode)",
    )
    parser.add_argument("--wheelchair", default=DEFAULT_WHEELCHAIR, help="catalog model (towing)")
    parser.add_argument("--lighting", choices=PRESETS, default="nominal")
    add_seed(parser)
    parser.add_argument("--camera-hz", type=float, default=30.0)
    parser.add_argument(
        "--no-lane-prior",
        dest="lane_prior",
        action="store_false",
        help="vision only: do not give the agent the map's lane shape (the paper's method)",
    )
    add_agent_settings(parser)
    add_json(parser)
    parser.add_argument("--plot", type=Path, metavar="PNG", help="write a figure")
    parser.add_argument("--trajectory", type=Path, metavar="CSV", help="write every step")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from harness.trace import TraceOptions, resolve_course, run_trace

    settings = agent_settings(paper=args.paper, sets=parse_sets(args.sets))
    course = resolve_course(
        read_map(args), course=args.course, color=args.color, start=args.start, end=args.end
    )
    options = TraceOptions(
        mode=args.mode,
        controller=args.controller,
        wheelchair=args.wheelchair,
        lighting=args.lighting,
        seed=args.seed,
        camera_hz=args.camera_hz,
        record=bool(args.plot or args.trajectory),
        lane_prior=args.lane_prior,
    )
    try:
        result = run_trace(course, options, settings=settings, progress=_progress_bar(course.name))
    finally:
        print(file=sys.stderr)
    _write_outputs(args, result)
    metrics = result.metrics.as_dict()
    labels = {**_labels(result.options), "profile": "paper-exact" if args.paper else "default"}
    if args.json:
        print(json.dumps({"course": course.name, **labels, **metrics}))
    else:
        for key, value in metrics.items():
            print(f"{key:>28}: {value}")
    return 0 if result.metrics.completed else 1


def _labels(options: object) -> dict[str, object]:
    return {
        k: getattr(options, k)
        for k in ("mode", "controller", "wheelchair", "lighting", "seed", "lane_prior")
    }


def _write_outputs(args: argparse.Namespace, result: object) -> None:
    from harness.trace.outputs import plot_trace, write_trajectory
    from harness.trace.runner import TraceResult

    assert isinstance(result, TraceResult)
    try:
        if args.trajectory:
            write_trajectory(args.trajectory, result.rows)
            print(f"wrote {args.trajectory}", file=sys.stderr)
        if args.plot:
            plot_trace(args.plot, result)
            print(f"wrote {args.plot}", file=sys.stderr)
    except OSError as exc:
        raise CliError(f"cannot write output: {exc}") from None


def _progress_bar(name: str):  # type: ignore[no-untyped-def]
    last = [-1]

    def show(fraction: float) -> None:
        pct = int(fraction * 100)
        if pct != last[0]:
            last[0] = pct
            bar = "#" * (pct // 4)
            print(f"\rtrace {name} [{bar:<25}] {pct:3d}%", end="", file=sys.stderr, flush=True)

    return show
