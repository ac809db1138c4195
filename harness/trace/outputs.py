"""``--trajectory`` CSV and ``--plot`` PNG of a trace (columns in docs/trace.md)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from harness.trace.runner import StepRow, TraceResult

CSV_COLUMNS = (
    "t_s",
    "mode",
    "phase",
    "status",
    "true_robot_x_m",
    "true_robot_y_m",
    "true_robot_yaw_rad",
    "true_chair_x_m",
    "true_chair_y_m",
    "true_chair_yaw_rad",
    "est_robot_x_m",
    "est_robot_y_m",
    "est_robot_yaw_rad",
    "cmd_vx_mps",
    "cmd_vy_mps",
    "cmd_wz_radps",
    "actual_vx_mps",
    "actual_vy_mps",
    "actual_wz_radps",
    "target_x_m",
    "target_y_m",
    "cross_track_m",
    "lane_s_m",
    "lateral_accel_mps2",
    "jerk_mps3",
    "slip_mps",
)


def _cells(row: StepRow, phase: str) -> list[str]:
    def f(v: float | None) -> str:
        return "" if v is None else f"{v:.5f}"

    chair = row.true_chair
    target = row.target_xy
    return [
        f"{row.t_s:.3f}",
        row.mode,
        phase,
        row.status,
        f(row.true_robot.x_m),
        f(row.true_robot.y_m),
        f(row.true_robot.yaw_rad),
        f(chair.x_m if chair else None),
        f(chair.y_m if chair else None),
        f(chair.yaw_rad if chair else None),
        f(row.est_robot.x_m),
        f(row.est_robot.y_m),
        f(row.est_robot.yaw_rad),
        *(f(v) for v in row.cmd_twist),
        *(f(v) for v in row.actual_twist),
        f(target[0] if target else None),
        f(target[1] if target else None),
        f(row.cross_track_m),
        f(row.lane_s_m),
        f(row.lateral_accel_mps2),
        f(row.jerk_mps3),
        f(row.slip_mps),
    ]


def write_trajectory(path: Path, rows: list[StepRow], *, phase: str = "trace") -> None:
    with path.open("w", newline="", encoding="utf-8") as fh:
        out = csv.writer(fh)
        out.writerow(CSV_COLUMNS)
        for row in rows:
            out.writerow(_cells(row, phase))


def plot_trace(path: Path, result: TraceResult) -> None:
    """Top view (lane, driven path, waypoints, corner zones) and error vs distance."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lane = result.course.lane
    rows = result.rows
    fig, (top, err) = plt.subplots(1, 2, figsize=(13, 5.5), gridspec_kw={"width_ratios": [1, 1.3]})
    c = lane.centreline
    rgb = tuple(v / 255 for v in lane.rgb)
    top.plot(c[:, 0], c[:, 1], color=rgb, lw=4, alpha=0.5, label=f"lane {lane.id}")
    robot = np.array([[r.true_robot.x_m, r.true_robot.y_m] for r in rows])
    ref_label = "robot centre (true)"
    if len(robot):
        top.plot(robot[:, 0], robot[:, 1], "k-", lw=1, label=ref_label)
    chairs = np.array([[r.true_chair.x_m, r.true_chair.y_m] for r in rows if r.true_chair])
    if len(chairs):
        top.plot(chairs[:, 0], chairs[:, 1], "b--", lw=1, label="wheelchair axle (true)")
    if result.waypoints_g:
        wp = np.array(result.waypoints_g)
        top.plot(wp[:, 0], wp[:, 1], ".", color="tab:orange", ms=3, label="waypoints (incl. arcs)")
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.legend(fontsize=8, loc="best")
    top.set_title(f"{result.course.name}: {result.options.controller}, {result.options.mode}")
    s = np.array([r.lane_s_m for r in rows]) - result.course.start_s_m
    e = np.array([r.cross_track_m for r in rows]) * 100.0
    s *= result.course.direction
    err.plot(s, e, "k-", lw=1)
    for s0, s1 in result.zones:
        a, b = sorted(
            (
                (s0 - result.course.start_s_m) * result.course.direction,
                (s1 - result.course.start_s_m) * result.course.direction,
            )
        )
        err.axvspan(a, b, color="tab:orange", alpha=0.15, label="corner zone (excluded)")
    err.axhline(0, color="gray", lw=0.5)
    err.set_xlabel("distance along the lane [m]")
    err.set_ylabel("cross-track error of the reference point [cm]")
    m = result.metrics
    err.set_title(
        f"rms {m.cross_track_rms_m * 100:.2f} cm, max {m.cross_track_max_m * 100:.2f} cm, "
        f"corner max {m.corner_max_offset_m * 100:.1f} cm"
    )
    if m.failed_at_m is not None:  # where and why the run failed, on both panels
        err.axvline(m.failed_at_m, color="tab:red", lw=1.2, label="failed here")
        err.text(
            m.failed_at_m,
            0.5,
            f" {m.outcome} at {m.failed_at_m:.2f} m:\n {m.failure_reason}",
            transform=err.get_xaxis_transform(),
            color="tab:red",
            fontsize=8,
        )
        drawn = chairs if len(chairs) == len(rows) and len(rows) else robot
        if len(drawn):
            at = drawn[int(np.argmin(np.abs(s - m.failed_at_m)))]
            top.plot(at[0], at[1], "rx", ms=10, mew=2, label=f"failed: {m.failure_reason}")
            top.legend(fontsize=8, loc="best")
    handles, labels = err.get_legend_handles_labels()
    if handles:
        unique = dict(zip(labels, handles, strict=True))  # one entry per label
        err.legend(list(unique.values()), list(unique), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
