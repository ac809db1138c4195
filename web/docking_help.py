"""The Rides tab's "Docking help": a ride whose robot measured its chair out of reach.

The robot holds at the pickup and reports the chair's offset from the floor marks
(the ride's ``docking_blocked``); the folder appears while any ride waits, shows
that report, and its **Retry docking** button, once someone has moved the chair,
asks the dispatcher to have the robot measure again
(``POST /api/v1/rides/{id}/retry-docking``). The outcome, a 409's reason included,
is shown under the button and as a notification to the person who clicked.
"""

from __future__ import annotations

from html import escape
from typing import Literal, Protocol

import viser

from web.client import DispatcherError
from web.fleet_view import FleetView
from web.models import RideInfo
from web.tables import BLOCK_STYLE, short_id

NO_WAIT = "(no docking waits)"


class RetryDocking(Protocol):
    def retry_docking(self, ride_id: str) -> RideInfo: ...


def waiting_rides(view: FleetView) -> dict[str, RideInfo]:
    """Dropdown label -> ride for rides whose docking waits for staff."""
    return {
        f"{short_id(r.id)} · {r.pickup} · robot {r.robot_id or '?'}": r
        for r in view.active_rides()
        if r.status == "docking" and r.docking_blocked
    }


class DockingHelp:
    """Built inside the caller's current GUI container; hidden while nothing waits."""

    def __init__(self, gui: viser.GuiApi, actions: RetryDocking) -> None:
        self.actions = actions
        self._waiting: dict[str, RideInfo] = {}
        self.folder = gui.add_folder("Docking help")
        with self.folder:
            self.choice = gui.add_dropdown("Ride", (NO_WAIT,))
            self.report = gui.add_html("")
            self.retry_button = gui.add_button(
                "Retry docking", icon=viser.Icon.REFRESH, color="orange", disabled=True
            )
            self.result = gui.add_html("")
        self.folder.visible = False

        @self.retry_button.on_click
        def _(event: viser.GuiEvent) -> None:
            self.retry_selected(event.client)

        self.choice.on_update(lambda _event: self._show_report())

    def refresh(self, view: FleetView) -> None:
        self._waiting = waiting_rides(view)
        options = tuple(self._waiting) or (NO_WAIT,)
        if tuple(self.choice.options) != options:
            keep = self.choice.value if self.choice.value in options else options[0]
            self.choice.options = options
            self.choice.value = keep  # type: ignore[misc]  # viser's setter
        self.retry_button.disabled = not self._waiting
        self.folder.visible = bool(self._waiting) or bool(self.result.content)
        self._show_report()

    def _show_report(self) -> None:
        ride = self._waiting.get(self.choice.value)
        text = "" if ride is None else ride.docking_blocked or ""
        self.report.content = (
            f"<div style='{BLOCK_STYLE};color:#b26a00'>{escape(text)}</div>" if text else ""
        )

    def retry_selected(self, client: viser.ClientHandle | None = None) -> str:
        """Ask for the retry of the chosen ride; returns (and shows) what happened."""
        ride = self._waiting.get(self.choice.value)
        if ride is None:
            message, ok = "no docking waits for staff", False
        else:
            self.retry_button.disabled = True  # one click, one retry
            try:
                answer = self.actions.retry_docking(ride.id)
            except DispatcherError as exc:
                message, ok = f"ride {short_id(ride.id)} not retried: {exc.reason}", False
                self.retry_button.disabled = False
            else:
                message, ok = (
                    f"ride {short_id(answer.id)}: the robot measures the chair again",
                    True,
                )
        color: Literal["green", "red"] = "green" if ok else "red"
        self.result.content = f"<div style='{BLOCK_STYLE};color:{color}'>{escape(message)}</div>"
        if client is not None:
            client.add_notification("Retry docking", message, color=color, auto_close_seconds=6)
        return message
