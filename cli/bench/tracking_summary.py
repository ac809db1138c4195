"""Per-course figures of ``bench tracking``: each profile beside the best baseline.

For every course, the mean cross-track r.m.s. over its runs (lighting x chair) of
the default agent, of the paper-exact profile and of each baseline law, how many
runs completed, and where the failed ones failed. The best baseline is the one
with the lowest mean among those that completed every run (a law that cannot
finish a course is no yardstick for it; nor is the default's own law alone), and ``ratio`` is the default's mean over
the best baseline's, from the same invocation: the target is at most
``RATIO_TARGET`` (issue 13, section 6).
"""

from __future__ import annotations

import sys
from typing import Any

RATIO_TARGET = 1.1  # the default's r.m.s. may be at most this times the best baseline's

Run = dict[str, Any]


def summarize(runs: list[Run], courses: list[str]) -> list[dict[str, Any]]:
    """One entry per course (in ``courses`` order) with the figures above."""
    return [_course(course, [r for r in runs if r["course"] == course]) for course in courses]


def _course(course: str, runs: list[Run]) -> dict[str, Any]:
    groups: dict[str, list[Run]] = {}
    for r in runs:
        groups.setdefault(_label(r), []).append(r)
    figures = {label: _figures(group) for label, group in groups.items()}
    own = next((label for label in figures if label.startswith("default ")), None)
    default = None if own is None else figures[own]
    own_law = None if own is None else own.removeprefix("default ")
    # the default's own law run alone is no yardstick for the default
    baselines = {
        label.removeprefix("baseline "): f
        for label, f in figures.items()
        if label.startswith("baseline ") and label.removeprefix("baseline ") != own_law
    }
    finishing = {k: f for k, f in baselines.items() if f["completed"] == f["runs"] > 0}
    best = min(finishing, key=lambda k: finishing[k]["rms_m"], default=None)
    entry: dict[str, Any] = {"course": course, "profiles": figures, "best_baseline": best}
    if best is not None and default is not None and default["rms_m"] is not None:
        best_rms = finishing[best]["rms_m"]
        ratio = default["rms_m"] / best_rms if best_rms > 0 else None
        entry["best_baseline_rms_m"] = best_rms
        entry["ratio_to_best_baseline"] = None if ratio is None else round(ratio, 3)
        entry["meets_ratio_target"] = ratio is not None and ratio <= RATIO_TARGET
    return entry


def _label(run: Run) -> str:
    return f"{run['profile']} {run['controller']}"


def _figures(runs: list[Run]) -> dict[str, Any]:
    """Mean r.m.s. over the completed runs, the count, and the failures' places."""
    done = [r for r in runs if r.get("completed")]
    rms = [float(r["cross_track_rms_m"]) for r in done]
    return {
        "runs": len(runs),
        "completed": len(done),
        "rms_m": round(sum(rms) / len(rms), 5) if rms else None,
        "failures": [
            {
                "lighting": r["lighting"],
                "wheelchair": r["wheelchair"],
                "outcome": r.get("outcome"),
                "failed_at_m": r.get("failed_at_m"),
                "reason": r.get("failure_reason") or r.get("reason"),
            }
            for r in runs
            if not r.get("completed")
        ],
    }


def print_summary(summary: list[dict[str, Any]]) -> None:
    """The per-course table on stderr: mean r.m.s. [cm] (completed/runs) per profile."""
    labels: list[str] = []
    for entry in summary:
        labels += [k for k in entry["profiles"] if k not in labels]
    print("\nmean cross-track r.m.s. [cm] (completed/runs)", file=sys.stderr)
    head = f"{'course':<11}" + "".join(f"{k:>26}" for k in labels)
    print(head + f"{'best baseline':>16}{'ratio':>8}", file=sys.stderr)
    for entry in summary:
        cells = "".join(_cell(entry["profiles"].get(k)) for k in labels)
        ratio = entry.get("ratio_to_best_baseline")
        print(
            f"{entry['course']:<11}{cells}{entry['best_baseline'] or '-':>16}"
            f"{'-' if ratio is None else f'{ratio:.2f}':>8}",
            file=sys.stderr,
        )
    for entry in summary:
        for label, figures in entry["profiles"].items():
            for f in figures["failures"]:
                at = f["failed_at_m"]
                where = "" if at is None else f" at {at:.2f} m"
                print(
                    f"  {entry['course']} {label} {f['lighting']}/{f['wheelchair']}: "
                    f"{f['outcome']}{where}: {f['reason']}",
                    file=sys.stderr,
                )


def _cell(figures: dict[str, Any] | None) -> str:
    if figures is None:
        return f"{'':>26}"
    rms = figures["rms_m"]
    value = "-" if rms is None else f"{100 * rms:.2f}"
    return f"{value + ' (' + str(figures['completed']) + '/' + str(figures['runs']) + ')':>26}"
