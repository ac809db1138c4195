"""The dashboard process: a viser server fed by a ``FleetSync`` of the dispatcher.

One asyncio loop owns the ``FleetView``: the event pump writes it, the render loop
reads it at ``render_hz`` and pushes changes to the shared scene and to each
browser's control panel. viser serves browsers from its own thread; GUI callbacks
come in on viser's worker threads and reach the dispatcher through ``LoopBackend``,
which runs each call on the loop.

The process holds no credential that changes the fleet: each browser tab signs in
on the page (``web.session``) and its actions carry that person's bearer. The
shared scene reads with a ``viewer`` token when given one (checked at start: a
staff or admin token is refused), else with the bearer of a signed-in person
(nobody signed in: the floor is not live).
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import signal
import sys
import threading
import time
from collections.abc import Callable, Coroutine
from concurrent.futures import Future
from typing import Any, TypeVar

import viser

from web.client import ApiError, DispatcherClient, DispatcherError, DispatcherUnreachable, FleetSync
from web.fleet_view import FleetView
from web.floor_feed import FloorFeed
from web.gui import ClientGui, HandoffWatcher
from web.handoff import offer_handoffs
from web.models import SignedIn
from web.scene import FleetScene
from web.session import IDLE_TIMEOUT_S, ClientSession, SessionActions, SessionEnded
from web.traffic_overlay import TrafficOverlay

log = logging.getLogger(__name__)

RENDER_HZ = 15.0  # [Hz] scene refresh; browsers interpolate nothing, so >= 10 looks smooth
FRAME_TIMEOUT_S = 30.0  # [s] a frame not run by viser's loop by then is reported as stuck
ACTION_TIMEOUT_S = 10.0  # [s] a GUI action waiting longer reports the dispatcher as unreachable
VIEWER_CHECK_RETRY_S = (
    2.0  # [s] the viewer token's role is asked again until the dispatcher answers
)
T = TypeVar("T")


def browser_address(server: viser.ViserServer, client: viser.ClientHandle) -> str | None:
    """The IP address a tab's WebSocket comes from. viser 1.1.1 has no public API for
    a client's connection; its WebSocket server keeps them by client id."""
    websock = getattr(server, "_websock_server", None)
    connection = getattr(websock, "_live_connections", {}).get(client.client_id)
    remote = getattr(connection, "remote_address", None)
    return str(remote[0]) if isinstance(remote, tuple) and remote else None


def run_on_viser_loop(server: viser.ViserServer, frame: Callable[[], T], *, timeout_s: float) -> T:
    """Run ``frame`` on viser's own event loop and wait for it.

    viser queues each scene or GUI update from the calling thread and pokes its
    loop's ``asyncio.Event`` from there too; from any other thread that races the
    browsers' senders waiting on the event ("deque mutated during iteration",
    seen with two browsers), aborting a frame half sent. On viser's loop it cannot.
    The caller blocks meanwhile, so the frame reads a ``FleetView`` nobody writes."""
    done: Future[T] = Future()

    def run() -> None:
        try:
            done.set_result(frame())
        except BaseException as exc:  # re-raised in the caller
            done.set_exception(exc)

    server.get_event_loop().call_soon_threadsafe(run)
    try:
        return done.result(timeout=timeout_s)
    except TimeoutError:
        raise RuntimeError(f"viser's loop did not run the frame within {timeout_s:.0f} s") from None


class LoopBackend:
    """``SessionBackend`` for GUI threads: each dispatcher call runs on the dashboard's
    loop (so the ``FleetView`` is written there only); ``on_ended`` hears of every
    session that ends, before its bearer is revoked."""

    def __init__(
        self,
        loop: asyncio.AbstractEventLoop,
        client: DispatcherClient,
        view: FleetView,
        *,
        on_ended: Callable[[SessionEnded], None],
        own_token: Callable[[], str | None] = lambda: None,
    ) -> None:
        self.loop = loop
        self.client = client
        self.view = view
        self.on_ended = on_ended
        # the dashboard's own (viewer) credential: it forwards browsers' addresses
        # on sign-in and registers and claims OpenID Connect handoffs
        self.own_token = own_token

    def run(self, coro: Coroutine[Any, Any, T]) -> T:
        future = asyncio.run_coroutine_threadsafe(coro, self.loop)
        try:
            return future.result(timeout=ACTION_TIMEOUT_S)
        except TimeoutError:
            future.cancel()
            raise DispatcherUnreachable(
                f"no answer from the dispatcher within {ACTION_TIMEOUT_S:.0f} s"
            ) from None
        except DispatcherError:
            raise
        except Exception as exc:  # a bug must reach the log, not kill the GUI thread
            log.exception("dashboard action failed")
            raise DispatcherError(f"unexpected error: {exc}") from None

    def submit(self, coro: Coroutine[Any, Any, T]) -> Future[T]:
        """Non-blocking: dropdown callbacks may run on the loop's own thread."""
        return asyncio.run_coroutine_threadsafe(coro, self.loop)

    def login(self, username: str, password: str, *, browser_address: str | None) -> SignedIn:
        who: SignedIn = self.run(
            self.client.login(
                username, password, proxy_token=self.own_token(), browser_address=browser_address
            )
        )
        log.info("dashboard: %s signed in (%s)", who.username, who.role)
        return who

    def watch_handoff(self, watcher: HandoffWatcher) -> Future[None] | None:
        """Offer the tab an OpenID Connect sign-in and wait for it (on the loop), until
        the person signed in or the future is cancelled; None without a credential
        of the dashboard's own to register it with."""
        token = self.own_token()
        if token is None:
            return None
        flow = offer_handoffs(self.client, token, watcher)
        return asyncio.run_coroutine_threadsafe(flow, self.loop)

    def logout(self, ended: SessionEnded) -> None:
        self.on_ended(ended)
        log.info("dashboard: %s signed out (%s)", ended.username, ended.reason)
        if ended.reason == "revoked":  # the dispatcher refuses it already
            return
        future = asyncio.run_coroutine_threadsafe(self.client.logout(ended.bearer), self.loop)
        future.add_done_callback(functools.partial(_report_logout, ended.username))

    def actions_for(
        self, bearer: str, *, touch: Callable[[], None], on_revoked: Callable[[str], None]
    ) -> SessionActions:
        return SessionActions(
            self.client,
            bearer,
            run=self.run,
            submit=self.submit,
            touch=touch,
            on_revoked=on_revoked,
            on_ride=lambda ride: self.view.load_rides([ride]),
        )


def _report_logout(username: str, future: Future[None]) -> None:
    """A revoke that failed leaves the bearer valid until its expiry: say so."""
    if future.cancelled():
        return
    if (exc := future.exception()) is not None:
        reason = exc.reason if isinstance(exc, DispatcherError) else repr(exc)
        log.warning("dashboard: the sign-out of %s was not confirmed: %s", username, reason)


class Dashboard:
    """Everything one dashboard process runs; ``serve`` until cancelled.

    The 3D scene is shared by every browser; each browser session gets its own
    panel and sign-in (``guis``, by viser client id), built when it connects.
    """

    def __init__(
        self,
        api_url: str,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        viewer_token: str | None = None,
        idle_timeout_s: float = IDLE_TIMEOUT_S,
        render_hz: float = RENDER_HZ,
        snapshot_every_s: float = 10.0,
        floor_feed_url: str | None = None,
    ) -> None:
        """``floor_feed_url``: a simulator's floor (people, parked objects) to draw too
        (``web.floor_feed``); a real deployment has none."""
        if idle_timeout_s <= 0:
            raise ValueError(f"idle_timeout_s must be positive, got {idle_timeout_s}")
        self.client = DispatcherClient(api_url, token=None)
        self.view = FleetView()
        self.floor_feed = (
            FloorFeed(floor_feed_url, self.view) if floor_feed_url is not None else None
        )
        self.sync = FleetSync(
            self.client, self.view, snapshot_every_s=snapshot_every_s, token_source=self._read_token
        )
        self.render_period_s = 1.0 / render_hz
        self.host = host
        self.port = port
        self.idle_timeout_s = idle_timeout_s
        self.viewer_token = viewer_token
        self.server: viser.ViserServer | None = None
        self.scene: FleetScene | None = None
        self.guis: dict[int, ClientGui] = {}
        self._guis_lock = threading.Lock()
        self._backend: LoopBackend | None = None
        self._built_revision = 0
        self.frames = 0

    @property
    def url(self) -> str:
        port = self.server.get_port() if self.server is not None else self.port
        return f"http://{self.host}:{port}"

    def _start_viser(self, loop: asyncio.AbstractEventLoop) -> None:
        # viser prints its banner on stdout; our stdout is for results, so send it to stderr.
        with contextlib.redirect_stdout(sys.stderr):
            self.server = viser.ViserServer(host=self.host, port=self.port, label="TowFleet")
        self._backend = LoopBackend(
            loop,
            self.client,
            self.view,
            on_ended=self._session_ended,
            own_token=lambda: self.viewer_token,
        )
        self.scene = FleetScene(self.server, on_robot_click=self._select_robot)
        self.server.on_client_connect(self._open_session)
        self.server.on_client_disconnect(self._close_session)

    def _open_session(self, client: viser.ClientHandle) -> None:
        """A browser connected (on a viser worker thread): give it the sign-in form."""
        assert self._backend is not None
        assert self.server is not None
        session = ClientSession(idle_timeout_s=self.idle_timeout_s)
        gui = ClientGui(
            client.gui,
            self._backend,
            session=session,
            scene=client.scene,
            browser_address=browser_address(self.server, client),
        )
        with self._guis_lock:
            self.guis[client.client_id] = gui
        gui.offer_handoff()

    def _close_session(self, client: viser.ClientHandle) -> None:
        """The tab closed or reloaded: its bearer is revoked (a reload signs in anew)."""
        with self._guis_lock:
            gui = self.guis.pop(client.client_id, None)
        if gui is not None:
            gui.end("closed")

    def _read_token(self) -> str | None:
        """The shared scene's read credential: the viewer token, else the
        longest-connected signed-in tab's bearer."""
        if self.viewer_token is not None:
            return self.viewer_token
        with self._guis_lock:
            guis = [self.guis[k] for k in sorted(self.guis)]
        return next((b for g in guis if (b := g.session.bearer) is not None), None)

    def _session_ended(self, ended: SessionEnded) -> None:
        self.sync.drop_token(ended.bearer)

    def _select_robot(self, robot_id: str, client_id: int) -> None:
        with self._guis_lock:
            gui = self.guis.get(client_id)
        if gui is not None:
            gui.select_robot(robot_id)

    async def serve(self, ready: asyncio.Event | None = None) -> None:
        """Run the viser server, the dispatcher sync and the render loop until cancelled."""
        self._start_viser(asyncio.get_running_loop())
        sync_task = asyncio.create_task(self.sync.run(), name="fleet-sync")
        check_task = asyncio.create_task(self._check_viewer_token(), name="viewer-check")
        self.traffic_task = asyncio.create_task(
            TrafficOverlay(self.client, lambda: self.server, run_on_viser_loop).run()
        )
        tasks = [sync_task, check_task]
        if self.floor_feed is not None:
            tasks.append(asyncio.create_task(self.floor_feed.run(), name="floor-feed"))
        if ready is not None:
            ready.set()
        try:
            await self._render_loop()
        finally:
            for task in tasks:
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await task
            await self.client.aclose()
            if self.server is not None:
                with contextlib.redirect_stdout(sys.stderr):  # viser says goodbye on stdout
                    self.server.stop()

    async def _check_viewer_token(self) -> None:
        """Drop a viewer token that is not one (a staff or admin token would let this
        process change the fleet); retried until the dispatcher answers."""
        token = self.viewer_token
        while token is not None:
            try:
                role = await self.client.read_role(token)
            except ApiError as exc:
                role = None
                if exc.status_code == 404:  # a dispatcher older than /auth/me
                    log.warning("dashboard: cannot check the viewer token's role: %s", exc)
                    return
                if exc.status_code != 401:  # a 401: the token is simply not valid
                    await asyncio.sleep(VIEWER_CHECK_RETRY_S)
                    continue
            except DispatcherError:
                await asyncio.sleep(VIEWER_CHECK_RETRY_S)
                continue
            if role == "viewer":
                return
            log.error(
                "dashboard: the viewer token is %s, not a viewer token; not using it "
                "(create one with: towfleet tokens create --role viewer)",
                f"a {role} token" if role else "refused by the dispatcher",
            )
            self.viewer_token = None
            self.sync.drop_token(token)
            return

    async def _render_loop(self) -> None:
        failures: set[str] = set()
        while True:
            started = time.monotonic()
            try:
                assert self.server is not None
                run_on_viser_loop(
                    self.server,
                    functools.partial(self._render_frame, started),
                    timeout_s=FRAME_TIMEOUT_S,
                )
            except Exception as exc:  # one bad frame must not take the dashboard down
                if repr(exc) not in failures:  # log each distinct failure once
                    failures.add(repr(exc))
                    log.exception("dashboard frame failed")
            self.frames += 1
            elapsed = time.monotonic() - started
            await asyncio.sleep(max(0.0, self.render_period_s - elapsed))

    def _render_frame(self, now_s: float) -> None:
        """Rebuild the map if it changed, move the scene, refresh every session's panel."""
        assert self.scene is not None
        hmap = self.view.map
        if hmap is not None and self.view.map_revision != self._built_revision:
            self.scene.build_map(hmap)
            self._built_revision = self.view.map_revision
        self.scene.sync(self.view, now_s=now_s)
        with self._guis_lock:
            guis = list(self.guis.values())
        for gui in guis:
            gui.refresh(self.view, now_s=now_s, hmap=hmap, map_revision=self._built_revision)


def run_dashboard(
    api_url: str,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    viewer_token: str | None = None,
    idle_timeout_s: float = IDLE_TIMEOUT_S,
    floor_feed_url: str | None = None,
) -> None:
    """Serve the dashboard until Ctrl-C."""
    dashboard = Dashboard(
        api_url,
        host=host,
        port=port,
        viewer_token=viewer_token,
        idle_timeout_s=idle_timeout_s,
        floor_feed_url=floor_feed_url,
    )

    async def main() -> None:
        ready = asyncio.Event()
        task = asyncio.create_task(dashboard.serve(ready))
        # explicit handlers: a process started in the background inherits SIGINT
        # ignored, and SIGTERM (docker stop) must shut down as cleanly as Ctrl-C
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, task.cancel)
        await ready.wait()
        print(f"towfleet dashboard: {dashboard.url} (dispatcher {api_url})", file=sys.stderr)
        with contextlib.suppress(asyncio.CancelledError):
            await task

    asyncio.run(main())
