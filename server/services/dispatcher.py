"""The dispatcher: wires the services together and runs the background loop.

``Dispatcher`` is what the API routes call and what the agent-link hub reports
to (``self.listener`` implements ``server.link.listener.AgentListener``). Its
loop wakes on every new ride, freed robot or agent report, and at least every
``assignment_interval_s``: watchdog (silent robots -> offline, rides stalled),
charging, assignment, and robots left idle away from home sent back
(``server.services.homing``). Beside it, every ``token_cache_ttl_s``, the open
WebSockets of revoked tokens are closed (``server.services.revocation``).

On PostgreSQL the dispatcher is one replica of possibly several
(``server.cluster``): each serves the API, the event stream and agent links, and
only the one holding the leader lock runs the loop (and the VDA 5050 bridge);
another takes over, in the audit log, when it dies. On SQLite it is the only one.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections import Counter
from datetime import timedelta
from typing import IO, Any

from sqlalchemy import func, select

from protocol.agent_link import Order
from protocol.hospital_map import HospitalMap
from protocol.robot import RobotSpec
from protocol.states import RideStatus, RobotStatus
from protocol.vda5050.broker import Broker
from protocol.vda5050.topics import VdaNamespace
from routing.traffic.resources import resources_for
from server.cluster.links import ClusterLinks, PresenceListener
from server.cluster.replica import ClusterHooks, Replica
from server.db.models import Ride, Robot, utcnow
from server.db.session import Database
from server.handoffs import HandoffStore
from server.link import LinkHub, LinkSettings
from server.link.mqtt_bridge import MqttBridge, MqttSettings
from server.link.transports import AgentLinks
from server.oidc import OidcClient, OidcConfig
from server.schemas import RideCreate, RidePublic, RobotPublic
from server.security import Principal, TokenCache, authenticate_token, store_bootstrap_token
from server.services.accounts import AccountService, login_policy
from server.services.agent_event_marks import DbEventSeqStore
from server.services.agent_listener import AgentListenerService
from server.services.audit import DISPATCHER_ACTOR
from server.services.dispatch_link import OrderSender
from server.services.event_bus import EventBus
from server.services.fleet import Fleet
from server.services.floor_plan import FloorPlan
from server.services.homing import Homing
from server.services.metrics import Metrics
from server.services.order_tracking import instant_action
from server.services.progress import KEEP_WHEN_SILENT, resolve_stall, stall
from server.services.replication import Replication
from server.services.revocation import RevocationSweep
from server.services.ride_assignment import Assigner
from server.services.rides import Created, RideService
from server.services.robot_selection import EnergyModel
from server.services.robots import Command, RobotService
from server.services.state_reconciler import StateReconciler
from server.services.traffic import TrafficService
from server.services.unit_of_work import unit_of_work
from server.services.vda_orders import DbOrderMemory
from server.settings import Settings

log = logging.getLogger("towfleet.dispatcher")
WAKE_COALESCE_S = 0.005  # [s] wait after a wake-up so one pass serves a burst of changes


class Dispatcher:
    def __init__(self, settings: Settings, hospital: HospitalMap, *, db: Database) -> None:
        self.settings = settings
        self.db = db
        self.bus = EventBus()
        self.metrics = Metrics()
        self.fleet = Fleet()
        self.floor = FloorPlan(hospital, transfer_cost_m=settings.transfer_cost_m)
        self.sender = OrderSender(self.fleet, self.metrics)
        self.traffic = self._traffic() if settings.traffic else None
        self.rides = RideService(db=db, bus=self.bus, floor=self.floor, fleet=self.fleet)
        self.robots = RobotService(
            db=db,
            bus=self.bus,
            floor=self.floor,
            fleet=self.fleet,
            sender=self.sender,
            command_ack_timeout_s=settings.command_ack_timeout_s,
        )
        self.event_marks = DbEventSeqStore(db)
        self.listener = self._agent_listener()
        self.assigner = self._assigner()
        self.homing = Homing(db=db, floor=self.floor, fleet=self.fleet, sender=self.sender)
        self.replica = self._replica() if db.dialect == "postgresql" else None
        self.hub = LinkHub(
            self._presence(self.listener, "websocket"),
            db.read,
            settings=LinkSettings.from_settings(settings),
            seq_store=self.event_marks,
        )
        self.mqtt = self._mqtt_bridge(hospital)
        self.local_links = AgentLinks(self.hub, self.mqtt)
        self.links: AgentLinks | ClusterLinks = self.local_links
        self.replication: Replication | None = None
        if self.replica is not None:
            self.links = ClusterLinks(self.local_links, self.replica)
            self.replication = Replication(db, self.bus, self.fleet, self.metrics, self.links)
        self.fleet.link = self.links
        self.robots.traffic = self.traffic
        self.tokens = TokenCache(ttl_s=settings.token_cache_ttl_s)
        self.accounts = AccountService(db=db, tokens=self.tokens, policy=login_policy(settings))
        oidc = OidcConfig.from_settings(settings)
        self.oidc = OidcClient(oidc) if oidc is not None else None
        self.handoffs = HandoffStore()
        self.revocations = RevocationSweep(
            db=db, hub=self.hub, bus=self.bus, interval_s=settings.token_cache_ttl_s
        )
        self._wake = asyncio.Event()
        self._task: asyncio.Task[None] | None = None
        self._sweep: asyncio.Task[None] | None = None
        self._purge: asyncio.Task[None] | None = None
        self._stopping = False
        self._started = time.monotonic()
        self._run_loop = True
        self._sole_claim: IO[str] | None = None  # SQLite: the one-server lock file

    def _replica(self) -> Replica:
        """This process among the replicas on the PostgreSQL database (server.cluster)."""
        hooks = ClusterHooks(
            lead=self._lead,
            follow=self._follow,
            wake=lambda: self._wake.set(),
            event=lambda type_, data: self._replication.take_event(type_, data),
            deliver=lambda *message: self._replication.deliver(*message),
            local_links=self._local_link_map,
        )
        replica = Replica(self.db.url, schema=self.db.schema, hooks=hooks)
        self.bus.relay = replica.publish
        return replica

    def _presence(self, listener: AgentListenerService, transport: str) -> Any:
        if self.replica is None:
            return listener
        return PresenceListener(listener, self.replica, transport=transport)

    def _local_link_map(self) -> dict[str, str]:
        return {
            robot_id: transport
            for robot_id in self.local_links.connected_robots()
            if (transport := self.local_links.transport_of(robot_id)) is not None
        }

    @property
    def _replication(self) -> Replication:
        assert self.replication is not None  # only replicas call their hooks
        return self.replication

    def _mqtt_bridge(self, hospital: HospitalMap) -> MqttBridge | None:
        """The VDA 5050 bridge when a broker is configured (docs/vda5050.md)."""
        s = self.settings
        if not s.mqtt_url:
            return None
        password = s.mqtt_password.get_secret_value() if s.mqtt_password else None
        broker = Broker.from_url(s.mqtt_url, ca_file=s.mqtt_ca_file, cert_file=s.mqtt_cert_file,
                                 key_file=s.mqtt_key_file, password=password)  # fmt: skip
        namespace = VdaNamespace(interface=s.vda_interface)
        map_id = s.vda_map_id or hospital.name
        listener = self._presence(self.listener, "mqtt")
        settings = MqttSettings(broker, namespace, map_id=map_id)
        return MqttBridge(listener, settings, memory=DbOrderMemory(self.db))

    def _traffic(self) -> TrafficService:
        """Reservations along every order (``server.services.traffic``), wired to the sender."""
        traffic = TrafficService(
            db=self.db,
            bus=self.bus,
            fleet=self.fleet,
            floor=self.floor,
            resources=resources_for(self.floor.hospital),
        )
        self.sender.traffic = traffic
        traffic.send = self.sender.send_as_is
        traffic.making_way.send_order = self.sender.order

        async def send(robot_id: str, order: Order, urgent: bool) -> bool:
            return await self.sender.order(robot_id, order, urgent=urgent)

        traffic.rerouting.send_order = send

        async def cancel(robot_id: str, order_id: str, reason: str) -> bool:
            action = instant_action("cancel", order_id=order_id, reason=reason)
            return await self.sender.action(robot_id, action)

        traffic.cancel = cancel
        return traffic

    def _agent_listener(self) -> AgentListenerService:
        """What the hub reports to; it hands the agents' 5 Hz states to a ``StateReconciler``."""
        reconciler = StateReconciler(
            db=self.db,
            bus=self.bus,
            fleet=self.fleet,
            floor=self.floor,
            sender=self.sender,
            charge_until_soc=self.settings.charge_until_soc,
        )
        return AgentListenerService(
            db=self.db,
            bus=self.bus,
            fleet=self.fleet,
            floor=self.floor,
            sender=self.sender,
            reconciler=reconciler,
            marks=self.event_marks,
            wake=self.wake,
            traffic=self.traffic,
        )

    def _assigner(self) -> Assigner:
        """The assignment pass, its energy model from the robot description's defaults."""
        energy = EnergyModel.from_spec(
            RobotSpec.model_validate({}), margin_soc=self.settings.battery_margin_soc
        )
        return Assigner(
            db=self.db,
            bus=self.bus,
            floor=self.floor,
            fleet=self.fleet,
            robots=self.robots,
            sender=self.sender,
            energy=energy,
            metrics=self.metrics,
            charge_below_soc=self.settings.charge_below_soc,
            traffic=self.traffic,
        )

    # -- life cycle -----------------------------------------------------------------------

    async def start(self, *, run_loop: bool = True) -> None:
        """Migrate the schema, install the bootstrap token, lead or follow.

        Raises ``SecondServerError`` for a second server on one SQLite file."""
        await self.db.migrate()
        self._sole_claim = self.db.claim_sole_server()
        token = self.settings.bootstrap_admin_token
        async with self.db.write() as session:
            await store_bootstrap_token(session, token.get_secret_value() if token else None)
        self._run_loop = run_loop
        if run_loop:  # every replica: each closes its own links, the deletes are idempotent
            self._sweep = asyncio.create_task(self.revocations.run(), name="towfleet-revoked")
            self._purge = asyncio.create_task(
                self.accounts.run_purge(
                    interval_s=self.settings.session_purge_interval_s,
                    keep_s=self.settings.session_retention_hours * 3600.0,
                ),
                name="towfleet-purge",
            )
        if self.replica is not None:
            await self.replica.start()  # leads at once if no other replica does
        else:
            await self._take_lead()

    @property
    def leads(self) -> bool:
        """This process runs the fleet loops (always so on SQLite)."""
        return self.replica is None or self.replica.leader

    async def _lead(self) -> None:
        """This replica took the leader lock: write it down, then run the fleet."""
        assert self.replica is not None
        await self._replication.record_lead(self.replica)
        await self._take_lead()

    async def _take_lead(self) -> None:
        if self.traffic is not None:
            held = await self.traffic.restore()
            if held:
                log.info("traffic: reservations of %d robots restored", held)
        # Robots of a replica that just died get the heartbeat timeout to link here.
        self._started = time.monotonic()
        if self._run_loop:
            self._task = asyncio.create_task(self._loop(), name="towfleet-dispatcher")
        if self.mqtt is not None:
            await self.mqtt.start(wait_s=5.0)

    async def _follow(self) -> None:
        """The leader lock is lost: stop the fleet loops until it is won again."""
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None
        if self.mqtt is not None:
            await self.mqtt.stop()

    def begin_shutdown(self) -> None:
        """From now on, closed agent links are the dispatcher's doing, not silent robots."""
        self._stopping = True
        self.listener.shutting_down = True

    async def stop(self) -> None:
        self.begin_shutdown()
        for task in (self._task, self._sweep, self._purge):
            if task is not None:
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await task
        self._task = self._sweep = self._purge = None
        if self.mqtt is not None:
            await self.mqtt.stop()
        if self.replica is not None:
            await self.replica.stop()  # the leader lock goes to another replica now
        await self.hub.close_all()
        self.bus.close_all()
        await self.db.dispose()
        if self._sole_claim is not None:
            self._sole_claim.close()
            self._sole_claim = None

    def wake(self) -> None:
        self._wake.set()
        if self.replica is not None:
            self.replica.notify_wake()  # the leader's pass, if another replica leads

    async def _loop(self) -> None:
        interval_s = self.settings.assignment_interval_s
        last_watchdog = 0.0
        while not self._stopping:
            # asyncio.timeout, not wait_for: on Python 3.11 wait_for can swallow the
            # cancellation that stops this loop when the event fires at the same moment.
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(interval_s):
                    await self._wake.wait()
            # A burst of new rides wakes the loop once, not once per ride.
            await asyncio.sleep(WAKE_COALESCE_S)
            self._wake.clear()
            try:
                if time.monotonic() - last_watchdog >= interval_s:
                    last_watchdog = time.monotonic()
                    await self.watchdog()
                await self.assign()
            except Exception:
                log.exception("dispatcher pass failed; retrying")
                await asyncio.sleep(0.5)

    async def assign(self) -> None:
        """Charging, assignment, then idle robots home; skipped while no agent is connected."""
        if self.replica is not None:
            await self.replica.refresh_presence()  # robots linked to the other replicas
        if self.traffic is not None:
            await self.traffic.reconsider()
        if self.links.connected_robots():
            idle = await self.homing.idle_ids()
            await self.assigner.run_pass()
            await self.homing.run_pass(candidates=idle)

    # -- what the routes call -------------------------------------------------------------

    async def revoke_unclaimed_handoffs(self) -> None:
        """End the sessions of dashboard handoffs that expired before being claimed."""
        for signed in self.handoffs.expired():
            await self.accounts.revoke(signed.session_id)

    async def authenticate(self, token: str | None) -> Principal:
        """The token's principal (cached for ``token_cache_ttl_s``); ``Unauthenticated``."""
        if token and (hit := self.tokens.get(token)) is not None:
            return hit
        async with self.db.read() as session:
            principal = await authenticate_token(session, token)
        assert token is not None  # authenticate_token refused a missing token
        self.tokens.put(token, principal)
        return principal

    async def create_ride(
        self, body: RideCreate, *, principal: Principal, idempotency_key: str | None
    ) -> Created:
        created = await self.rides.create(
            body, principal=principal, idempotency_key=idempotency_key
        )
        if not created.replayed:
            self.metrics.rides_created.labels(body.priority).inc()
            self.wake()
        return created

    async def cancel_ride(self, ride_id: int, *, actor: str) -> RidePublic:
        ride, robot_id, order_id = await self.rides.cancel(ride_id, actor=actor)
        if robot_id is not None:
            # The ride's order must stop on the robot; if the link is down, the robot's
            # next state (showing the order) is answered with a cancel then.
            action = instant_action("cancel", order_id=order_id, reason="ride cancelled")
            await self.sender.action(robot_id, action)
            self.wake()
        return ride

    async def retry_docking(self, ride_id: int, *, actor: str) -> RidePublic:
        """Staff moved the chair a ``dock_blocked`` report named: the robot measures again."""
        return await self.rides.retry_docking(ride_id, actor=actor, send=self.sender.action)

    async def command_robot(self, robot_id: str, command: Command, *, actor: str) -> RobotPublic:
        robot = await self.robots.command(robot_id, command, actor=actor)
        self.wake()
        return robot

    # -- watchdog -------------------------------------------------------------------------

    async def watchdog(self) -> None:
        """Robots without a link past the timeout: offline, rides stalled (then re-queued)."""
        timeout_s = self.settings.heartbeat_timeout_s
        if time.monotonic() - self._started >= timeout_s:
            await self._mark_silent()
        await self._resolve_stalled()

    async def _mark_silent(self) -> None:
        if self._stopping:
            return  # the links are closing because the dispatcher is: no robot went silent
        quiet = [status.value for status in KEEP_WHEN_SILENT]
        async with self.db.read() as session:
            ids = (await session.scalars(select(Robot.id).where(Robot.status.not_in(quiet)))).all()
        for robot_id in ids:
            if self.fleet.connected(robot_id) or self._stopping:
                continue
            async with unit_of_work(self.db, self.bus) as unit:
                robot = await unit.session.get(Robot, robot_id, with_for_update=unit.locks_rows)
                if robot is None or self.fleet.connected(robot_id):
                    continue
                ride = await unit.session.get(Ride, robot.ride_id) if robot.ride_id else None
                stall(
                    unit,
                    self.fleet,
                    robot,
                    ride,
                    actor=DISPATCHER_ACTOR,
                    reason=f"no agent link for {self.settings.heartbeat_timeout_s:g} s",
                )

    async def _resolve_stalled(self) -> None:
        """Stalled too long: back to the queue before pickup, failed with a patient on board."""
        settings = self.settings
        cutoff = utcnow() - timedelta(seconds=min(settings.stall_requeue_s, settings.stall_fail_s))
        async with self.db.read() as session:
            query = select(Ride.id).where(
                Ride.status == RideStatus.STALLED.value, Ride.updated_at < cutoff
            )
            ids = (await session.scalars(query)).all()
        for ride_id in ids:
            async with unit_of_work(self.db, self.bus) as unit:
                ride = await unit.session.get(Ride, ride_id, with_for_update=unit.locks_rows)
                if ride is None or ride.status != RideStatus.STALLED.value:
                    continue
                robot = await unit.session.get(Robot, ride.robot_id) if ride.robot_id else None
                await resolve_stall(
                    unit,
                    self.fleet,
                    ride,
                    robot,
                    requeue_after_s=settings.stall_requeue_s,
                    fail_after_s=settings.stall_fail_s,
                )
            self.wake()

    # -- metrics --------------------------------------------------------------------------

    async def refresh_metrics(self) -> bytes:
        async with self.db.read() as session:
            counted = await session.execute(select(Ride.status, func.count()).group_by(Ride.status))
            rides = {status: count for status, count in counted.all()}
            robots = Counter((await session.scalars(select(Robot.status))).all())
        self.metrics.set_counts(self.metrics.rides_by_status, rides, [s.value for s in RideStatus])
        self.metrics.set_counts(
            self.metrics.robots_by_status, dict(robots), [s.value for s in RobotStatus]
        )
        self.metrics.agents_connected.set(len(self.links.connected_robots()))
        self.metrics.event_subscribers.set(self.bus.subscriber_count)
        return self.metrics.render()
