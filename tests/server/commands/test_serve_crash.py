"""kill -9 the dispatcher mid-ride and restart it: no ride lost or duplicated, the ride goes on.

``towfleet serve`` runs as a real subprocess; the simulated agent (real link
client) keeps its order and reconnects by itself.
"""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest
from server_kit import FAST_CLIENT, DatabaseTarget, free_port, make_tokens

from harness.scripted_robot import Script, ScriptedRobot
from protocol.agent_link import Pose
from robot_agent.link_client import AgentLinkClient

pytestmark = pytest.mark.e2e  # a dispatcher subprocess killed mid-ride

REPO = Path(__file__).resolve().parents[3]
WARD = REPO / "tests" / "server" / "maps" / "ward.yaml"


@contextmanager
def serve(target: DatabaseTarget, port: int) -> Iterator[subprocess.Popen[bytes]]:
    env = {
        **os.environ,
        "TOWFLEET_DATABASE_URL": target.url,
        "TOWFLEET_HEARTBEAT_TIMEOUT_S": "2",
        "TOWFLEET_ASSIGNMENT_INTERVAL_S": "0.2",
        "TOWFLEET_ACCESS_LOG": "false",
        "TOWFLEET_LOG_LEVEL": "warning",
    }
    if target.schema:
        env["TOWFLEET_DATABASE_SCHEMA"] = target.schema
    cmd = [sys.executable, "-m", "cli.main", "serve", "--port", str(port), "--map", str(WARD)]
    proc = subprocess.Popen(cmd, env=env, cwd=REPO, stderr=subprocess.PIPE)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(10)


async def ready(url: str, proc: subprocess.Popen[bytes]) -> None:
    async with httpx.AsyncClient() as client:
        for _ in range(600):
            assert proc.poll() is None, (proc.stderr.read() if proc.stderr else b"").decode()
            try:
                if (await client.get(f"{url}/readyz")).status_code == 200:
                    return
            except httpx.HTTPError:
                pass
            await asyncio.sleep(0.1)
    raise AssertionError("dispatcher not ready in 60 s")


async def until(check, timeout_s: float = 20.0) -> None:  # type: ignore[no-untyped-def]
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    while not await check():
        assert loop.time() < deadline, "timed out"
        await asyncio.sleep(0.05)


async def test_kill_9_mid_ride_loses_and_duplicates_nothing(database: DatabaseTarget) -> None:
    tokens = await make_tokens(database, ["tow-1"])
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    staff = {"Authorization": f"Bearer {tokens['staff']}"}
    first = {"pickup": "Lobby", "destination": "Ward A"}
    keyed = {**staff, "Idempotency-Key": "ward-a-bed-4"}
    # From x=2 the order is Lobby (dock) -> transfer -> Ward A; hold at the transfer.
    start = Pose(x_m=2.0, y_m=2.0, yaw_rad=0.0)
    agent = ScriptedRobot("tow-1", start, script=Script(hold_at=1, step_s=0.02))
    client = AgentLinkClient(url, "tow-1", tokens["tow-1"], agent, settings=FAST_CLIENT)
    agent.client = client
    http = httpx.AsyncClient(base_url=url, timeout=10.0)
    link: asyncio.Task[None] | None = None
    try:
        with serve(database, port) as proc:
            await ready(url, proc)
            link = asyncio.create_task(client.run())
            ride = (await http.post("/api/v1/rides", json=first, headers=keyed)).json()
            later = [
                (await http.post("/api/v1/rides", json=body, headers=staff)).json()["id"]
                for body in (
                    {"pickup": "Depot", "destination": "Radiology"},
                    {"pickup": "Lobby", "destination": "Cardiology"},
                )
            ]

            async def towing() -> bool:
                r = await http.get(f"/api/v1/rides/{ride['id']}", headers=staff)
                return r.json()["status"] == "towing" and agent.holding

            await until(towing)
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(10)

        async def link_down() -> bool:
            return not client.connected

        await until(link_down)
        with serve(database, port) as proc:
            await ready(url, proc)
            retry = await http.post("/api/v1/rides", json=first, headers=keyed)
            assert retry.status_code == 201 and retry.json()["id"] == ride["id"]
            await client.wait_connected(10.0)
            agent.release()

            async def all_done() -> bool:
                page = (await http.get("/api/v1/rides", headers=staff)).json()["items"]
                return len(page) == 3 and {r["status"] for r in page} == {"completed"}

            await until(all_done, timeout_s=30.0)
            page = (await http.get("/api/v1/rides", headers=staff)).json()["items"]
            assert sorted(r["id"] for r in page) == sorted([ride["id"], *later])
            history = (await http.get(f"/api/v1/rides/{ride['id']}", headers=staff)).json()
            steps = [e["to_status"] for e in history["events"]]
            assert steps[:5] == ["queued", "assigned", "to_pickup", "docking", "towing"]
            assert steps[-2:] == ["undocking", "completed"]
            assert steps.count("completed") == 1 and steps.count("assigned") == 1
            assert set(steps[5:-2]) <= {"stalled", "towing"}
            # the first order survived the crash; no re-send (a return home may follow)
            assert len([o for o in agent.orders if o.order_id.startswith("ride-")]) == 3
    finally:
        await client.close()
        if link is not None:
            await asyncio.wait_for(link, 5.0)
        await http.aclose()
