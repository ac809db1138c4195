"""Processes for the end-to-end tests: a dispatcher and agents as real subprocesses.

Everything is on loopback; each process writes its output to a log file in the
test's folder (printed when a test fails). Nothing is mocked: ``towfleet serve``
on SQLite, ``towfleet tokens create``, ``towfleet agent`` against simulated robots.
Most tokens are made in the test's own process (``Fleet.make_tokens``): a process
start per token was a third of a fleet's setup on a loaded machine.
"""

from __future__ import annotations

import asyncio
import math
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import yaml

from server.db.session import Database
from server.security import create_token

REPO = Path(__file__).resolve().parents[2]
TOWFLEET = [sys.executable, "-m", "cli.main"]
LANES = {"a": 3.0, "b": 7.0, "c": 11.0}  # three separate lanes: one robot each
DEPOT_X_M = 3.0  # every lane's depot
# A ride stalled with a patient on board fails after this long (TOWFLEET_STALL_FAIL_S):
# long enough that it visibly stays stalled, short enough to watch it fail.
STALL_FAIL_S = 15.0
MQTT_URL = "mqtt://127.0.0.1:1883"  # the machine's Mosquitto


def e2e_map(*, pickup_x_m: float = 30.0, dest_x_m: float = 15.0) -> dict[str, Any]:
    """Three straight lanes, 4 m apart. Each: depot (x = 3) and charger (x = 5) at the
    west end, facing east; a pickup at x = 30 and a destination at x = 15 (or as given), both
    facing west (a robot comes from the west, tows westward), a tag beside each stop."""
    lanes, stations, tags = [], [], []
    rgb = {"a": [200, 30, 40], "b": [25, 90, 200], "c": [20, 150, 70]}
    color = {"a": "red", "b": "blue", "c": "green"}
    for i, (name, y) in enumerate(LANES.items()):
        lanes.append(
            {
                "id": f"lane-{name}",
                "color": color[name],
                "rgb": rgb[name],
                "path": [[1.0, y], [39.0, y]],
            }
        )
        for station, kind, x, yaw in (
            ("depot", "depot", 3.0, 0.0),
            ("charger", "charger", 5.0, 0.0),
            ("pickup", "pickup", pickup_x_m, math.pi),
            ("dest", "destination", dest_x_m, math.pi),
        ):
            stations.append(
                {
                    "name": f"{station}-{name}",
                    "kind": kind,
                    "lane": f"lane-{name}",
                    "pose": {"x": x, "y": y, "yaw_rad": yaw},
                }
            )
        tags.append({"id": 3 * i + 1, "x": pickup_x_m - 0.9, "y": y + 0.27, "yaw_rad": math.pi})
        tags.append({"id": 3 * i + 2, "x": dest_x_m - 0.9, "y": y + 0.27, "yaw_rad": math.pi})
    return {"format_version": 1, "name": "e2e floor", "floor": {"size_m": [40.0, 14.0]},
            "lanes": lanes, "stations": stations, "fiducials": tags}  # fmt: skip


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def wait_for(
    what: str, check: Callable[[], bool], *, timeout_s: float, poll_s: float = 0.5
) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            if check():
                return
        except httpx.HTTPError:
            pass
        time.sleep(poll_s)
    raise AssertionError(f"timed out after {timeout_s:.0f} s waiting for {what}")


@dataclass
class Fleet:
    folder: Path
    speed: float = 4.0
    port: int = field(default_factory=free_port)
    procs: dict[str, subprocess.Popen[bytes]] = field(default_factory=dict)
    tokens: dict[str, str] = field(default_factory=dict)
    vda_interface: str = "uagv"
    # where ``e2e_map`` puts each lane's stops: a test about the control side, not the
    # drive, shortens its rides (16 and 9 m: half the distance, half the wall time)
    pickup_x_m: float = 30.0
    dest_x_m: float = 15.0

    def __post_init__(self) -> None:
        self.map_path = self.folder / "e2e.yaml"
        floor = e2e_map(pickup_x_m=self.pickup_x_m, dest_x_m=self.dest_x_m)
        self.map_path.write_text(yaml.safe_dump(floor, sort_keys=False))
        self.db_url = f"sqlite:///{self.folder / 'dispatcher.db'}"
        self.env = {**os.environ, "PYTHONPATH": str(REPO), "TOWFLEET_HEARTBEAT_TIMEOUT_S": "5",
                    "TOWFLEET_STALL_REQUEUE_S": "600", "TOWFLEET_STALL_FAIL_S": str(STALL_FAIL_S),
                    "TOWFLEET_ASSIGNMENT_INTERVAL_S": "0.5",
                    "TOWFLEET_DATA_DIR": str(self.folder), "TOWFLEET_ACCESS_LOG": "false"}  # fmt: skip

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def token(self, role: str, robot: str | None = None) -> str:
        args = [*TOWFLEET, "tokens", "create", "--role", role, "--database-url", self.db_url]
        if robot:
            args += ["--robot", robot]
        out = subprocess.run(
            args, env=self.env, cwd=REPO, capture_output=True, text=True, check=True
        )
        return out.stdout.strip().splitlines()[-1].split()[-1]

    def make_tokens(self, *roles: str, robots: tuple[str, ...] = ()) -> None:
        """Tokens for ``roles`` and an agent token per robot id, in this process, into
        ``tokens`` (by role, by robot id); the database is migrated first."""
        db = Database(self.db_url, schema=self.env.get("TOWFLEET_DATABASE_SCHEMA"))
        self.tokens |= asyncio.run(_tokens(db, roles, robots))

    def _spawn(self, name: str, args: list[str]) -> None:
        log = (self.folder / f"{name}.log").open("ab")
        self.procs[name] = subprocess.Popen(
            [*TOWFLEET, *args], env=self.env, cwd=REPO, stdout=log, stderr=subprocess.STDOUT,
            start_new_session=True,
        )  # fmt: skip

    def start_dispatcher(self) -> None:
        self._spawn("dispatcher", ["serve", "--port", str(self.port), "--database-url", self.db_url,
                                   "--map", str(self.map_path)])  # fmt: skip
        # 90 s: at load average ~18 a restarted dispatcher had not begun serving after 30 s
        wait_for("the dispatcher", lambda: httpx.get(f"{self.url}/healthz").status_code == 200,
                 timeout_s=90)  # fmt: skip

    def use_broker(self, interface: str) -> None:
        """Serve VDA 5050 robots too, on the local Mosquitto under topics ``interface/v2/...``."""
        self.vda_interface = interface
        self.env |= {"TOWFLEET_MQTT_URL": MQTT_URL, "TOWFLEET_VDA_INTERFACE": interface}

    def start_agent(self, lane: str, *, transport: str = "ws") -> None:
        robot = f"robot-{lane}"
        if transport == "mqtt":
            link = ["--transport", "mqtt", "--broker", MQTT_URL,
                    "--vda-interface", self.vda_interface]  # fmt: skip
        else:
            link = ["--dispatcher", self.url, "--token", self.tokens[robot]]
        self._spawn(robot, ["agent", *link, "--robot-id", robot, "--map", str(self.map_path),
                            "--start", f"depot-{lane}", "--speed", str(self.speed),
                            "--seed", str(ord(lane)), "--state-hz", "4", "--careful-porters"])  # fmt: skip

    def kill(self, name: str) -> None:
        proc = self.procs.pop(name)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)

    def stop_all(self) -> None:
        for name in list(self.procs):
            proc = self.procs[name]
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
        for name, proc in list(self.procs.items()):
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
            self.procs.pop(name)

    def logs(self) -> str:
        parts = []
        for path in sorted(self.folder.glob("*.log")):
            parts.append(
                f"--- {path.name} (last 40 lines)\n"
                + "\n".join(path.read_text(errors="replace").splitlines()[-40:])
            )
        return "\n".join(parts)

    # -- REST -------------------------------------------------------------------------

    def _headers(self, role: str) -> dict[str, str]:
        return {"Authorization": f"Bearer {self.tokens[role]}"}

    def create_ride(self, pickup: str, destination: str, model: str = "standard-18") -> str:
        """A staff request; the porter names the chair model, as the ride form asks."""
        body = {"pickup": pickup, "destination": destination, "wheelchair_model": model}
        r = httpx.post(
            f"{self.url}/api/v1/rides", json=body, headers=self._headers("staff"), timeout=10
        )
        assert r.status_code == 201, r.text
        return str(r.json()["id"])

    def ride(self, ride_id: str) -> dict[str, Any]:
        r = httpx.get(
            f"{self.url}/api/v1/rides/{ride_id}", headers=self._headers("staff"), timeout=10
        )
        r.raise_for_status()
        return dict(r.json())

    def robots(self) -> dict[str, dict[str, Any]]:
        r = httpx.get(f"{self.url}/api/v1/robots", headers=self._headers("admin"), timeout=10)
        r.raise_for_status()
        return {robot["id"]: robot for robot in r.json()}


async def _tokens(db: Database, roles: tuple[str, ...], robots: tuple[str, ...]) -> dict[str, str]:
    try:
        await db.migrate()
        async with db.write() as session:
            out = {role: (await create_token(session, role=role))[1] for role in roles}
            for robot in robots:
                out[robot] = (await create_token(session, role="agent", robot_id=robot))[1]
        return out
    finally:
        await db.dispose()
