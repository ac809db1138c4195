"""The per-robot detail panel: status, e-stop and pause (resume and release for
admins), camera thumbnail, lane mask and the cross-track error plot.

One panel shows the robot picked in its dropdown (or clicked in the 3D view);
images are decoded only when the agent sent new ones.
"""

from __future__ import annotations

import base64
import binascii
import math
from collections.abc import Callable
from html import escape
from typing import Literal

import cv2
import numpy as np
import viser
from numpy.typing import NDArray

from web.fleet_view import CameraImages, FleetView
from web.models import RobotAction
from web.status import css_rgb, robot_status_rgb
from web.tables import BLOCK_STYLE

NO_ROBOT = "(no robot)"
KEY_STYLE = "color:#666;padding-right:8px"
THUMB_SHAPE = (120, 160)  # (rows, cols) of the placeholder image
IMAGES_LIVE_S = 3.0  # [s] older camera images are labelled with their age
# (action, button label, colour, admin only). The dispatcher lets staff stop a
# robot (the people next to it must always be able to); restarting it is admin's.
ButtonColor = Literal["red", "orange", "green", "gray"]  # a subset of viser's colours
ROBOT_ACTIONS: tuple[tuple[RobotAction, str, ButtonColor, bool], ...] = (
    ("estop", "E-STOP", "red", False),
    ("pause", "Pause", "orange", False),
    ("resume", "Resume", "green", True),
    ("release", "Release e-stop", "gray", True),
)


def decode_jpeg_b64(data: str | None) -> NDArray[np.uint8] | None:
    """An RGB image from base64 JPEG (or PNG) bytes; None when absent or corrupt."""
    if not data:
        return None
    try:
        raw = base64.b64decode(data, validate=True)
    except (binascii.Error, ValueError):
        return None
    img = cv2.imdecode(np.frombuffer(raw, dtype=np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        return None
    return np.asarray(cv2.cvtColor(img, cv2.COLOR_BGR2RGB), dtype=np.uint8)


def placeholder(text: str) -> NDArray[np.uint8]:
    img = np.full((*THUMB_SHAPE, 3), 225, dtype=np.uint8)
    cv2.putText(
        img,
        text,
        (8, THUMB_SHAPE[0] // 2),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.42,
        (90, 90, 90),
        1,
        cv2.LINE_AA,
    )
    return img


def robot_summary_html(view: FleetView, robot_id: str) -> str:
    """Name, status (and why), link, mode, battery, ride, pose and last contact."""
    robot = view.robots.get(robot_id)
    if robot is None:
        return "<i>no robot selected</i>"
    pose = view.poses.get(robot_id)
    where = "unknown"
    if pose is not None:
        where = f"({pose.x_m:.2f}, {pose.y_m:.2f}) m, {math.degrees(pose.yaw_rad):.0f}°"
    status_color = css_rgb(robot_status_rgb(robot.status))
    status = f'<b style="color:{status_color}">{escape(robot.status)}</b>'
    if robot.status_reason:
        status += f" ({escape(robot.status_reason)})"
    live = view.live_figures(robot_id)
    battery = "–" if live.battery_soc is None else f"{100 * live.battery_soc:.0f} %"
    rows = [
        ("Status", status),
        ("Connected", "yes" if robot.connected else "no"),
        ("Mode", escape(live.mode or "–")),
        ("Battery", battery),
        ("Ride", escape(robot.ride_id or "–")),
        ("Pose", where),
        ("Last seen", robot.last_seen_at.strftime("%H:%M:%S") if robot.last_seen_at else "never"),
    ]
    body = "".join(f"<tr><td style='{KEY_STYLE}'>{k}</td><td>{v}</td></tr>" for k, v in rows)
    title = f"<b>{escape(robot.label)}</b> <span style='color:#888'>{escape(robot.id)}</span>"
    return f"<div style='{BLOCK_STYLE}'>{title}<table>{body}</table></div>"


def images_age_html(images: CameraImages | None, *, now_s: float) -> str:
    """'live', or how old the last images are (agents send them only while following a lane)."""
    if images is None:
        text = "Camera: no image yet (sent while the robot follows a lane)"
    else:
        age_s = max(0.0, now_s - images.at_s)
        text = (
            "Camera: live"
            if age_s <= IMAGES_LIVE_S
            else f"Camera: last image {age_s:.0f} s ago (not following a lane now)"
        )
    return f"<div style='{BLOCK_STYLE};color:#666'>{text}</div>"


class RobotPanel:
    """Built inside the caller's current GUI container."""

    def __init__(
        self,
        gui: viser.GuiApi,
        *,
        command: Callable[[str, RobotAction], str],
        is_admin: bool,
    ) -> None:
        self.command = command
        self.robot_dropdown = gui.add_dropdown("Robot", (NO_ROBOT,))
        self.summary = gui.add_html("<i>no robot selected</i>")
        self.buttons: dict[RobotAction, viser.GuiButtonHandle] = {}
        for action, label, color, admin_only in ROBOT_ACTIONS:
            if admin_only and not is_admin:
                continue
            button = gui.add_button(label, color=color)
            button.on_click(self._on_action(action))
            self.buttons[action] = button
        self.result = gui.add_html("")
        self.images_age = gui.add_html(images_age_html(None, now_s=0.0))
        self.camera = gui.add_image(placeholder("no camera image"), label="Camera", format="jpeg")
        self.mask = gui.add_image(placeholder("no lane mask"), label="Lane mask", format="png")
        self.plot = gui.add_uplot(
            (np.zeros(1), np.zeros(1)),
            (
                {"label": "t [s]"},
                {"label": "cross-track [cm]", "stroke": "#1f6feb", "width": 1.5},
            ),
            title="Cross-track error",
            scales={"x": {"time": False}},
            aspect=1.8,
        )
        self._tried_images: dict[str, str | None] = {"camera": None, "mask": None}

    @property
    def selected(self) -> str | None:
        value = self.robot_dropdown.value
        return None if value == NO_ROBOT else value

    def select(self, robot_id: str) -> None:
        if robot_id in self.robot_dropdown.options:
            self.robot_dropdown.value = robot_id  # type: ignore[misc]  # viser's setter

    def _on_action(self, action: RobotAction) -> Callable[[viser.GuiEvent], None]:
        def handler(event: viser.GuiEvent) -> None:
            self.run_action(action, event.client)

        return handler

    def run_action(self, action: RobotAction, client: viser.ClientHandle | None = None) -> str:
        """Send one admin command for the selected robot; the outcome is shown, not raised."""
        robot_id = self.selected
        message = "select a robot first" if robot_id is None else self.command(robot_id, action)
        self.result.content = f"<div style='{BLOCK_STYLE}'>{escape(message)}</div>"
        if client is not None:
            client.add_notification(
                f"{action} {robot_id or ''}".strip(), message, auto_close_seconds=5
            )
        return message

    def refresh(self, view: FleetView, *, now_s: float) -> None:
        ids = view.robot_ids()
        options = tuple(ids) or (NO_ROBOT,)
        if tuple(self.robot_dropdown.options) != options:
            keep = self.robot_dropdown.value if self.robot_dropdown.value in options else options[0]
            self.robot_dropdown.options = options
            self.robot_dropdown.value = keep  # type: ignore[misc]
        robot_id = self.selected
        self.summary.content = (
            robot_summary_html(view, robot_id) if robot_id else "<i>no robot selected</i>"
        )
        images = view.images.get(robot_id) if robot_id else None
        self._refresh_images(images)
        self.images_age.content = images_age_html(images, now_s=now_s)
        series = view.cross_track.get(robot_id) if robot_id else None
        t, d = (
            series.arrays(now_s)
            if series is not None and len(series)
            else (np.zeros(1), np.zeros(1))
        )
        self.plot.data = (t, 100.0 * d)

    def _refresh_images(self, images: CameraImages | None) -> None:
        """Decode only data not tried before; a missing or corrupt image shows a placeholder."""
        for key, handle, data, empty in (
            ("camera", self.camera, images.camera_b64 if images else None, "no camera image"),
            ("mask", self.mask, images.mask_b64 if images else None, "no lane mask"),
        ):
            if data == self._tried_images[key]:
                continue
            self._tried_images[key] = data
            image = decode_jpeg_b64(data)
            handle.image = image if image is not None else placeholder(empty)
