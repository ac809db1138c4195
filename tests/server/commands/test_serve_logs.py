"""``towfleet serve`` with its access log on: no token or password reaches its output.

A real ``towfleet serve`` process; a flow that puts tokens in headers, in query
strings, in refused and in accepted WebSockets, and signs a person in and out
(a wrong password too); then everything it printed is searched for every token's
secret and both passwords.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from server_kit import DatabaseTarget, free_port, make_tokens
from websockets.asyncio.client import connect
from websockets.exceptions import InvalidStatus
from websockets.typing import Origin

from server.accounts import create_user

pytestmark = pytest.mark.slow  # a serve process: about 3 s to import and migrate

WARD = Path(__file__).resolve().parents[1] / "maps" / "ward.yaml"
BOOTSTRAP = "bootstrap-admin-" + "b" * 24
GUESS = "tft_000000000000_" + "g" * 43
PASSWORD = "alice's own passphrase"
WRONG_PASSWORD = "alice's wrong passphrase"


async def _add_alice(target: DatabaseTarget) -> None:
    db = target.database()
    try:
        async with db.write() as session:
            await create_user(session, "alice", role="staff", password=PASSWORD)
    finally:
        await db.dispose()


@contextlib.contextmanager
def _serve(db_url: str, port: int, log: Path) -> Iterator[subprocess.Popen[bytes]]:
    env = {
        **os.environ,
        "TOWFLEET_DATABASE_URL": db_url,
        "TOWFLEET_MAP": str(WARD),
        "TOWFLEET_ACCESS_LOG": "true",
        "TOWFLEET_LOG_LEVEL": "debug",
        "TOWFLEET_BOOTSTRAP_ADMIN_TOKEN": BOOTSTRAP,
    }
    with log.open("wb") as out:
        command = [sys.executable, "-m", "cli.main", "serve", "--port", str(port)]
        proc = subprocess.Popen(command, env=env, stdout=out, stderr=subprocess.STDOUT)
        try:
            yield proc
        finally:
            proc.terminate()
            proc.wait(15)


async def _sign_in_and_out(http: httpx.AsyncClient) -> str:
    """Alice's session bearer, after a wrong password; used in a header and a query."""
    login = "/api/v1/auth/login"
    wrong = await http.post(login, json={"username": "alice", "password": WRONG_PASSWORD})
    assert wrong.status_code == 401
    signed = await http.post(login, json={"username": "alice", "password": PASSWORD})
    assert signed.status_code == 200
    session = str(signed.json()["access_token"])
    mine = {"Authorization": f"Bearer {session}"}
    assert (await http.get(f"/api/v1/rides?token={session}", headers=mine)).is_success
    assert (await http.post("/api/v1/auth/logout", headers=mine)).status_code == 204
    return session


async def _flow(base: str, tokens: dict[str, str]) -> None:
    staff = {"Authorization": f"Bearer {tokens['staff']}"}
    async with httpx.AsyncClient(base_url=base, timeout=10.0) as http:
        for _ in range(300):  # until it serves: a loaded machine imports slowly
            with contextlib.suppress(httpx.TransportError):
                if (await http.get("/readyz")).status_code == 200:
                    break
            await asyncio.sleep(0.1)
        tokens["alice"] = await _sign_in_and_out(http)
        ride = {"pickup": "Lobby", "destination": "Ward A"}
        assert (await http.post("/api/v1/rides", json=ride, headers=staff)).status_code == 201
        assert (await http.get(f"/api/v1/rides?token={tokens['staff']}", headers=staff)).is_success
        guessed = await http.get("/api/v1/robots", headers={"Authorization": f"Bearer {GUESS}"})
        assert guessed.status_code == 401
        metrics = await http.get("/metrics", headers={"Authorization": f"Bearer {BOOTSTRAP}"})
        assert metrics.status_code == 200
    ws = base.replace("http://", "ws://")
    async with connect(f"{ws}/api/v1/events?token={tokens['staff']}", proxy=None) as events:
        await events.send("hello")
    # At debug level the WebSocket library logs every handshake header.
    async with connect(f"{ws}/api/v1/events", additional_headers=staff, proxy=None):
        pass
    refused = [
        (f"{ws}/api/v1/events?token={tokens['staff']}&since={'9' * 5000}", None),
        (f"{ws}/api/v1/events?token={tokens['admin']}", Origin("https://evil.example")),
    ]
    for url, origin in refused:
        with pytest.raises(InvalidStatus):
            async with connect(url, origin=origin, proxy=None):
                pass
    async with connect(f"{ws}/api/v1/agents/tow-1/link?token={tokens['tow-1']}", proxy=None):
        pass


async def test_no_token_appears_in_the_logs_of_a_flow_with_the_access_log_on(
    tmp_path: Path,
) -> None:
    target = DatabaseTarget(f"sqlite:///{tmp_path / 'towfleet.db'}")
    tokens = await make_tokens(target, ["tow-1"])
    await _add_alice(target)
    port, log = free_port(), tmp_path / "serve.log"
    with _serve(target.url, port, log):
        await _flow(f"http://127.0.0.1:{port}", tokens)
    text = log.read_text(errors="replace")
    assert '"POST /api/v1/rides HTTP/1.1" 201' in text  # the access log was on
    assert '"GET /api/v1/rides?token=*** HTTP/1.1" 200' in text  # the line kept, blanked
    assert "/api/v1/events?token=***" in text
    assert "< authorization: Bearer ***" in text
    assert "sign-in refused for 'alice': wrong username or password" in text
    assert "user alice signed in" in text and "user alice signed out" in text
    secrets = [*tokens.values(), BOOTSTRAP, GUESS]
    # the secret after "tft_<id>_" (split twice: the secret itself may hold "_")
    leaked = [s for s in secrets if s in text or s.split("_", 2)[-1] in text]
    leaked += [p for p in (PASSWORD, WRONG_PASSWORD) if p in text]
    assert leaked == [], text
