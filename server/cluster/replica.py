"""This ``towfleet serve`` process among the others on one PostgreSQL database.

Every replica serves the REST API, the event stream and agent links; one at a
time, the **leader**, runs the fleet loops (assignment, charging, homing,
traffic, the watchdog). What decides it is the database::

    replica                               PostgreSQL
      | control connection (dedicated):
      |   pg_advisory_lock(key, id)  -->   held while this replica lives (its liveness)
      |   pg_try_advisory_lock(key, 0) ->  the leader lock, tried every POLL_S
      |   LISTEN wake, events, outbox
      | publisher connection:
      |   INSERT fleet_events; NOTIFY events "replica:id,id,..."
      |   INSERT link_outbox;  NOTIFY outbox "replica:id"
      |   upsert agent_links (robot -> replica), NOTIFY wake

Events between replicas survive a lost database connection: a replica that
reconnects reads the relayed events it missed while away (rows of
``fleet_events`` above the last id it delivered, kept ``KEEP_S``), and one whose
relay failed sends the batch again once connected; each row is delivered once
(ids remembered, ``DELIVERED_MEMORY``).

A replica that dies (``kill -9``, a lost machine) drops its connections, so
PostgreSQL releases both of its locks at once: a follower gets the leader lock
at its next try, and the robots linked to the dead replica stop counting as
linked (``agent_links`` rows count only while their replica's lock is held, read
from ``pg_locks``: no clocks compared). A replica that loses its control
connection steps down before reconnecting.

``key`` is per schema, so several fleets (or test runs) on one database never
share a lock or a channel.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import os
import socket
import zlib
from collections import deque
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import Any

import asyncpg
from sqlalchemy.engine import make_url

log = logging.getLogger("towfleet.cluster")
LEADER_LOCK = 0  # second key of the leader lock; a replica's own lock uses its id (>= 1)
POLL_S = 1.0  # [s] a follower tries the leader lock this often (takeover within ~POLL_S)
CHECK_TIMEOUT_S = 3.0  # [s] the control connection must answer within this to stay leader
EVENT_BATCH = 200  # events per INSERT and NOTIFY (payload under PostgreSQL's 8000 bytes)
EVENT_QUEUE = 5000  # events waiting to be relayed; beyond, the oldest are dropped
KEEP_S = 60.0  # [s] relayed events and undelivered orders older than this are deleted
PRUNE_EVERY_S = 10.0  # [s]
DELIVERED_MEMORY = 20_000  # relayed event ids remembered, so a catch-up delivers each once


def cluster_key(schema: str | None) -> int:
    """The first advisory-lock key, the same for every replica of one schema."""
    return zlib.crc32(f"towfleet:{schema or 'public'}".encode()) & 0x7FFFFFFF


def asyncpg_dsn(url: str) -> str:
    """A plain ``postgresql://`` DSN for asyncpg from the service's SQLAlchemy URL."""
    return make_url(url).set(drivername="postgresql").render_as_string(hide_password=False)


def replica_name() -> str:
    return f"{socket.gethostname()[:60]}:{os.getpid()}"


@dataclass(frozen=True)
class ClusterHooks:
    """What the dispatcher gives its replica."""

    lead: Callable[[], Awaitable[None]]  # this replica took the leader lock
    follow: Callable[[], Awaitable[None]]  # it lost it (its control connection broke)
    wake: Callable[[], None]  # a follower asks the leader for a pass (leader only)
    event: Callable[[str, dict[str, Any]], None]  # another replica's event-stream event
    deliver: Callable[[str, str, str], Awaitable[None]]  # (robot, kind, body) to send here
    local_links: Callable[[], dict[str, str]]  # robot -> transport, linked to this replica


class Replica:
    """See the module docstring; ``start`` connects, ``run`` keeps it up until ``stop``."""

    def __init__(self, url: str, *, schema: str | None, hooks: ClusterHooks) -> None:
        self.dsn = asyncpg_dsn(url)
        self.schema = schema
        self.key = cluster_key(schema)
        self.hooks = hooks
        self.name = replica_name()
        self.id: int | None = None
        self.leader = False
        self.remote: dict[str, int] = {}  # robot -> the live replica that holds its link
        self.peers = 0  # other live replicas, as of the last poll
        self._control: asyncpg.Connection | None = None
        self._pub: asyncpg.Connection | None = None
        self._pub_lock = asyncio.Lock()
        self._inbox: asyncio.Queue[tuple[str, str]] = asyncio.Queue()
        self._outgoing: asyncio.Queue[tuple[str, str]] = asyncio.Queue(EVENT_QUEUE)
        self._wake_pending = asyncio.Event()
        self._tasks: list[asyncio.Task[None]] = []
        self._peers_seen_at = -math.inf  # [s, loop time] the last poll that saw another replica
        self._last_event_id: int | None = None  # the newest relayed event delivered here
        self._delivered: deque[int] = deque(maxlen=DELIVERED_MEMORY)
        self._delivered_ids: set[int] = set()
        self._stopping = False
        self._last_prune = 0.0

    # -- channels -------------------------------------------------------------------------

    def channel(self, kind: str) -> str:
        return f"towfleet_{kind}_{self.key:x}"

    # -- life cycle -----------------------------------------------------------------------

    async def start(self) -> None:
        """Connect and try the leader lock once (a lone replica leads from its start)."""
        await self._connect()
        try:
            await self._poll()
        except Exception:  # ``run`` connects again and retries
            log.exception("replica %s: first try of the leader lock failed", self.id)
            await self._disconnect(step_down=True)
        self._tasks = [
            asyncio.create_task(self._run(), name="towfleet-replica"),
            asyncio.create_task(self._handle_inbox(), name="towfleet-replica-inbox"),
            asyncio.create_task(self._relay_events(), name="towfleet-replica-events"),
            asyncio.create_task(self._send_wakes(), name="towfleet-replica-wake"),
        ]

    async def stop(self) -> None:
        self._stopping = True
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self._tasks = []
        await self._disconnect(step_down=False)

    async def _run(self) -> None:
        while not self._stopping:
            try:
                if self._control is None:
                    await self._connect()
                await self._poll()
            except (OSError, TimeoutError, asyncpg.PostgresError, asyncpg.InterfaceError) as exc:
                log.warning("replica %s: database connection lost (%s); reconnecting",
                            self.id, exc)  # fmt: skip
                await self._disconnect(step_down=True)
            except Exception:
                # Taking the lead failed half way (its audit row, the loop): let the lock go,
                # with the connections, rather than hold it without running the fleet.
                log.exception("replica %s: the leader's duties failed; reconnecting", self.id)
                await self._disconnect(step_down=True)
            await asyncio.sleep(POLL_S)

    async def _connect(self) -> None:
        settings = {"search_path": self.schema} if self.schema else None
        # Held by the replica as soon as they open: ``_disconnect`` closes what did open.
        self._control = control = await asyncpg.connect(self.dsn, server_settings=settings,
                                                        timeout=5)  # fmt: skip
        self._pub = pub = await asyncpg.connect(self.dsn, server_settings=settings, timeout=5)
        if self.id is None:
            self.id = int(await pub.fetchval(
                "INSERT INTO replicas (name, started_at) VALUES ($1, now()) RETURNING id",
                self.name))  # fmt: skip
        await control.execute("SELECT pg_advisory_lock($1, $2)", self.key, self.id)
        for kind in ("wake", "events", "outbox"):
            await control.add_listener(self.channel(kind), self._notified)
        if self._last_event_id is None:  # the first connection: only what comes from now on
            self._last_event_id = int(
                await pub.fetchval("SELECT coalesce(max(id), 0) FROM fleet_events")
            )
        else:  # what the others relayed while this replica was away
            await self._inbox.put((self.channel("events"), f"since:{self._last_event_id}"))
        log.info("replica %d (%s) on the database", self.id, self.name)
        for robot_id, transport in self.hooks.local_links().items():
            await self.link_up(robot_id, transport)
        await self._inbox.put((self.channel("outbox"), f"{self.id}:*"))  # missed while away

    async def _disconnect(self, *, step_down: bool) -> None:
        was_leader, self.leader = self.leader, False
        control, pub, self._control, self._pub = self._control, self._pub, None, None
        for conn in (control, pub):
            if conn is not None:
                with contextlib.suppress(Exception):
                    await asyncio.wait_for(conn.close(), 2.0)
        if was_leader and step_down:
            log.warning("replica %s: no longer the leader", self.id)
            await self.hooks.follow()

    async def _poll(self) -> None:
        """Try the leader lock (or check the connection that holds it), count the peers."""
        control = self._control
        assert control is not None
        async with asyncio.timeout(CHECK_TIMEOUT_S):
            if not self.leader:
                got = await control.fetchval(
                    "SELECT pg_try_advisory_lock($1, $2)", self.key, LEADER_LOCK
                )
            else:
                got = await control.fetchval("SELECT true")
            await self.refresh_presence()
        if got and not self.leader:
            self.leader = True
            log.warning("replica %d (%s) is the leader: it runs the fleet loops",
                        self.id, self.name)  # fmt: skip
            await self.hooks.lead()
        if self.leader and asyncio.get_running_loop().time() - self._last_prune > PRUNE_EVERY_S:
            self._last_prune = asyncio.get_running_loop().time()
            await self._prune()

    # -- presence -------------------------------------------------------------------------

    async def _publisher(self) -> asyncpg.Connection:
        if self._pub is None:
            raise ConnectionError("not connected to the database")
        return self._pub

    async def refresh_presence(self) -> None:
        """Robots linked to the other live replicas, and how many of those there are."""
        async with self._pub_lock:
            pub = await self._publisher()
            rows = await pub.fetch(_LIVE_LINKS, self.key, self.id)
            peers = await pub.fetchval(_LIVE_PEERS, self.key, self.id)
        self.remote = {row["robot_id"]: int(row["replica"]) for row in rows}
        self.peers = int(peers or 0)
        if self.peers:
            self._peers_seen_at = asyncio.get_running_loop().time()

    async def link_up(self, robot_id: str, transport: str) -> None:
        """The robot's link is here now (a newer row replaces another replica's)."""
        self.remote.pop(robot_id, None)
        try:
            async with self._pub_lock:
                pub = await self._publisher()
                await pub.execute(_LINK_UP, robot_id, self.id, transport)
                await pub.execute("SELECT pg_notify($1, $2)", self.channel("wake"), "link")
        except Exception as exc:  # written again when the connection is back (``_connect``)
            log.warning("replica %s: link of robot %s not recorded: %s", self.id, robot_id, exc)

    async def link_down(self, robot_id: str) -> bool:
        """The link here closed; False if another replica holds the robot's link since."""
        try:
            async with self._pub_lock:
                pub = await self._publisher()
                done = await pub.execute(
                    "DELETE FROM agent_links WHERE robot_id = $1 AND replica = $2",
                    robot_id,
                    self.id,
                )
                if done != "DELETE 0":
                    return True
                owner = await pub.fetchval(
                    "SELECT replica FROM agent_links WHERE robot_id = $1", robot_id
                )
        except Exception as exc:  # cannot tell: treat the robot as gone, as one replica would
            log.warning("replica %s: link of robot %s not cleared: %s", self.id, robot_id, exc)
            return True
        return owner is None

    # -- what the dispatcher sends through the database --------------------------------------

    def notify_wake(self) -> None:
        """Ask the leader for a pass (a follower took a ride, a robot reported)."""
        if not self.leader:
            self._wake_pending.set()

    def publish(self, type_: str, data: dict[str, Any]) -> None:
        """Relay one of this replica's events to the other replicas' subscribers (queued
        while the database is away)."""
        # a peer whose connection dropped is not counted until it is back, and reads on its
        # return what was relayed meanwhile: relay while one was seen within KEEP_S
        if asyncio.get_running_loop().time() - self._peers_seen_at > KEEP_S:
            return
        if self._outgoing.full():
            self._outgoing.get_nowait()  # a slow database costs the oldest events, not memory
        self._outgoing.put_nowait((type_, json.dumps(data, separators=(",", ":"), default=str)))

    async def send(self, robot_id: str, replica: int, kind: str, body: str) -> None:
        """An order or instant action for a robot whose link another replica holds."""
        async with self._pub_lock:
            pub = await self._publisher()
            async with pub.transaction():
                row_id = await pub.fetchval(_OUTBOX_ADD, replica, robot_id, kind, body)
                await pub.execute(
                    "SELECT pg_notify($1, $2)", self.channel("outbox"), f"{replica}:{row_id}"
                )

    async def _send_wakes(self) -> None:
        while True:
            await self._wake_pending.wait()
            self._wake_pending.clear()
            try:
                async with self._pub_lock:
                    pub = await self._publisher()
                    await pub.execute("SELECT pg_notify($1, $2)", self.channel("wake"), "pass")
            except Exception as exc:  # the leader still passes every assignment interval
                log.debug("wake not sent: %s", exc)
            await asyncio.sleep(0.02)  # [s] a burst of reports becomes one wake-up

    async def _relay_events(self) -> None:
        while True:
            batch = [await self._outgoing.get()]
            while len(batch) < EVENT_BATCH and not self._outgoing.empty():
                batch.append(self._outgoing.get_nowait())
            while not await self._relay(batch):  # again once the database is back
                await asyncio.sleep(POLL_S)

    async def _relay(self, batch: list[tuple[str, str]]) -> bool:
        try:
            async with self._pub_lock:
                pub = await self._publisher()
                async with pub.transaction():
                    ids = await pub.fetch(
                        _EVENTS_ADD, self.id, *map(list, zip(*batch, strict=True))
                    )
                    payload = f"{self.id}:" + ",".join(str(r["id"]) for r in ids)
                    await pub.execute("SELECT pg_notify($1, $2)", self.channel("events"), payload)
        except Exception as exc:
            log.warning("replica %s: %d events not relayed yet: %s", self.id, len(batch), exc)
            return False
        return True

    async def _prune(self) -> None:
        async with self._pub_lock:
            pub = await self._publisher()
            await pub.execute(
                "DELETE FROM fleet_events WHERE at < now() - make_interval(secs => $1)", KEEP_S
            )
            await pub.execute(
                "DELETE FROM link_outbox WHERE created_at < now() - make_interval(secs => $1)",
                KEEP_S,
            )

    # -- what arrives -------------------------------------------------------------------------

    def _notified(self, _conn: object, _pid: int, channel: str, payload: str) -> None:
        if channel == self.channel("wake"):
            if self.leader:
                self.hooks.wake()
            return
        self._inbox.put_nowait((channel, payload))

    async def _handle_inbox(self) -> None:
        """Notifications in the order PostgreSQL delivered them (one robot's orders too)."""
        while True:
            channel, payload = await self._inbox.get()
            origin, _, ids = payload.partition(":")
            if origin != str(self.id) and channel == self.channel("outbox"):
                continue  # an order for a robot another replica holds
            try:
                if channel == self.channel("events") and origin == "since":
                    await self._receive_events_since(int(ids))
                elif channel == self.channel("events") and origin != str(self.id):
                    await self._receive_events([int(i) for i in ids.split(",") if i])
                elif channel == self.channel("outbox"):
                    await self._receive_orders(None if ids == "*" else int(ids))
            except Exception:
                log.exception("replica %s: notification %s %s not handled", self.id, channel,
                              payload)  # fmt: skip

    async def _receive_events(self, ids: list[int]) -> None:
        async with self._pub_lock:
            pub = await self._publisher()
            rows = await pub.fetch(
                "SELECT id, type, data FROM fleet_events WHERE id = ANY($1::int[]) ORDER BY id",
                ids,
            )
        self._deliver_events(rows)

    async def _receive_events_since(self, last_id: int) -> None:
        async with self._pub_lock:
            pub = await self._publisher()
            rows = await pub.fetch(
                "SELECT id, type, data FROM fleet_events WHERE id > $1 AND replica <> $2 "
                "ORDER BY id", last_id, self.id,
            )  # fmt: skip
        if rows:
            log.info("replica %s: %d events relayed while it was away", self.id, len(rows))
        self._deliver_events(rows)

    def _deliver_events(self, rows: list[asyncpg.Record]) -> None:
        for row in rows:
            row_id = int(row["id"])
            if row_id in self._delivered_ids:
                continue  # a catch-up and a notification named it both
            if len(self._delivered) == self._delivered.maxlen:
                self._delivered_ids.discard(self._delivered[0])
            self._delivered.append(row_id)
            self._delivered_ids.add(row_id)
            self._last_event_id = max(self._last_event_id or 0, row_id)
            self.hooks.event(row["type"], json.loads(row["data"]))

    async def _receive_orders(self, row_id: int | None) -> None:
        async with self._pub_lock:
            pub = await self._publisher()
            if row_id is None:
                rows = await pub.fetch(_OUTBOX_TAKE_ALL, self.id)
            else:
                rows = await pub.fetch(_OUTBOX_TAKE, row_id, self.id)
        for row in rows:
            await self.hooks.deliver(row["robot_id"], row["kind"], row["body"])


# An ``agent_links`` row counts while its replica holds its own advisory lock.
_LIVE_LOCKS = """
    SELECT k.objid::int AS replica FROM pg_locks k
    WHERE k.locktype = 'advisory' AND k.granted AND k.objsubid = 2
      AND k.classid = $1::int::oid AND k.objid <> 0
      AND k.database = (SELECT oid FROM pg_database WHERE datname = current_database())
"""
_LIVE_LINKS = f"""
    SELECT l.robot_id, l.replica FROM agent_links l
    WHERE l.replica <> $2 AND l.replica IN ({_LIVE_LOCKS})
"""
_LIVE_PEERS = f"SELECT count(*) FROM ({_LIVE_LOCKS}) live WHERE live.replica <> $2"
_LINK_UP = """
    INSERT INTO agent_links (robot_id, replica, transport, since) VALUES ($1, $2, $3, now())
    ON CONFLICT (robot_id) DO UPDATE
    SET replica = excluded.replica, transport = excluded.transport, since = excluded.since
"""
_OUTBOX_ADD = """
    INSERT INTO link_outbox (replica, robot_id, kind, body, created_at)
    VALUES ($1, $2, $3, $4, now()) RETURNING id
"""
_OUTBOX_TAKE = (
    "DELETE FROM link_outbox WHERE id = $1 AND replica = $2 RETURNING robot_id, kind, body"
)
_OUTBOX_TAKE_ALL = """
    WITH taken AS (DELETE FROM link_outbox WHERE replica = $1 RETURNING id, robot_id, kind, body)
    SELECT robot_id, kind, body FROM taken ORDER BY id
"""
_EVENTS_ADD = """
    INSERT INTO fleet_events (replica, type, data, at)
    SELECT $1, t, d, now() FROM unnest($2::text[], $3::text[]) AS u(t, d) RETURNING id
"""
