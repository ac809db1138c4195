"""The Rides tab's controls: request a ride, cancel one that is not towing yet, retry
a docking that waits for staff (``web.docking_help``).

Callbacks run on viser's worker threads and reach the dispatcher through the
``FleetActions`` the app provides; every outcome (a 422 or 409 reason included)
is shown under the form and as a notification to the person who clicked.
"""

from __future__ import annotations

from concurrent.futures import CancelledError, Future
from html import escape
from typing import Any, Literal, Protocol

import viser
from pydantic import ValidationError

from protocol.hospital_map import HospitalMap
from protocol.robot import DEFAULT_WHEELCHAIR, WHEELCHAIR_CATALOG, DockSpec
from web.client import DispatcherError
from web.docking_help import DockingHelp
from web.fleet_view import FleetView
from web.models import Priority, RideInfo, RideRequest, RobotAction, RouteLeg, RoutePreview
from web.parts import fits_expander
from web.route import add_route_nodes
from web.status import ride_has_patient
from web.tables import BLOCK_STYLE, short_id

NO_STATION = "(no stations in the map)"
NO_RIDE = "(no ride to cancel)"
PRIORITIES: tuple[Priority, ...] = ("normal", "urgent")
PREVIEW_Z_M = 0.08  # [m] the previewed route floats above the robots' own routes


class FleetActions(Protocol):
    """What the GUI may ask of the dispatcher; each raises ``DispatcherError``."""

    def create_ride(self, request: RideRequest) -> RideInfo: ...

    def cancel_ride(self, ride_id: str) -> RideInfo: ...

    def retry_docking(self, ride_id: str) -> RideInfo: ...

    def command_robot(self, robot_id: str, action: RobotAction) -> None: ...

    def preview_route(self, pickup: str, destination: str) -> Future[RoutePreview]:
        """Non-blocking; the future fails with ``DispatcherError``."""
        ...


def station_choices(hmap: HospitalMap) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(pickup options, destination options). Patients are fetched from pickup
    stations and from destinations (the ride back), and taken to either; the
    map's own kind comes first in each list. Depots and chargers are not offered."""
    pickups = [s.name for s in hmap.stations if s.kind == "pickup"]
    destinations = [s.name for s in hmap.stations if s.kind == "destination"]
    return tuple(pickups + destinations), tuple(destinations + pickups)


def dock_warning(model_name: str, dock: DockSpec) -> str:
    """'' for a chair the robots can dock, else why they cannot (the dispatcher takes
    the ride anyway; it would fail at the pickup with that reason)."""
    model = WHEELCHAIR_CATALOG.get(model_name)
    if model is None or fits_expander(model, dock):
        return ""
    return (
        f"{model.name}: casters {model.caster_spacing_m:.2f} m apart, wider than the "
        f"Expander reaches ({dock.expander_max_span_m:.2f} m); the robot cannot dock it"
    )


def cancellable_rides(view: FleetView) -> dict[str, str]:
    """Dropdown label -> ride id for rides the dispatcher can still cancel (no
    patient on board yet)."""
    return {
        f"{short_id(r.id)} · {r.status} · {r.pickup} → {r.destination}": r.id
        for r in view.active_rides()
        if not ride_has_patient(r.status)
    }


class RidePanel:
    """Built inside the caller's current GUI container. ``scene`` (the session's
    own scene) shows the previewed route to this browser only."""

    def __init__(
        self, gui: viser.GuiApi, actions: FleetActions, *, scene: viser.SceneApi | None = None
    ) -> None:
        self.actions = actions
        self.scene = scene
        self.dock = DockSpec()  # the fleet's docking mechanism (protocol.robot defaults)
        self.hmap: HospitalMap | None = None
        self._preview_key: tuple[str, str] | None = None
        self.preview_nodes: list[Any] = []
        with gui.add_folder("Request ride"):
            self.pickup = gui.add_dropdown("Pickup", (NO_STATION,))
            self.destination = gui.add_dropdown("Destination", (NO_STATION,))
            self.priority = gui.add_dropdown("Priority", PRIORITIES, initial_value="normal")
            self.wheelchair = gui.add_dropdown(
                "Wheelchair", tuple(WHEELCHAIR_CATALOG), initial_value=DEFAULT_WHEELCHAIR
            )
            self.chair_info = gui.add_html("")
            self.route_info = gui.add_html("")
            self.request_button = gui.add_button(
                "Request ride", icon=viser.Icon.SEND, disabled=True
            )
            self.request_result = gui.add_html("")
        with gui.add_folder("Cancel a ride", expand_by_default=False):
            self.cancel_choice = gui.add_dropdown("Ride", (NO_RIDE,))
            self.cancel_button = gui.add_button("Cancel ride", color="red", disabled=True)
            self.cancel_result = gui.add_html("")
        self._cancel_ids: dict[str, str] = {}
        self.docking_help = DockingHelp(gui, actions)

        @self.request_button.on_click
        def _(event: viser.GuiEvent) -> None:
            self.submit_ride(event.client)

        @self.cancel_button.on_click
        def _(event: viser.GuiEvent) -> None:
            self.cancel_selected(event.client)

        # the route is drawn only once the person picks a station (event.client set);
        # the form's first defaults must not paint a route nobody asked about
        self.wheelchair.on_update(lambda _event: self._check_chair())
        self.pickup.on_update(lambda event: self.request_preview(draw=event.client is not None))
        self.destination.on_update(
            lambda event: self.request_preview(draw=event.client is not None)
        )

    def set_map(self, hmap: HospitalMap) -> None:
        self.hmap = hmap
        pickups, destinations = station_choices(hmap)
        for dropdown, options in ((self.pickup, pickups), (self.destination, destinations)):
            dropdown.options = options or (NO_STATION,)
            dropdown.value = dropdown.options[0]  # type: ignore[misc]  # viser's setter
        if len(destinations) > 1 and self.destination.value == self.pickup.value:
            self.destination.value = destinations[1]  # type: ignore[misc]
        self.request_button.disabled = not (pickups and destinations)

    def submit_ride(self, client: viser.ClientHandle | None = None) -> str:
        """Post the form as a ride; returns (and shows) what happened. The button is
        disabled while the request is out, so a double click asks only once."""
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
        self.request_button.disabled = True
        try:
            ride = self.actions.create_ride(request)
        except DispatcherError as exc:
            return self._report(client, False, f"ride refused: {exc.reason}")
        finally:
            self.request_button.disabled = False
        self._show_preview("", [])  # the robot's own route takes over from the preview
        text = f"ride {short_id(ride.id)} {ride.status}: {ride.pickup} → {ride.destination}"
        return self._report(client, True, text)

    def _check_chair(self) -> None:
        warning = dock_warning(self.wheelchair.value, self.dock)
        self.chair_info.content = (
            f"<div style='{BLOCK_STYLE};color:#b26a00'>{escape(warning)}</div>" if warning else ""
        )

    def request_preview(self, *, draw: bool = True) -> None:
        """Ask the dispatcher for the route between the chosen stations; the answer
        is shown (and, with ``draw``, drawn in this session's scene) when it comes.
        An answer older than the latest request is dropped."""
        key = (self.pickup.value, self.destination.value)
        self._preview_key = key
        if NO_STATION in key or key[0] == key[1]:
            self._show_preview("", [])
            return
        future = self.actions.preview_route(*key)
        future.add_done_callback(lambda done: self._preview_done(key, done, draw=draw))

    def _preview_done(
        self, key: tuple[str, str], future: Future[RoutePreview], *, draw: bool
    ) -> None:
        if key != self._preview_key:
            return
        try:
            preview = future.result()
        except DispatcherError as exc:
            self._show_preview(
                f"<span style='color:#c62828'>no route: {escape(exc.reason)}</span>", []
            )
            return
        except CancelledError:
            return
        self._show_preview(f"Route: {escape(preview.summary())}", preview.legs if draw else [])

    def _show_preview(self, html: str, legs: list[RouteLeg]) -> None:
        self.route_info.content = f"<div style='{BLOCK_STYLE}'>{html}</div>" if html else ""
        if self.scene is None:
            return
        for node in self.preview_nodes:
            node.remove()
        self.preview_nodes = add_route_nodes(
            self.scene, "/preview", legs, self.hmap, z_m=PREVIEW_Z_M, width_px=9.0
        )

    def clear_preview(self) -> None:
        """Take this session's previewed route off its scene (the person signed out)."""
        self._preview_key = None
        self._show_preview("", [])

    def cancel_selected(self, client: viser.ClientHandle | None = None) -> str:
        ride_id = self._cancel_ids.get(self.cancel_choice.value)
        if ride_id is None:
            message, ok = "no ride selected", False
        else:
            try:
                ride = self.actions.cancel_ride(ride_id)
            except DispatcherError as exc:
                message, ok = f"ride {short_id(ride_id)} not cancelled: {exc.reason}", False
            else:
                message, ok = f"ride {short_id(ride.id)} {ride.status}", True
        _show(self.cancel_result, ok, message)
        if client is not None:
            client.add_notification("Cancel ride", message, color=_color(ok), auto_close_seconds=6)
        return message

    def _report(self, client: viser.ClientHandle | None, ok: bool, message: str) -> str:
        _show(self.request_result, ok, message)
        if client is not None:
            title = "Ride requested" if ok else "Ride not requested"
            client.add_notification(title, message, color=_color(ok), auto_close_seconds=6)
        return message

    def refresh(self, view: FleetView) -> None:
        self._cancel_ids = cancellable_rides(view)
        options = tuple(self._cancel_ids) or (NO_RIDE,)
        if tuple(self.cancel_choice.options) != options:
            keep = self.cancel_choice.value if self.cancel_choice.value in options else options[0]
            self.cancel_choice.options = options
            self.cancel_choice.value = keep  # type: ignore[misc]
        self.cancel_button.disabled = not self._cancel_ids
        self.docking_help.refresh(view)


def _color(ok: bool) -> Literal["green", "red"]:
    return "green" if ok else "red"


def _show(handle: viser.GuiHtmlHandle, ok: bool, message: str) -> None:
    handle.content = f"<div style='{BLOCK_STYLE};color:{_color(ok)}'>{escape(message)}</div>"
