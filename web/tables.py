"""The fleet and ride tables as HTML for viser's ``gui.add_html``.

Pure functions of the ``FleetView`` and the wall clock, so they are tested as
strings. Everything that came from the network is escaped: a station or failure
reason containing ``<script>`` shows as text.
"""

from __future__ import annotations

from datetime import UTC, datetime
from html import escape

from web.fleet_view import FleetView, LinkStatus
from web.models import RideInfo, RobotInfo
from web.status import blocked_caption, css_rgb, ride_status_rgb, robot_status_rgb

TABLE_STYLE = "width:100%;border-collapse:collapse;font-size:12px;line-height:1.35"
CELL_STYLE = "padding:2px 4px;border-bottom:1px solid #e3e3e3;text-align:left"
HEAD_STYLE = CELL_STYLE + ";font-weight:600;color:#555"
BLOCK_STYLE = "padding:0 0.75em;font-size:12px"  # viser's HTML blocks have no side margin
LOW_BATTERY_SOC = 0.2  # below this the battery cell turns red
BLOCKED_CSS = "#c62828"  # a blocked robot's line under its status


def format_age(seconds: float) -> str:
    """'8 s', '3 min', '2 h 05 min'."""
    s = max(0, int(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min"
    return f"{s // 3600} h {(s % 3600) // 60:02d} min"


def short_id(value: str | None, length: int = 8) -> str:
    return "" if not value else value[:length]


def _badge(text: str, rgb: tuple[int, int, int]) -> str:
    return (
        f'<span style="background:{css_rgb(rgb)};color:#fff;border-radius:3px;'
        f'padding:0 4px;white-space:nowrap">{escape(text)}</span>'
    )


def _table(head: list[str], rows: list[str], empty: str) -> str:
    cells = "".join(f'<th style="{HEAD_STYLE}">{escape(h)}</th>' for h in head)
    if not rows:
        rows = [
            f'<tr><td colspan="{len(head)}" style="{CELL_STYLE};color:#888">{escape(empty)}</td></tr>'
        ]
    table = f'<table style="{TABLE_STYLE}"><thead><tr>{cells}</tr></thead><tbody>{"".join(rows)}</tbody></table>'
    return f'<div style="{BLOCK_STYLE}">{table}</div>'


def _td(content: str, *, title: str | None = None, extra: str = "") -> str:
    tip = f' title="{escape(title)}"' if title else ""
    return f'<td style="{CELL_STYLE}{extra}"{tip}>{content}</td>'


def _battery(soc: float | None) -> str:
    if soc is None:
        return "–"
    pct = round(100 * soc)
    color = "#c62828" if soc < LOW_BATTERY_SOC else "inherit"
    return f'<span style="color:{color}">{pct} %</span>'


def _status_cell(robot: RobotInfo, now: datetime) -> str:
    """The status badge; a blocked robot adds what blocks it and since when (the
    robot's own words as the tooltip)."""
    badge = _badge(robot.status, robot_status_rgb(robot.status))
    if robot.blocked is None:
        return _td(badge, title=robot.status_reason)
    caption = escape(blocked_caption(robot.blocked, now=now))
    line = f'<br><span style="color:{BLOCKED_CSS};font-weight:600">{caption}</span>'
    return _td(badge + line, title=robot.blocked.reason or robot.status_reason)


def _robot_row(robot: RobotInfo, view: FleetView, selected: str | None, now: datetime) -> str:
    live = view.live_figures(robot.id)
    speed, xtrack = live.speed_mps, live.cross_track_m
    dim = "" if robot.connected else ";color:#999"
    mark = ";background:#eef4ff" if robot.id == selected else ""
    return (
        f'<tr data-robot-id="{escape(robot.id)}">'
        + _td(escape(robot.label), title=robot.id, extra=dim + mark)
        + _status_cell(robot, now)
        + _td(escape(live.mode or "–"), extra=dim)
        + _td(_battery(live.battery_soc))
        + _td(escape(short_id(robot.ride_id)) or "–", title=robot.ride_id)
        + _td("–" if speed is None else f"{speed:.2f} m/s")
        + _td("–" if xtrack is None else f"{100 * xtrack:+.1f} cm")
        + "</tr>"
    )


def fleet_table_html(
    view: FleetView, *, selected: str | None = None, now: datetime | None = None
) -> str:
    """Robot, status (and what blocks it), mode, battery, ride, speed and cross-track
    error per robot."""
    now = now or datetime.now(UTC)
    rows = [_robot_row(view.robots[rid], view, selected, now) for rid in view.robot_ids()]
    head = ["Robot", "Status", "Mode", "Battery", "Ride", "Speed", "Cross-track"]
    return _table(head, rows, "no robots registered yet")


def _ride_row(ride: RideInfo, view: FleetView, now: datetime) -> str:
    robot = view.robots.get(ride.robot_id or "")
    robot_text = robot.label if robot is not None else short_id(ride.robot_id)
    urgent = ' <b style="color:#c62828">URGENT</b>' if ride.priority == "urgent" else ""
    status = _badge(ride.status, ride_status_rgb(ride.status))
    if ride.failure_reason:
        status += f'<div style="color:#c62828;font-size:11px">{escape(ride.failure_reason)}</div>'
    age_s = (now - ride.created_time()).total_seconds()
    return (
        f'<tr data-ride-id="{escape(ride.id)}">'
        + _td(escape(short_id(ride.id)), title=ride.id)
        + _td(status + urgent)
        + _td(escape(ride.pickup))
        + _td(escape(ride.destination))
        + _td(escape(robot_text) or "–")
        + _td(format_age(age_s))
        + "</tr>"
    )


def rides_table_html(view: FleetView, *, now: datetime, finished: int = 8) -> str:
    """Active rides (urgent first, oldest first), then the last few finished ones."""
    rides = view.active_rides() + view.recent_finished_rides(finished)
    rows = [_ride_row(r, view, now) for r in rides]
    head = ["Ride", "Status", "Pickup", "Destination", "Robot", "Age"]
    return _table(head, rows, "no rides yet")


def summary_html(view: FleetView) -> str:
    """One line: the link to the dispatcher and the fleet at a glance."""
    counts: dict[str, int] = {}
    for robot in view.robots.values():
        counts[robot.status] = counts.get(robot.status, 0) + 1
    fleet = ", ".join(f"{n} {escape(s)}" for s, n in sorted(counts.items())) or "no robots"
    return (
        f'<div style="{BLOCK_STYLE}">{_link_badge(view.link)} '
        f"{_count(len(view.robots), 'robot')} ({fleet}) · "
        f"{_count(len(view.active_rides()), 'active ride')}</div>"
    )


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _link_badge(link: LinkStatus) -> str:
    if link.state == "live":
        return _badge("live", (46, 160, 67))
    if link.state == "signed out":  # the dashboard reads only with a signed-in person's bearer
        return _badge("not live", (150, 150, 150)) + f" {escape(link.detail)}"
    text = "connecting" if link.state == "connecting" else f"reconnecting (try {link.attempts})"
    detail = f' <span style="color:#c62828">{escape(link.detail)}</span>' if link.detail else ""
    return _badge(text, (230, 126, 34)) + detail
