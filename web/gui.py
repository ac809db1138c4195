"""The dashboard's control panel: a one-line summary, then three tabs — the fleet
table, rides (request / cancel and the ride table), and the robot detail panel.

The app builds one panel per browser session (``ClientHandle.gui``), so two
people filling in the ride form, or looking at different robots, do not move
each other's controls; the 3D scene is shared. Tables redraw at 2 Hz.
"""

from __future__ import annotations

from datetime import UTC, datetime

import viser

from web.client import DispatcherError
from web.fleet_view import FleetView
from web.models import RobotAction
from web.ride_panel import FleetActions, RidePanel
from web.robot_panel import RobotPanel
from web.tables import fleet_table_html, rides_table_html, summary_html

TABLE_REFRESH_S = 0.5  # [s] tables and the detail panel refresh at 2 Hz

__all__ = ["TABLE_REFRESH_S", "FleetActions", "FleetGui"]


class FleetGui:
    def __init__(
        self,
        gui: viser.GuiApi,
        actions: FleetActions,
        *,
        is_admin: bool,
        scene: viser.SceneApi | None = None,
    ) -> None:
        self.actions = actions
        self.map_revision = 0  # of the map the ride form offers
        gui.configure_theme(
            control_width="large", show_share_button=False, brand_color=(31, 111, 235)
        )
        # Docked, not floating over the 3D view: software WebGL pays for every pixel
        # of the canvas each frame, and a docked panel takes its 384 px off the
        # canvas instead of covering part of the floor (web/scene.py fits the camera).
        gui.main_panel.dock_right()
        self.summary = gui.add_html(summary_html(FleetView()))
        tabs = gui.add_tab_group()
        with tabs.add_tab("Fleet", icon=viser.Icon.ROBOT):
            self.fleet_table = gui.add_html("")
        with tabs.add_tab("Rides", icon=viser.Icon.WHEELCHAIR):
            self.rides = RidePanel(gui, actions, scene=scene)
            self.rides_table = gui.add_html("")
        with tabs.add_tab("Robot", icon=viser.Icon.INFO_CIRCLE):
            self.robot_panel = RobotPanel(gui, command=self._command, is_admin=is_admin)
        self._last_refresh_s = -float("inf")

    def select_robot(self, robot_id: str) -> None:
        """Show this robot in the detail panel (a click on it in the 3D view)."""
        self.robot_panel.select(robot_id)

    def _command(self, robot_id: str, action: RobotAction) -> str:
        try:
            self.actions.command_robot(robot_id, action)
        except DispatcherError as exc:
            return f"{action} {robot_id} refused: {exc.reason}"
        return f"{action} sent to {robot_id}"

    def refresh(self, view: FleetView, *, now_s: float, now: datetime | None = None) -> bool:
        """Redraw tables and panels at most every ``TABLE_REFRESH_S``; True if redrawn."""
        if now_s - self._last_refresh_s < TABLE_REFRESH_S:
            return False
        self._last_refresh_s = now_s
        now = now or datetime.now(UTC)
        self.summary.content = summary_html(view)
        self.fleet_table.content = fleet_table_html(view, selected=self.robot_panel.selected)
        self.rides_table.content = rides_table_html(view, now=now)
        self.rides.refresh(view)
        self.robot_panel.refresh(view, now_s=now_s)
        return True
