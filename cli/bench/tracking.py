"""``towfleet bench tracking``: every test course x controller x lighting x wheelchair.

Each run is one ``towfleet trace`` in towing mode, under one of three profiles:

- ``default``: the agent as shipped (its settings' towing law and every addition);
- ``paper-exact``: Algorithm 1 as published (``AgentSettings.paper_exact()``);
- ``baseline``: the shipped agent with another law (``--controllers``).

``--set FIELD=VALUE`` applies to every profile, so ``--paper --set waypoint_memory=true``
measures one addition on its own. Runs are spread over worker processes (``--jobs``);
tables go to stderr, one JSON object to stdout: every run, and per course the mean
r.m.s. of each profile and law beside the best baseline (tracking_summary.py).
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from cli.bench.tracking_summary import print_summary, summarize
from cli.errors import CliError
from cli.options import (
    TAPE_COURSES,
    TEST_COURSES,
    add_agent_settings,
    add_json,
    add_seed,
    agent_settings,
    parse_sets,
)
from robot_agent.settings import CONTROLLER_NAMES

CONTROLLERS = CONTROLLER_NAMES
PROFILES = ("default", "paper-exact", "baseline")
LIGHTING = ("nominal", "glare")
WHEELCHAIRS = ("standard-18", "bariatric-22")
TABLE_FIELDS = {  # JSON field -> table column
    "cross_track_rms_m": "rms [m]",
    "cross_track_max_m": "max [m]",
    "corner_max_offset_m": "corner [m]",
    "lane_losses": "lost",
    "max_lateral_accel_mps2": "a_lat",
}


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--map",
        type=Path,
        nargs="+",
        default=[TEST_COURSES, TAPE_COURSES],
        metavar="FILE",
        help="maps with test courses (default: maps/test_courses.yaml maps/tape_courses.yaml)",
    )
    add_json(parser, what="the result (the default output)")
    parser.add_argument("--courses", nargs="*", help="subset of courses (default: all)")
    parser.add_argument(
        "--controllers",
        nargs="*",
        choices=CONTROLLERS,
        default=list(CONTROLLERS),
        help="baseline laws, each alone with the default settings (default: all four)",
    )
    parser.add_argument(
        "--profiles",
        nargs="*",
        choices=PROFILES,
        default=list(PROFILES),
        help="which profiles to run (default: all; --paper: paper-exact only)",
    )
    parser.add_argument("--lighting", nargs="*", default=list(LIGHTING))
    parser.add_argument("--wheelchairs", nargs="*", default=list(WHEELCHAIRS))
    parser.add_argument("--mode", choices=("towing", "standalone"), default="towing")
    add_seed(parser)
    parser.add_argument(
        "--no-lane-prior",
        dest="lane_prior",
        action="store_false",
        help="vision only: no map lane shape for the agent (the paper's method)",
    )
    add_agent_settings(parser)
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--plot", type=Path, metavar="PNG", help="bar chart of rms per run")
    parser.set_defaults(run=run)


def _one(job: dict[str, Any]) -> dict[str, Any]:
    from harness.trace import TraceOptions, resolve_course, run_trace
    from harness.trace.runner import TraceError
    from protocol.hospital_map import load_map

    hospital = load_map(job["map"])
    course = resolve_course(hospital, course=job["course"])
    settings = agent_settings(paper=job["profile"] == "paper-exact", sets=job["sets"])
    options = TraceOptions(
        mode=job["mode"],
        # the default and the paper's profile run the settings' own law (and schedule)
        controller=None if job["profile"] != "baseline" else job["controller"],
        wheelchair=job["wheelchair"],
        lighting=job["lighting"],
        seed=job["seed"],
        lane_prior=job["lane_prior"],
    )
    labels = {
        k: job[k]
        for k in ("course", "profile", "controller", "lighting", "wheelchair", "mode", "lane_prior")
    }
    try:
        result = run_trace(course, options, settings=settings)
    except TraceError as exc:
        return {**labels, "completed": False, "outcome": "setup_failed", "reason": str(exc)}
    # the prior as the agent had it: the paper's profile withholds it whatever --no-lane-prior
    return {**labels, "lane_prior": result.options.lane_prior, **result.metrics.as_dict()}


def run(args: argparse.Namespace) -> int:
    maps = _course_maps(args.map)
    known = list(maps)
    courses = args.courses or known
    unknown = [c for c in courses if c not in known]
    if unknown:
        raise CliError(f"--courses: unknown {', '.join(unknown)} (known: {', '.join(known)})")
    sets = parse_sets(args.sets)
    jobs = [
        {
            "map": str(maps[c]),
            "course": c,
            "profile": profile,
            "controller": k,
            "lighting": li,
            "wheelchair": w,
            "mode": args.mode,
            "seed": args.seed,
            "lane_prior": args.lane_prior,
            "sets": sets,
        }
        for c, (profile, k), li, w in itertools.product(
            courses, _variants(args, sets), args.lighting, args.wheelchairs
        )
    ]
    t0 = time.perf_counter()
    runs = _run_all(jobs, max(1, args.jobs))
    order = {p: i for i, p in enumerate(PROFILES)}
    runs.sort(
        key=lambda r: [
            r["course"],
            order[r["profile"]],
            r["controller"],
            r["lighting"],
            r["wheelchair"],
        ]
    )
    _table(runs)
    summary = summarize(runs, courses)
    print_summary(summary)
    if args.plot:
        _plot(args.plot, runs)
    wall_s = round(time.perf_counter() - t0, 2)
    print(json.dumps({"runs": runs, "summary": summary, "sets": sets, "wall_time_s": wall_s}))
    return 0


def _variants(args: argparse.Namespace, sets: dict[str, str | None]) -> list[tuple[str, str]]:
    """(profile, law) pairs to run: the default's own law (with its schedule), the
    paper's, and each baseline law alone."""
    profiles = ["paper-exact"] if args.paper else args.profiles
    towing = args.mode == "towing"
    default = agent_settings(paper=False, sets=sets)
    own = default.towing_controller if towing else default.standalone_controller
    paper = agent_settings(paper=True, sets=sets)
    paper_law = paper.towing_controller if towing else paper.standalone_controller
    variants: list[tuple[str, str]] = []
    if "default" in profiles:
        variants.append(("default", own))
    if "paper-exact" in profiles:
        variants.append(("paper-exact", paper_law))
    if "baseline" in profiles:
        variants += [("baseline", k) for k in args.controllers]
    return variants


def _course_maps(paths: list[Path]) -> dict[str, Path]:
    """Each course name of the maps, with the map it is on (a name on two: an error)."""
    from protocol.hospital_map import load_map

    out: dict[str, Path] = {}
    for path in paths:
        for course in load_map(path).courses:
            if course.name in out:
                raise CliError(
                    f"--map: course {course.name!r} is on both {out[course.name]} and {path}"
                )
            out[course.name] = path
    return out


def _run_all(jobs: list[dict[str, Any]], workers: int) -> list[dict[str, Any]]:
    runs: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(_one, job) for job in jobs]
        for i, fut in enumerate(as_completed(futures), 1):
            runs.append(fut.result())
            r = runs[-1]
            print(
                f"[{i}/{len(jobs)}] {r['course']} {r['profile']} {r['controller']} "
                f"{r['lighting']} {r['wheelchair']}: {r.get('outcome')}",
                file=sys.stderr,
                flush=True,
            )
    return runs


def _table(runs: list[dict[str, Any]]) -> None:
    head = f"{'course':<11}{'profile':<12}{'controller':<13}{'light':<8}{'chair':<13}{'done':<6}"
    head += "".join(f"{title:>11}" for title in TABLE_FIELDS.values())
    print(head, file=sys.stderr)
    for r in runs:
        cells = "".join(
            f"{r.get(f, float('nan')):>11.3f}"
            if isinstance(r.get(f), float)
            else f"{r.get(f, '-')!s:>11}"
            for f in TABLE_FIELDS
        )
        print(
            f"{r['course']:<11}{r['profile']:<12}{r['controller']:<13}{r['lighting']:<8}"
            f"{r['wheelchair']:<13}{'yes' if r.get('completed') else 'NO':<6}{cells}"
            + ("" if r.get("completed") else f"  {_where(r)}"),
            file=sys.stderr,
        )


def _where(run: dict[str, Any]) -> str:
    """Where and why a run failed: "at 2.88 m: lane lost: no tape in view"."""
    at = run.get("failed_at_m")
    where = f"at {at:.2f} m: " if isinstance(at, float | int) else ""
    return f"{where}{run.get('failure_reason') or run.get('reason') or run.get('outcome')}"


def _plot(path: Path, runs: list[dict[str, Any]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [
        f"{r['course']}\n{r['profile'][:5]} {r['controller']}\n{r['lighting'][0]}/{r['wheelchair'][:3]}"
        for r in runs
    ]
    values = [100 * float(r.get("cross_track_rms_m", 0.0)) for r in runs]
    colors = ["tab:green" if r.get("completed") else "tab:red" for r in runs]
    fig, ax = plt.subplots(figsize=(max(8, len(runs) * 0.35), 5))
    ax.bar(range(len(runs)), values, color=colors)
    for i, r in enumerate(runs):
        if not r.get("completed"):  # the figure says where a run failed, and why
            ax.text(i, values[i], _where(r), rotation=90, fontsize=4, va="bottom", ha="center")
    ax.axhline(2.0, color="k", ls="--", lw=0.8, label="target rms 2 cm")
    ax.set_xticks(range(len(runs)), labels, fontsize=5, rotation=90)
    ax.set_ylabel("cross-track rms outside corner zones [cm]")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}", file=sys.stderr)
