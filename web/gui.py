"""Each browser tab's control panel: a one-line summary and the sign-in form; once
a person signs in, three tabs — the fleet table, rides (request / cancel and the
ride table), and the robot detail panel — acting with that person's own bearer.

The app builds one ``ClientGui`` per browser session (``ClientHandle.gui``), so two
people filling in the ride form, or looking at different robots, do not move
each other's controls, and one person signing in gives no other tab any control;
the 3D scene is shared. Tables redraw at 2 Hz.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from datetime import UTC, datetime
from typing import Protocol

import viser

from protocol.hospital_map import HospitalMap
from web.client import ApiError, DispatcherError
from web.fleet_view import FleetView
from web.models import Handoff, RobotAction, SignedIn
from web.ride_panel import FleetActions, RidePanel
from web.robot_panel import RobotPanel
from web.session import ClientSession, EndReason, SessionEnded, end_message
from web.sign_in import SignInPanel, error_html
from web.tables import fleet_table_html, rides_table_html, summary_html

TABLE_REFRESH_S = 0.5  # [s] tables and the detail panel refresh at 2 Hz

__all__ = [
    "TABLE_REFRESH_S",
    "ClientGui",
    "FleetActions",
    "FleetGui",
    "HandoffWatcher",
    "SessionBackend",
]


def style_panel(gui: viser.GuiApi) -> None:
    gui.configure_theme(control_width="large", show_share_button=False, brand_color=(31, 111, 235))
    # Docked, not floating over the 3D view: software WebGL pays for every pixel
    # of the canvas each frame, and a docked panel takes its 384 px off the
    # canvas instead of covering part of the floor (web/scene.py fits the camera).
    gui.main_panel.dock_right()


class FleetGui:
    """The controls of one signed-in person, built inside the caller's current GUI
    container; ``remove`` takes them all off the page."""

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
        self.tabs = gui.add_tab_group()
        with self.tabs.add_tab("Fleet", icon=viser.Icon.ROBOT):
            self.fleet_table = gui.add_html("")
        with self.tabs.add_tab("Rides", icon=viser.Icon.WHEELCHAIR):
            self.rides = RidePanel(gui, actions, scene=scene)
            self.rides_table = gui.add_html("")
        with self.tabs.add_tab("Robot", icon=viser.Icon.INFO_CIRCLE):
            self.robot_panel = RobotPanel(gui, command=self._command, is_admin=is_admin)
        self._last_refresh_s = -float("inf")

    def remove(self) -> None:
        self.rides.clear_preview()
        self.tabs.remove()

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
        self.fleet_table.content = fleet_table_html(
            view, selected=self.robot_panel.selected, now=now
        )
        self.rides_table.content = rides_table_html(view, now=now)
        self.rides.refresh(view)
        self.robot_panel.refresh(view, now_s=now_s)
        return True


class HandoffWatcher(Protocol):
    """A tab waiting for its OpenID Connect sign-in (called on worker threads)."""

    def offer(self, handoff: Handoff) -> None: ...

    def signed_in_elsewhere(self, who: SignedIn) -> None: ...

    def refused(self, reason: str) -> None: ...


class SessionBackend(Protocol):
    """What a tab's sign-in needs of the dashboard; each call may raise ``DispatcherError``."""

    def login(self, username: str, password: str, *, browser_address: str | None) -> SignedIn: ...

    def watch_handoff(self, watcher: HandoffWatcher) -> Future[None] | None:
        """Offer an OpenID Connect sign-in until it gives a session (None: none to offer)."""
        ...

    def logout(self, ended: SessionEnded) -> None:
        """Revoke the bearer; must not block (it is called on viser's loop too)."""
        ...

    def actions_for(
        self, bearer: str, *, touch: Callable[[], None], on_revoked: Callable[[str], None]
    ) -> FleetActions: ...


def sign_in_refusal(exc: DispatcherError) -> str:
    """What the form says: the dispatcher's reason, and how long a lock lasts."""
    if isinstance(exc, ApiError) and exc.status_code == 401:
        return "wrong username or password"
    if isinstance(exc, ApiError) and exc.status_code == 429:
        wait = f"; try again in {exc.retry_after_s:.0f} s" if exc.retry_after_s else ""
        return f"sign-in locked: {exc.detail}{wait}"
    return f"cannot sign in: {exc.reason}"


class ClientGui:
    """One browser tab: the summary, the sign-in form, and the signed-in person's
    ``FleetGui``. Sign-in and sign-out run on viser's worker threads, ``refresh``
    on viser's loop; ``_lock`` keeps them from building and drawing at once."""

    def __init__(
        self,
        gui: viser.GuiApi,
        backend: SessionBackend,
        *,
        session: ClientSession,
        scene: viser.SceneApi | None = None,
        clock: Callable[[], float] = time.monotonic,
        browser_address: str | None = None,
    ) -> None:
        self.gui = gui
        self.browser_address = browser_address  # forwarded on sign-in, limited per browser
        self._handoff: Future[None] | None = None
        self.backend = backend
        self.session = session
        self.scene = scene
        self.clock = clock
        self.controls: FleetGui | None = None
        self.closed = False  # the tab is gone: a sign-in finishing now is undone
        self._refused_bearer: str | None = None  # a 401 seen; ended on the next frame
        self._lock = threading.RLock()
        style_panel(gui)
        self.summary = gui.add_html(summary_html(FleetView()))
        self.sign_in = SignInPanel(gui, sign_in=self._sign_in, sign_out=self.sign_out)
        self._last_summary_s = -float("inf")

    @property
    def signed_in(self) -> SignedIn | None:
        return self.session.signed_in

    def _sign_in(self, username: str, password: str) -> str | None:
        try:
            who = self.backend.login(username, password, browser_address=self.browser_address)
        except DispatcherError as exc:
            return sign_in_refusal(exc)
        self._start(who)
        return None

    def offer_handoff(self) -> None:
        """Offer the OpenID Connect link (when the dispatcher has a provider), replacing
        any offer before; called when the tab opens and after each sign-out."""
        self._stop_handoff()
        self._handoff = self.backend.watch_handoff(self)

    def _stop_handoff(self) -> None:
        if self._handoff is not None:
            self._handoff.cancel()
            self._handoff = None

    def offer(self, handoff: Handoff) -> None:
        with self._lock:
            if self.session.signed_in is None and not self.closed:
                self.sign_in.show_provider_link(handoff.provider_name, handoff.login_url)

    def signed_in_elsewhere(self, who: SignedIn) -> None:
        self._handoff = None  # finished: this call is its last step
        self._start(who)

    def refused(self, reason: str) -> None:
        self.sign_in.error.content = error_html(reason)

    def _start(self, who: SignedIn) -> None:
        """Sign the tab in as ``who`` (by password or through the provider)."""
        if self._handoff is not None and not self._handoff.done():
            self._stop_handoff()  # signed in by password: the link goes
        with self._lock:
            if (previous := self.session.start(who, now_s=self.clock())) is not None:
                self.backend.logout(previous)
            if self.closed:  # closed while the dispatcher answered: revoke at once
                self.end("closed")
                return
            self._drop_controls()
            actions = self.backend.actions_for(
                who.access_token, touch=self._touch, on_revoked=self._revoked
            )
            self.controls = FleetGui(self.gui, actions, is_admin=who.is_admin, scene=self.scene)
            self.sign_in.show_signed_in(who)

    def _touch(self) -> None:
        self.session.touch(now_s=self.clock())

    def _revoked(self, bearer: str) -> None:
        # not here: the panel whose call got the 401 still writes its outcome to its
        # handles, which ending the session would have removed under it
        self._refused_bearer = bearer

    def sign_out(self) -> None:
        self.end("signed out")

    def end(self, reason: EndReason, *, bearer: str | None = None) -> bool:
        """End the session (revoking its bearer) and drop the controls; False if
        nobody (or, with ``bearer``, not that bearer) was signed in."""
        with self._lock:
            self.closed = self.closed or reason == "closed"
            if self.closed:
                self._stop_handoff()
            ended = self.session.end(reason, bearer=bearer)
            if ended is None:
                return False
            if reason == "closed":  # nobody to redraw for: the tab is gone
                self.controls = None
            else:
                self._drop_controls()
                self.sign_in.show_signed_out(
                    end_message(reason, idle_timeout_s=self.session.idle_timeout_s)
                )
        self.backend.logout(ended)
        if not self.closed:
            self.offer_handoff()  # the next person at a shared desk
        return True

    def _drop_controls(self) -> None:
        if self.controls is not None:
            self.controls.remove()
            self.controls = None

    def select_robot(self, robot_id: str) -> None:
        with self._lock:
            if self.controls is not None:
                self.controls.select_robot(robot_id)

    def refresh(
        self, view: FleetView, *, now_s: float, hmap: HospitalMap | None, map_revision: int
    ) -> None:
        """Time the session out if due, then redraw the summary and the controls.
        Skipped while a sign-in or sign-out on another thread is building them."""
        if not self._lock.acquire(blocking=False):
            return
        try:
            if (refused := self._refused_bearer) is not None:
                self._refused_bearer = None
                self.end("revoked", bearer=refused)
            if (reason := self.session.due_end(now_s=self.clock())) is not None:
                self.end(reason)
            if now_s - self._last_summary_s >= TABLE_REFRESH_S:
                self._last_summary_s = now_s
                self.summary.content = summary_html(view)
            controls = self.controls
            if controls is None:
                return
            if hmap is not None and controls.map_revision != map_revision:
                controls.rides.set_map(hmap)
                controls.map_revision = map_revision
            controls.refresh(view, now_s=now_s)
        finally:
            self._lock.release()
