"""What a ride leaves behind for people: a progress bar, a trajectory CSV, a plot.

The trajectory has exactly ``towfleet trace``'s columns (docs/trace.md,
``harness.trace.outputs.CSV_COLUMNS``), one row per control tick, with the
``phase`` column holding the ride phase (to_pickup, docking, towing, undocking,
returning, holding) instead of "trace" and ``status`` the follower's status
while driving. Cross-track and lane_s are empty outside lane following.
"""

from __future__ import annotations

import csv
import sys
import time
from pathlib import Path
from typing import TextIO

import numpy as np

from harness.trace.outputs import CSV_COLUMNS
from harness.trace.outputs import _cells as trace_cells
from harness.trace.runner import StepRow
from protocol.hospital_map import HospitalMap

PHASE_COLORS = {
    "to_pickup": "#1f77b4",
    "docking": "#ff7f0e",
    "towing": "#d62728",
    "undocking": "#9467bd",
    "returning": "#2ca02c",
    "holding": "#8c564b",
    "idle": "#7f7f7f",
}


class ProgressBar:
    """``[#####.....]  43%  towing  t=120 s`` on stderr, redrawn at most twice a second."""

    def __init__(self, label: str, *, stream: TextIO | None = None, width: int = 30) -> None:
        self._label = label
        self._stream = stream or sys.stderr
        self._width = width
        self._last = 0.0

    def __call__(self, fraction: float, phase: str, sim_s: float) -> None:
        now = time.monotonic()
        if now - self._last < 0.5:
            return
        self._last = now
        filled = round(max(0.0, min(1.0, fraction)) * self._width)
        bar = "#" * filled + "." * (self._width - filled)
        self._stream.write(f"\r{self._label} [{bar}] {fraction:4.0%}  {phase:<10} t={sim_s:6.0f} s")
        self._stream.flush()

    def close(self, message: str) -> None:
        self._stream.write(f"\r{self._label} {message}".ljust(self._width + 40) + "\n")
        self._stream.flush()


def write_trajectory(path: Path, rows: list[tuple[str, StepRow]]) -> None:
    with path.open("w", newline="", encoding="utf-8") as fh:
        out = csv.writer(fh)
        out.writerow(CSV_COLUMNS)
        for phase, row in rows:
            out.writerow([_nan_blank(c) for c in trace_cells(row, phase)])


def _nan_blank(cell: str) -> str:
    return "" if cell == "nan" else cell


def plot_ride(
    path: Path, hospital: HospitalMap, rows: list[tuple[str, StepRow]], title: str
) -> None:
    """The floor with lanes and stations, the true path coloured by phase, and the
    cross-track error along the distance driven."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(
        2, 1, figsize=(11, 10), gridspec_kw={"height_ratios": [3, 1]}, constrained_layout=True
    )
    for lane in hospital.lanes:
        pts = lane.centreline
        ax.plot(pts[:, 0], pts[:, 1], color=np.array(lane.rgb) / 255.0, lw=1.0, alpha=0.6)
    for st in hospital.stations:
        ax.plot(st.pose.x, st.pose.y, "k^", ms=4)
        ax.annotate(st.name, (st.pose.x, st.pose.y), fontsize=6, xytext=(3, 3),
                    textcoords="offset points")  # fmt: skip
    x = np.array([r.true_robot.x_m for _, r in rows])
    y = np.array([r.true_robot.y_m for _, r in rows])
    phases = [phase for phase, _ in rows]
    for phase, color in PHASE_COLORS.items():
        mask = np.array([p == phase for p in phases])
        if mask.any():
            ax.scatter(x[mask], y[mask], s=1.5, color=color, label=phase)
    width, height = hospital.floor.size_m
    ax.set_xlim(0.0, width)
    ax.set_ylim(0.0, height)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.legend(loc="upper right", markerscale=6, fontsize=8)
    step = np.hypot(np.diff(x, prepend=x[:1]), np.diff(y, prepend=y[:1]))
    distance = np.cumsum(step)
    xt = np.array([r.cross_track_m for _, r in rows])
    ax2.plot(distance, xt * 100.0, lw=0.8)
    ax2.set_xlabel("distance driven [m]")
    ax2.set_ylabel("cross-track [cm]")
    ax2.grid(alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)
