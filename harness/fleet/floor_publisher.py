"""A simulator publishing its floor: ``GET /floor`` answers the newest ``FloorSnapshot``.

Only a simulator knows where people walk and beds stand (a real deployment's
dashboard knows only what its robots report blocks them); for the demo the
simulated floor serves it, and the dashboard, given the URL (``towfleet dashboard
--floor-feed``), polls it (``web.floor_feed``). The server is the standard
library's, on a daemon thread: a handful of reads a second of a few kilobytes.
"""

from __future__ import annotations

import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

from protocol.floor_objects import FloorSnapshot

PATH = "/floor"


class FloorPublisher:
    """Serves the last ``publish``-ed snapshot at ``url`` until ``close``."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0) -> None:
        self._host = host
        self._body = FloorSnapshot(t_s=0.0).model_dump_json().encode()
        self._lock = threading.Lock()
        publisher = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:
                if self.path != PATH:
                    self.send_error(404, f"only {PATH} is served here")
                    return
                body = publisher.body()
                self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, format: str, *args: Any) -> None:
                return  # a read every 0.25 s would flood the agent's log

        self._server = ThreadingHTTPServer((host, port), Handler)
        self._thread = threading.Thread(
            target=self._server.serve_forever, name="floor-publisher", daemon=True
        )
        self._thread.start()

    @property
    def url(self) -> str:
        return f"http://{self._host}:{self._server.server_port}{PATH}"

    def publish(self, snapshot: FloorSnapshot) -> None:
        body = snapshot.model_dump_json().encode()
        with self._lock:
            self._body = body

    def body(self) -> bytes:
        with self._lock:
            return self._body

    def close(self) -> None:
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(timeout=5.0)
