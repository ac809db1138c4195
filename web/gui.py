"""The dashboard's control panel: fleet and ride tables, the ride request form and
the robot detail panel.

GUI callbacks run on viser's worker threads; they reach the dispatcher through a
``FleetActions`` object (the app bridges it onto its asyncio loop) and show every
outcome, a 422 reason included, in the panel and as a notification, never raising.
"""

from __future__ import annotations

from collections.abc import Callable
from datetime import UTC, datetime
from html import escape
from typing import Literal, Protocol

import viser
from pydantic import ValidationError

from protocol.hospital_map import HospitalMap
from protocol.robot import DEFAULT_WHEELCHAIR, WHEELCHAIR_CATALOG
from web.client import DispatcherError
from web.fleet_view import FleetView
from web.models import Priority, RideInfo, RideRequest, RobotAction
from web.robot_panel import RobotPanel
from web.tables import BLOCK_STYLE, fleet_table_html, rides_table_html, short_id, summary_html

TABLE_REFRESH_S = 0.5  # [s] tables and the detail panel refresh at 2 Hz
NO_STATION = "(no stations in the map)"
PRIORITIES: tuple[Priority, ...] = ("normal", "urgent")


class FleetActions(Protocol):
    """What the GUI may ask of the dispatcher; both raise ``DispatcherError``."""

    def create_ride(self, request: RideRequest) -> RideInfo: ...

    def command_robot(self, robot_id: str, action: RobotAction) -> None: ...


def station_choices(hmap: HospitalMap) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(pickup options, destination options). Patients are fetched from pickup
    stations and from destinations (the ride back), and taken to either; the
    map's own kind comes first in each list. Depots and chargers are not offered."""
    pickups = [s.name for s in hmap.stations if s.kind == "pickup"]
    destinations = [s.name for s in hmap.stations if s.kind == "destination"]
    return tuple(pickups + destinations), tuple(destinations + pickups)


class FleetGui:
    def __init__(self, server: viser.ViserServer, actions: FleetActions, *, is_admin: bool) -> None:
        self.actions = actions
        gui = server.gui
        gui.configure_theme(
            control_width="large", show_share_button=False, brand_color=(31, 111, 235)
        )
        self.summary = gui.add_html(summary_html(FleetView()))
        tabs = gui.add_tab_group()
        with tabs.add_tab("Fleet", icon=viser.Icon.ROBOT):
            self.fleet_table = gui.add_html("")
        with tabs.add_tab("Rides", icon=viser.Icon.WHEELCHAIR):
            with gui.add_folder("Request ride"):
                self.pickup = gui.add_dropdown("Pickup", (NO_STATION,))
                self.destination = gui.add_dropdown("Destination", (NO_STATION,))
                self.priority = gui.add_dropdown("Priority", PRIORITIES, initial_value="normal")
                self.wheelchair = gui.add_dropdown(
                    "Wheelchair", tuple(WHEELCHAIR_CATALOG), initial_value=DEFAULT_WHEELCHAIR
                )
                self.request_button = gui.add_button(
                    "Request ride", icon=viser.Icon.SEND, disabled=True
                )
                self.request_result = gui.add_html("")
            self.rides_table = gui.add_html("")
        with tabs.add_tab("Robot", icon=viser.Icon.INFO_CIRCLE):
            self.robot_panel = RobotPanel(gui, command=self._command if is_admin else None)

        @self.request_button.on_click
        def _(event: viser.GuiEvent) -> None:
            self.submit_ride(event.client)

        self._last_refresh_s = -float("inf")

    def set_map(self, hmap: HospitalMap) -> None:
        pickups, destinations = station_choices(hmap)
        for dropdown, options in ((self.pickup, pickups), (self.destination, destinations)):
            dropdown.options = options or (NO_STATION,)
            dropdown.value = dropdown.options[0]  # type: ignore[misc]  # viser's setter
        if len(destinations) > 1 and self.destination.value == self.pickup.value:
            self.destination.value = destinations[1]  # type: ignore[misc]
        self.request_button.disabled = not (pickups and destinations)

    def select_robot(self, robot_id: str) -> None:
        self.robot_panel.select(robot_id)

    def submit_ride(self, client: viser.ClientHandle | None = None) -> str:
        """Post the form as a ride; returns (and shows) what happened."""
        try:
            request = RideRequest(
                pickup=self.pickup.value,
                destination=self.destination.value,
                priority=self.priority.value,  # type: ignore[arg-type]
                wheelchair_model=self.wheelchair.value,
            )
        except ValidationError as exc:
            return self._report(client, False, f"invalid form: {exc.errors()[0]['msg']}")
        if NO_STATION in (request.pickup, request.destination):
            return self._report(client, False, "the map has no stations to ride between")
        try:
            ride = self.actions.create_ride(request)
        except DispatcherError as exc:
            return self._report(client, False, f"ride refused: {exc.reason}")
        return self._report(
            client,
            True,
            f"ride {short_id(ride.id)} {ride.status}: {ride.pickup} → {ride.destination}",
        )

    def _report(self, client: viser.ClientHandle | None, ok: bool, message: str) -> str:
        color: Literal["green", "red"] = "green" if ok else "red"
        self.request_result.content = (
            f"<div style='{BLOCK_STYLE};color:{color}'>{escape(message)}</div>"
        )
        if client is not None:
            title = "Ride requested" if ok else "Ride not requested"
            client.add_notification(title, message, color=color, auto_close_seconds=6)
        return message

    def _command(self, robot_id: str, action: RobotAction) -> str:
        try:
            self.actions.command_robot(robot_id, action)
        except DispatcherError as exc:
            return f"{action} {robot_id} refused: {exc.reason}"
        return f"{action} sent to {robot_id}"

    def refresh(self, view: FleetView, *, now_s: float, now: datetime | None = None) -> bool:
        """Redraw tables and the detail panel at most every ``TABLE_REFRESH_S``."""
        if now_s - self._last_refresh_s < TABLE_REFRESH_S:
            return False
        self._last_refresh_s = now_s
        now = now or datetime.now(UTC)
        self.summary.content = summary_html(view)
        self.fleet_table.content = fleet_table_html(view, selected=self.robot_panel.selected)
        self.rides_table.content = rides_table_html(view, now=now)
        self.robot_panel.refresh(view, now_s=now_s)
        return True


def on_robot_click(gui: Callable[[], FleetGui | None]) -> Callable[[str], None]:
    """A scene click handler that selects the robot in the detail panel."""

    def handler(robot_id: str) -> None:
        target = gui()
        if target is not None:
            target.select_robot(robot_id)

    return handler
