"""A Mosquitto of the benchmark's own, configured as docs/vda5050.md recommends.

``towfleet bench link --transport mqtt --own-broker`` starts ``mosquitto`` from the
PATH on a free loopback port with ``set_tcp_nodelay true`` and stops it afterwards,
so the figure does not depend on how the machine's broker happens to be set up.
Without ``set_tcp_nodelay`` Mosquitto leaves Nagle's algorithm on for its clients'
sockets: a message to the dispatcher waits for the acknowledgement of the one
before, which the dispatcher's kernel delays by up to 40 ms.
"""

from __future__ import annotations

import contextlib
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

CONFIG = """\
listener {port} 127.0.0.1
allow_anonymous true
persistence false
set_tcp_nodelay true
"""
START_TIMEOUT_S = 10.0


class RunningBroker(NamedTuple):
    url: str  # mqtt://127.0.0.1:PORT
    pid: int  # the mosquitto process, for its CPU time


class OwnBrokerError(RuntimeError):
    """Mosquitto is not installed or did not start; the message says which."""


@contextlib.contextmanager
def own_mosquitto() -> Iterator[RunningBroker]:
    """Run a private Mosquitto for the block; yields its ``mqtt://`` URL and process id."""
    binary = shutil.which("mosquitto")
    if binary is None:
        raise OwnBrokerError(
            "--own-broker: mosquitto is not on the PATH (apt-get install mosquitto)"
        )
    with tempfile.TemporaryDirectory(prefix="towfleet-bench-broker-") as tmp:
        port = _free_port()
        config = Path(tmp) / "mosquitto.conf"
        config.write_text(CONFIG.format(port=port))
        log = (Path(tmp) / "mosquitto.log").open("wb")
        proc = subprocess.Popen([binary, "-c", str(config)], stdout=log, stderr=subprocess.STDOUT)
        try:
            _wait_listening(port, proc)
            yield RunningBroker(f"mqtt://127.0.0.1:{port}", proc.pid)
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            log.close()


def _wait_listening(port: int, proc: subprocess.Popen[bytes]) -> None:
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise OwnBrokerError(f"--own-broker: mosquitto exited with {proc.returncode}")
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), 0.2):
            return
        time.sleep(0.05)
    raise OwnBrokerError(f"--own-broker: mosquitto did not listen on {port} in {START_TIMEOUT_S} s")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])
