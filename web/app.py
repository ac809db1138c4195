"""The dashboard process: a viser server fed by a ``FleetSync`` of the dispatcher.

One asyncio loop owns the ``FleetView``: the event pump writes it, the render loop
reads it at ``render_hz`` and pushes changes to the shared scene and to each
browser's control panel. viser serves browsers from its own thread; GUI callbacks
come in on viser's worker threads and reach the dispatcher through ``LoopActions``,
which runs each call on the loop.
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

from web.client import DispatcherClient, DispatcherError, DispatcherUnreachable, FleetSync
from web.fleet_view import FleetView
from web.gui import FleetGui
from web.models import RideInfo, RideRequest, RobotAction, RoutePreview
from web.scene import FleetScene
from web.traffic_overlay import TrafficOverlay

log = logging.getLogger(__name__)

RENDER_HZ = 15.0  # [Hz] scene refresh; browsers interpolate nothing, so >= 10 looks smooth
FRAME_TIMEOUT_S = 30.0  # [s] a frame not run by viser's loop by then is reported as stuck
ACTION_TIMEOUT_S = 10.0  # [s] a GUI action waiting longer reports the dispatcher as unreachable
T = TypeVar("T")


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


class LoopActions:
    """``FleetActions`` for GUI threads: each call runs on the dashboard's loop."""

    def __init__(
        self, loop: asyncio.AbstractEventLoop, client: DispatcherClient, view: FleetView
    ) -> None:
        self.loop = loop
        self.client = client
        self.view = view

    def _run(self, coro: Coroutine[Any, Any, T]) -> T:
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

    def create_ride(self, request: RideRequest) -> RideInfo:
        async def create() -> RideInfo:
            ride = await self.client.create_ride(request)
            self.view.load_rides([ride])
            return ride

        return self._run(create())

    def cancel_ride(self, ride_id: str) -> RideInfo:
        async def cancel() -> RideInfo:
            ride = await self.client.cancel_ride(ride_id)
            self.view.load_rides([ride])
            return ride

        return self._run(cancel())

    def command_robot(self, robot_id: str, action: RobotAction) -> None:
        self._run(self.client.command_robot(robot_id, action))

    def preview_route(self, pickup: str, destination: str) -> Future[RoutePreview]:
        """Non-blocking: dropdown callbacks may run on the loop's own thread."""
        return asyncio.run_coroutine_threadsafe(
            self.client.preview_route(pickup, destination), self.loop
        )


class Dashboard:
    """Everything one dashboard process runs; ``serve`` until cancelled.

    The 3D scene is shared by every browser; each browser session gets its own
    control panel (``guis``, by viser client id), built when it connects.
    """

    def __init__(
        self,
        api_url: str,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        staff_token: str | None,
        admin_token: str | None = None,
        render_hz: float = RENDER_HZ,
        snapshot_every_s: float = 10.0,
    ) -> None:
        self.client = DispatcherClient(api_url, token=staff_token, admin_token=admin_token)
        self.view = FleetView()
        self.sync = FleetSync(self.client, self.view, snapshot_every_s=snapshot_every_s)
        self.render_period_s = 1.0 / render_hz
        self.host = host
        self.port = port
        self.is_admin = admin_token is not None
        self.server: viser.ViserServer | None = None
        self.scene: FleetScene | None = None
        self.guis: dict[int, FleetGui] = {}
        self._guis_lock = threading.Lock()
        self._actions: LoopActions | None = None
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
        self._actions = LoopActions(loop, self.client, self.view)
        self.scene = FleetScene(self.server, on_robot_click=self._select_robot)
        self.server.on_client_connect(self._open_session)
        self.server.on_client_disconnect(self._close_session)

    def _open_session(self, client: viser.ClientHandle) -> None:
        """A browser connected (on a viser worker thread): give it its control panel."""
        assert self._actions is not None
        gui = FleetGui(client.gui, self._actions, is_admin=self.is_admin, scene=client.scene)
        with self._guis_lock:
            self.guis[client.client_id] = gui

    def _close_session(self, client: viser.ClientHandle) -> None:
        with self._guis_lock:
            self.guis.pop(client.client_id, None)

    def _select_robot(self, robot_id: str, client_id: int) -> None:
        with self._guis_lock:
            gui = self.guis.get(client_id)
        if gui is not None:
            gui.select_robot(robot_id)

    async def serve(self, ready: asyncio.Event | None = None) -> None:
        """Run the viser server, the dispatcher sync and the render loop until cancelled."""
        self._start_viser(asyncio.get_running_loop())
        sync_task = asyncio.create_task(self.sync.run(), name="fleet-sync")
        self.traffic_task = asyncio.create_task(
            TrafficOverlay(self.client, lambda: self.server, run_on_viser_loop).run()
        )
        if ready is not None:
            ready.set()
        try:
            await self._render_loop()
        finally:
            sync_task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await sync_task
            await self.client.aclose()
            if self.server is not None:
                with contextlib.redirect_stdout(sys.stderr):  # viser says goodbye on stdout
                    self.server.stop()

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
            if hmap is not None and gui.map_revision != self._built_revision:
                gui.rides.set_map(hmap)
                gui.map_revision = self._built_revision
            gui.refresh(self.view, now_s=now_s)


def run_dashboard(
    api_url: str,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    staff_token: str | None,
    admin_token: str | None = None,
) -> None:
    """Serve the dashboard until Ctrl-C."""
    dashboard = Dashboard(
        api_url, host=host, port=port, staff_token=staff_token, admin_token=admin_token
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
