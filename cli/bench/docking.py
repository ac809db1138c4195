"""``towfleet bench docking --count N --json``: N dockings alone, judged by ground truth.

Trial i uses seed ``--seed + i``: a grippable model, its chair's caster midpoint
uniform within 15 cm of where it belongs at the pickup and its yaw uniform within
+-10 deg, an order that names the model or not (half each), the robot's start and
pose-estimate errors and all sensor noise follow from it
(``harness.docking.bench_case``). The robot faces the chair, measures it with the
depth camera and docks (``harness.docking.DockingTrial``). Reported: the share
docked within three attempts, the attempts' distribution, and the measurement
errors against the truth (caster midpoint position, its lateral part, the yaw).
``--far`` more trials place the chair 25-35 cm to a side: each should be reported
to staff with its measured offset, none docked. One JSON object on stdout.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from cli.errors import CliError
from cli.options import add_json, add_seed
from harness.docking import DockingTrial, DockTrial, bench_case
from harness.rides.chairs import grippable_models
from protocol.robot import RobotSpec

WITHIN_ATTEMPTS = 3  # the bar: docked within this many attempts
CHUNK = 25  # trials per task handed to a worker


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--count", type=int, default=400, metavar="N", help="trials (default 400)")
    parser.add_argument(
        "--far", type=int, default=None, metavar="M",
        help="trials with the chair out of reach (default count / 10)",
    )  # fmt: skip
    add_seed(parser, what="first trial's seed")
    parser.add_argument(
        "--workers", type=int, default=2, metavar="N", help="worker processes (default 2)"
    )
    add_json(parser)
    parser.set_defaults(run=run_bench_docking)


def _trials(seeds: list[int], far: bool) -> list[DockTrial]:
    models = grippable_models(RobotSpec())
    out = []
    for seed in seeds:
        placement, order_model = bench_case(seed, models, far=far)
        out.append(DockingTrial(placement, seed=seed, order_model=order_model).run())
    return out


def run_bench_docking(args: argparse.Namespace) -> int:
    far_count = args.far if args.far is not None else max(1, args.count // 10)
    if args.count < 1 or args.workers < 1 or far_count < 0:
        raise CliError("--count and --workers must be at least 1, --far at least 0")
    start_wall, start_cpu = time.perf_counter(), time.process_time()
    near = _run(list(range(args.seed, args.seed + args.count)), False, args.workers)
    far = _run(list(range(args.seed, args.seed + far_count)), True, args.workers)
    summary = summarize(near, far)
    summary["wall_time_s"] = round(time.perf_counter() - start_wall, 1)
    summary["workers"] = args.workers
    summary["parent_cpu_s"] = round(time.process_time() - start_cpu, 1)
    print(json.dumps(summary) if args.json else json.dumps(summary, indent=2))
    return 0


def _run(seeds: list[int], far: bool, workers: int) -> list[DockTrial]:
    chunks = [seeds[i : i + CHUNK] for i in range(0, len(seeds), CHUNK)]
    results: list[DockTrial] = []
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for trials in pool.map(_trials, chunks, [far] * len(chunks)):
            results.extend(trials)
            kind = "out of reach" if far else "within reach"
            print(f"[{len(results)}/{len(seeds)}] {kind}", file=sys.stderr)
    return results


def _stats(values: list[float], scale: float = 1.0, digits: int = 4) -> dict[str, float | None]:
    if not values:
        return {"median": None, "p95": None, "max": None}
    a = np.abs(np.array(values)) * scale
    return {
        "median": round(float(np.median(a)), digits),
        "p95": round(float(np.percentile(a, 95)), digits),
        "max": round(float(a.max()), digits),
    }


def summarize(near: list[DockTrial], far: list[DockTrial]) -> dict[str, object]:
    n = len(near)
    within = [t for t in near if t.success and t.attempts <= WITHIN_ATTEMPTS]
    attempts = Counter(str(t.attempts) if t.success else "not docked" for t in near)
    sightings = [s for t in near for s in t.sightings]
    reported = [t for t in far if t.blocked and not t.towed]
    far_errors = [
        abs(t.sightings[-1].measured_offset.y_m - t.placement.lateral_m)
        for t in reported
        if t.sightings
    ]
    return {
        "trials": n,
        "placement": "caster midpoint uniform within 15 cm of its place, yaw within +-10 deg",
        "docked": sum(t.success for t in near),
        "docked_within_3_attempts": len(within),
        "success_within_3_attempts": round(len(within) / n, 4),
        "attempts": dict(sorted(attempts.items())),
        "docked_towed_truth": sum(t.towed for t in near),
        "sim_time_s": _stats([t.sim_time_s for t in near], digits=1),
        "estimate_error": {
            "sightings": len(sightings),
            "position_m": _stats([s.position_m for s in sightings]),
            "lateral_m": _stats([s.lateral_m for s in sightings]),
            "yaw_deg": _stats([s.yaw_rad for s in sightings], scale=180.0 / math.pi, digits=3),
            "model_identified": round(
                sum(s.model_right for s in sightings) / max(1, len(sightings)), 4
            ),
        },
        "by_model": {
            model: {
                "trials": sum(t.placement.model == model for t in near),
                "within_3": sum(t.placement.model == model for t in within),
            }
            for model in sorted({t.placement.model for t in near})
        },
        "out_of_reach": {
            "trials": len(far),
            "placement": "caster midpoint 25-35 cm to a side",
            "reported_to_staff": len(reported),
            "docked": sum(t.towed for t in far),
            "reported_lateral_error_m": _stats(far_errors),
        },
        "failures": [
            {
                "seed": t.seed,
                "model": t.placement.model,
                "order_model": t.order_model,
                "along_m": round(t.placement.along_m, 4),
                "lateral_m": round(t.placement.lateral_m, 4),
                "yaw_deg": round(math.degrees(t.placement.yaw_rad), 2),
                "attempts": t.outcomes,
                "reason": t.reason,
            }
            for t in near
            if t not in within
        ],
    }
