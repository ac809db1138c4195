"""Start, watch and stop the demo's processes: dispatcher, agents, dashboard.

Each child is a ``towfleet`` subcommand run with this interpreter
(``python -m cli.main ...``) in a session of its own, so a Ctrl-C in the terminal
reaches only the demo, which then stops the children in order: the dashboard and
the agents first (SIGINT), the dispatcher last (SIGINT, uvicorn's graceful
shutdown), so every event the agents sent is stored before the database closes.
Tokens travel in environment variables, never on a command line. The dashboard
gets only a viewer token (the floor is live before anyone signs in); the demo
creates a staff and an admin account, whose passwords (new on every start) the
banner prints, and people sign in on the page.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import signal
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import httpx

from harness.errors import HarnessError
from harness.provisioning import agent_tokens, create_token, create_user, towfleet
from protocol.hospital_map import HospitalMap

STOP_GRACE_S = 15.0  # [s] a child still running this long after SIGINT is killed
Progress = Callable[[str], None]


class DemoError(HarnessError):
    """The demo could not start; the reason names the process and its log."""


@dataclass(frozen=True)
class DemoPlan:
    robots: int
    data_dir: Path
    map_path: Path
    api_port: int = 8000
    dashboard_port: int = 8080
    host: str = "127.0.0.1"
    seed: int = 0
    camera_hz: float = 15.0
    transport: str = "ws"  # ws | mqtt | mixed (every second robot on VDA 5050 over MQTT)
    broker_url: str = "mqtt://127.0.0.1:1883"
    people: int = 0  # walking the shared floor
    obstacles: int = 0  # beds and carts parked on its tapes for minutes
    floor_port: int = 0  # the floor's people and objects served here for the dashboard (0: not)

    def robot_transport(self, k: int) -> str:
        """The k-th robot's link (0-based): mixed puts the odd ones on MQTT."""
        if self.transport == "mixed":
            return "mqtt" if k % 2 else "ws"
        return self.transport

    @property
    def api_url(self) -> str:
        return f"http://{self.host}:{self.api_port}"

    @property
    def dashboard_url(self) -> str:
        return f"http://{self.host}:{self.dashboard_port}"

    @property
    def database_url(self) -> str:
        return f"sqlite:///{(self.data_dir / 'towfleet.db').resolve().as_posix()}"


def robot_ids(count: int) -> list[str]:
    return [f"tow-{k:02d}" for k in range(1, count + 1)]


def start_stations(hmap: HospitalMap, count: int) -> list[str]:
    """Where the robots wake up: the depot, then the chargers, one robot each; the robots
    beyond them ("") on free spots along the lanes (the floor is shared: two robots
    never wake up in one place)."""
    home = [s.name for s in hmap.stations if s.kind == "depot"]
    home += [s.name for s in hmap.stations if s.kind == "charger"]
    return [home[k] if k < len(home) else "" for k in range(count)]


@dataclass
class Child:
    name: str
    process: subprocess.Popen[bytes]
    log_path: Path

    def alive(self) -> bool:
        return self.process.poll() is None

    def last_lines(self, count: int = 6) -> str:
        with contextlib.suppress(OSError):
            lines = self.log_path.read_text(errors="replace").splitlines()
            return "\n".join("    " + line for line in lines[-count:])
        return "    (no log)"


@dataclass(frozen=True)
class DemoAccount:
    """A person's account for signing in on the dashboard."""

    username: str
    role: str
    password: str = field(repr=False)


DEMO_ACCOUNTS = (("nurse", "staff"), ("admin", "admin"))  # (username, role)


@dataclass
class DemoTokens:
    staff: str
    admin: str
    agents: dict[str, str] = field(default_factory=dict)
    accounts: tuple[DemoAccount, ...] = ()
    viewer: str | None = None


def provision_tokens(plan: DemoPlan) -> DemoTokens:
    """A staff, an admin and one agent token per robot, and the demo's accounts
    with fresh passwords. The first call migrates the database, so the others can
    run four at a time."""
    staff = create_token(plan.database_url, "staff")
    admin = create_token(plan.database_url, "admin")
    viewer = create_token(plan.database_url, "viewer")
    accounts = tuple(
        DemoAccount(name, role, secrets.token_urlsafe(12)) for name, role in DEMO_ACCOUNTS
    )
    for account in accounts:
        create_user(plan.database_url, account.username, account.role, account.password)
    agents = agent_tokens(plan.database_url, robot_ids(plan.robots))
    return DemoTokens(staff, admin, agents, accounts, viewer)


class DemoStack:
    def __init__(self, plan: DemoPlan, hmap: HospitalMap, *, progress: Progress) -> None:
        self.plan = plan
        self.hmap = hmap
        self.progress = progress
        self.children: list[Child] = []
        self.logs = plan.data_dir / "logs"

    def _spawn(self, name: str, args: Sequence[str], env: dict[str, str] | None = None) -> Child:
        self.logs.mkdir(parents=True, exist_ok=True)
        log_path = self.logs / f"{name}.log"
        with log_path.open("ab") as log:
            log.write(f"--- {time.strftime('%Y-%m-%d %H:%M:%S')} towfleet {args[0]}\n".encode())
            process = subprocess.Popen(
                towfleet(*args),
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                env={**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})},
                start_new_session=True,
            )
        child = Child(name, process, log_path)
        self.children.append(child)
        return child

    def start(self, tokens: DemoTokens) -> None:
        plan = self.plan
        t0 = time.monotonic()
        dispatcher = self._spawn(
            "dispatcher",
            ["serve", "--host", plan.host, "--port", str(plan.api_port),
             "--database-url", plan.database_url, "--map", str(plan.map_path),
             *(["--mqtt-url", plan.broker_url] if plan.transport != "ws" else [])],
        )  # fmt: skip
        self._wait_http(dispatcher, f"{plan.api_url}/readyz", timeout_s=60)
        self.progress(f"dispatcher ready at {plan.api_url} ({time.monotonic() - t0:.1f} s)")
        feed = (
            ["--floor-feed", f"http://127.0.0.1:{plan.floor_port}/floor"] if plan.floor_port else []
        )
        dashboard = self._spawn(
            "dashboard",
            ["dashboard", "--api-url", plan.api_url, "--host", plan.host,
             "--port", str(plan.dashboard_port), *feed],
            {"TOWFLEET_VIEWER_TOKEN": tokens.viewer} if tokens.viewer else None,
        )  # fmt: skip
        robots = []
        for k, (rid, station) in enumerate(
            zip(robot_ids(plan.robots), start_stations(self.hmap, plan.robots), strict=True)
        ):
            flag = "--mqtt-robot" if plan.robot_transport(k) == "mqtt" else "--robot"
            robots += [flag, f"{rid}@{station}" if station else rid]
            where = f"at {station}" if station else "on a lane"
            self.progress(f"robot {rid} waking up {where} ({plan.robot_transport(k)})")
        mqtt = plan.transport != "ws"
        self._spawn(
            "floor",
            ["floor", *robots, "--dispatcher", plan.api_url,
             *(["--broker", plan.broker_url] if mqtt else []),
             "--map", str(plan.map_path), "--seed", str(plan.seed),
             "--camera-hz", str(plan.camera_hz),
             "--people", str(plan.people), "--obstacles", str(plan.obstacles),
             *(["--publish-floor", str(plan.floor_port)] if plan.floor_port else [])],
            {"TOWFLEET_AGENT_TOKENS": json.dumps(tokens.agents)},
        )  # fmt: skip
        self._wait_http(dashboard, plan.dashboard_url, timeout_s=60)
        self.progress(f"dashboard ready at {plan.dashboard_url}")
        self._wait_robots(tokens.staff, timeout_s=120)
        self.progress(f"{plan.robots} robots connected ({time.monotonic() - t0:.1f} s)")

    def _wait_http(self, child: Child, url: str, *, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self._require_alive(child)
            with contextlib.suppress(httpx.HTTPError):
                if httpx.get(url, timeout=2.0).status_code == 200:
                    return
            time.sleep(0.2)
        raise DemoError(f"{child.name} did not answer at {url} within {timeout_s:.0f} s; "
                        f"see {child.log_path}\n{child.last_lines()}")  # fmt: skip

    def _wait_robots(self, staff_token: str, *, timeout_s: float) -> None:
        want = set(robot_ids(self.plan.robots))
        headers = {"Authorization": f"Bearer {staff_token}"}
        deadline = time.monotonic() + timeout_s
        connected: set[str] = set()
        while time.monotonic() < deadline:
            for child in self.children:
                self._require_alive(child)
            with contextlib.suppress(httpx.HTTPError, ValueError):
                rows = httpx.get(f"{self.plan.api_url}/api/v1/robots", headers=headers).json()
                now = {r["id"] for r in rows if r.get("connected")} & want
                for rid in sorted(now - connected):
                    self.progress(f"agent {rid} connected")
                connected = now
                if connected == want:
                    return
            time.sleep(0.5)
        missing = ", ".join(sorted(want - connected))
        raise DemoError(
            f"robots {missing} did not connect within {timeout_s:.0f} s; see {self.logs}"
        )

    def _require_alive(self, child: Child) -> None:
        if not child.alive():
            raise DemoError(
                f"{child.name} exited with status {child.process.returncode}; "
                f"see {child.log_path}\n{child.last_lines()}"
            )

    def dead_children(self) -> list[Child]:
        return [c for c in self.children if not c.alive()]

    def stop(self) -> None:
        """Dashboard and agents first, the dispatcher last; each gets SIGINT, then
        SIGKILL after ``STOP_GRACE_S``."""
        first = [c for c in self.children if c.name != "dispatcher"]
        last = [c for c in self.children if c.name == "dispatcher"]
        for group in (first, last):
            for child in group:
                if child.alive():
                    with contextlib.suppress(ProcessLookupError):
                        child.process.send_signal(signal.SIGINT)
            for child in group:
                try:
                    child.process.wait(timeout=STOP_GRACE_S)
                except subprocess.TimeoutExpired:
                    self.progress(f"{child.name} did not stop in {STOP_GRACE_S:.0f} s; killing it")
                    child.process.kill()
                    child.process.wait()
