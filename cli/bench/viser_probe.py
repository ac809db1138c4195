"""A headless viser client: connects like a browser tab and counts what it receives.

The benchmark uses it to measure the bytes a browser gets; tests use it to open a
session (each session gets its own control panel) without a browser.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading

import msgspec
import viser
from websockets.asyncio.client import connect
from websockets.typing import Subprotocol

CAMERA_REPORT = {
    "type": "ViewerCameraMessage",
    "wxyz": (1.0, 0.0, 0.0, 0.0),
    "position": (0.0, 0.0, 10.0),
    "fov": 1.0,
    "near": 0.01,
    "far": 1000.0,
    "image_height": 720,
    "image_width": 1280,
    "look_at": (0.0, 0.0, 0.0),
    "up_direction": (0.0, 0.0, 1.0),
}


class ViserProbe:
    """Runs on its own thread with its own event loop; use as a context manager."""

    def __init__(self, port: int, *, host: str = "127.0.0.1") -> None:
        self.url = f"ws://{host}:{port}"
        self.bytes = 0
        self.messages = 0
        self.connected = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._run()), daemon=True)

    async def _run(self) -> None:
        # viser accepts a client only if it names the server's version as subprotocol
        protocol = Subprotocol(f"viser-v{viser.__version__}")
        async with connect(self.url, subprotocols=[protocol], max_size=None) as ws:
            # viser counts a client as connected once it reports its camera, as a
            # browser does right after loading; only then are sessions opened.
            await ws.send(msgspec.msgpack.encode(CAMERA_REPORT))
            self.connected.set()
            while not self._stop.is_set():
                with contextlib.suppress(TimeoutError):
                    frame = await asyncio.wait_for(ws.recv(), timeout=0.1)
                    self.bytes += len(frame)
                    self.messages += 1

    def __enter__(self) -> ViserProbe:
        self._thread.start()
        if not self.connected.wait(10.0):
            raise TimeoutError(f"no viser server answered at {self.url}")
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5)
