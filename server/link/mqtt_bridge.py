"""The dispatcher's VDA 5050 link: robots on an MQTT broker, beside the WebSocket hub.

``MqttBridge`` subscribes to every vehicle's ``connection``, ``state``,
``visualization`` and ``factsheet`` topics under ``{interface}/{major}/+/+/`` and
reports to the same ``AgentListener`` the WebSocket hub reports to, so a robot on
MQTT and one on a WebSocket run rides through the same services::

    vehicle                          bridge                            listener
      | -- connection ONLINE ---->     | stateRequest -->                  |
      | -- state ----------------->    | first state: on_connect(hello) -> |
      |                                | on_state(State) ----------------> |
      |                                | events the state implies -------> | on_event
      | -- visualization --------->    | on_position (pose at 10 Hz) ----> |
      | -- connection OFFLINE /        | on_disconnect ------------------> |
      |    CONNECTIONBROKEN (will) -->

Orders and instant actions go the other way (``send_order``,
``send_instant_action``), mapped by ``protocol.vda5050``. Each vehicle's messages
are handled in order by a task of its own, as each WebSocket link is; a state still
waiting when a newer one comes is replaced by it (``VehicleInbox``), so a
``connection`` message never waits behind a backlog of stale states.

Who may publish as which robot is the broker's to enforce (per-robot credentials
and topic ACLs, docs/vda5050.md); the serial number is the robot id.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import re
import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import aiomqtt
from pydantic import ValidationError

from protocol.agent_link import ROBOT_ID_PATTERN, Event, Hello, InstantAction, Order, Pose
from protocol.vda5050.broker import Broker
from protocol.vda5050.messages import (
    TERMINAL,
    VDA_VERSION,
    Action,
    VdaConnection,
    VdaState,
    VdaVisualization,
)
from protocol.vda5050.orders import to_vda_order
from protocol.vda5050.topics import HeaderCounter, TopicError, TopicName, VdaNamespace
from protocol.vda5050.tracking import EventDraft, VehicleTracker
from protocol.vda5050.updates import update_start
from protocol.vda5050.wire import instant_actions, request, vda_action
from server.link.connection import ConnectionState
from server.link.errors import AgentNotConnected, FrameRefused
from server.link.listener import AgentListener
from server.link.vehicle_inbox import VehicleInbox

log = logging.getLogger("towfleet.link.mqtt")
_ROBOT_ID = re.compile(ROBOT_ID_PATTERN)


@dataclass(frozen=True)
class MqttSettings:
    broker: Broker
    namespace: VdaNamespace = field(default_factory=VdaNamespace)
    map_id: str = "towfleet"
    client_id: str = field(default_factory=lambda: f"towfleet-dispatcher-{secrets.token_hex(4)}")
    version: str = VDA_VERSION  # the header version the bridge writes
    keepalive_s: int = 10  # [s] MQTT keepalive to the broker
    backoff_max_s: float = 5.0  # [s] longest wait between broker reconnects


@dataclass
class _Vehicle:
    robot_id: str
    manufacturer: str
    tracker: VehicleTracker
    headers: HeaderCounter
    inbox: VehicleInbox = field(default_factory=VehicleInbox)
    worker: asyncio.Task[None] | None = None
    online: bool = False  # the listener was told on_connect
    session: str = ""
    seq: int = 0
    state: ConnectionState = "offline"
    factsheet: dict[str, Any] | None = None
    pending: Order | None = None  # a new order waiting for the current one to be cancelled


class OrderMemory(Protocol):
    """Where the bridge keeps the last order sent to each vehicle, across its restarts."""

    async def remember(self, robot_id: str, order: Order) -> None: ...

    async def recall(self, robot_id: str) -> Order | None: ...


class MqttBridge:
    """Vehicles on the broker by robot id; see the module docstring.

    With a ``memory``, a bridge that starts (the dispatcher restarted, or another
    replica took the lead) follows each vehicle's running order again from its first
    state instead of ignoring it as an order it never sent."""

    def __init__(
        self, listener: AgentListener, settings: MqttSettings, *, memory: OrderMemory | None = None
    ) -> None:
        self.listener = listener
        self.settings = settings
        self.memory = memory
        self._vehicles: dict[str, _Vehicle] = {}
        self._client: aiomqtt.Client | None = None
        self._task: asyncio.Task[None] | None = None
        self._ready = asyncio.Event()
        # bench link: called with (topic, seconds from the vehicle's header timestamp to
        # the listener having taken the message); None in service
        self.latency_probe: Callable[[str, float], None] | None = None

    # -- what the services call (``server.services.fleet.AgentLink``) --------------------

    def is_connected(self, robot_id: str) -> bool:
        v = self._vehicles.get(robot_id)
        return v is not None and v.online

    def connected_robots(self) -> list[str]:
        return sorted(r for r, v in self._vehicles.items() if v.online)

    def connection_state(self, robot_id: str) -> ConnectionState:
        v = self._vehicles.get(robot_id)
        return v.state if v is not None else "offline"

    def factsheet_of(self, robot_id: str) -> dict[str, Any] | None:
        v = self._vehicles.get(robot_id)
        return v.factsheet if v is not None else None

    async def send_order(self, robot_id: str, order: Order) -> None:
        """Publish ``order``; one that replaces an active order waits for its cancel.

        VDA 5050 lets a vehicle take a new order only once the active one is done
        (or if the new one extends it): the dispatcher's way of replacing an order
        (a ride in place of the drive home) becomes ``cancelOrder``, then the order.
        """
        v = self._online(robot_id)
        current, last = v.tracker.order, v.tracker.last
        replacing = current is not None and current.order_id != order.order_id
        if replacing and last is not None and _active(last, current):
            if v.pending is None:
                cancel = request(f"supersede-{secrets.token_hex(4)}", "cancelOrder")
                await self._request(v, cancel)
            v.pending = order
            log.info("robot %s: order %s waits for %s to be cancelled", robot_id,
                     order.order_id, current.order_id if current else None)  # fmt: skip
            return
        await self._send_now(v, order)

    async def _send_now(self, v: _Vehicle, order: Order) -> None:
        v.pending = None
        last = v.tracker.last
        pos = last.agvPosition if last is not None else None
        message = to_vda_order(order, v.headers.header("order"), map_id=self.settings.map_id,
                               start_xy=(pos.x, pos.y) if pos is not None else None,
                               from_node=update_start(v.tracker.order, order))  # fmt: skip
        v.tracker.sent(order)
        await self._publish(v, "order", message.wire())
        if self.memory is not None:
            try:
                await self.memory.remember(v.robot_id, order)
            except Exception:  # the order went out; only a restart would miss it
                log.exception("robot %s: order %s not remembered", v.robot_id, order.order_id)

    async def send_instant_action(self, robot_id: str, action: InstantAction) -> None:
        v = self._online(robot_id)
        item = vda_action(action)
        if item.actionType == "cancelOrder":
            v.tracker.cancel_ids.add(action.action_id)
        await self._request(v, item)

    async def disconnect(self, robot_id: str, *, reason: str) -> bool:
        """A broker session cannot be closed from here: revoke its credentials in the broker."""
        log.warning("robot %s is on MQTT: revoke it in the broker (%s)", robot_id, reason)
        return False

    # -- life cycle -----------------------------------------------------------------------

    async def start(self, *, wait_s: float = 0.0) -> None:
        """Connect in the background (and reconnect); ``wait_s``: wait that long for the broker."""
        self._task = asyncio.create_task(self._run(), name="towfleet-mqtt-bridge")
        if wait_s > 0:
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._ready.wait(), wait_s)

    async def wait_ready(self, timeout_s: float) -> None:
        await asyncio.wait_for(self._ready.wait(), timeout_s)

    async def stop(self) -> None:
        for v in self._vehicles.values():
            if v.worker is not None:
                v.worker.cancel()
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
        self._task = None
        # A replica that stops leading hands its vehicles to the next leader's bridge.
        self._vehicles.clear()
        self._ready.clear()

    async def _run(self) -> None:
        backoff_s = 0.2
        s = self.settings
        while True:
            try:
                async with aiomqtt.Client(
                    **s.broker.client_kwargs(), identifier=s.client_id, keepalive=s.keepalive_s
                ) as client:
                    self._client = client
                    ns = s.namespace
                    topics: tuple[TopicName, ...] = (
                        "connection",
                        "state",
                        "visualization",
                        "factsheet",
                    )
                    await client.subscribe([(ns.all_vehicles(t), 1 if t == "connection" else 0)
                                            for t in topics])  # fmt: skip
                    log.info("VDA 5050 bridge on %s (%s/%s)", s.broker, ns.interface, ns.major)
                    self._ready.set()
                    backoff_s = 0.2
                    async for message in client.messages:
                        self._route(str(message.topic), message.payload)
            except aiomqtt.MqttError as exc:
                log.warning("MQTT broker %s: %s; retrying in %.1f s", s.broker, exc, backoff_s)
            finally:
                self._client = None
                self._ready.clear()
            await asyncio.sleep(backoff_s)
            backoff_s = min(s.backoff_max_s, backoff_s * 2)

    # -- receiving --------------------------------------------------------------------------

    def _route(self, topic: str, payload: Any) -> None:
        try:
            manufacturer, serial, name = self.settings.namespace.parse(topic)
        except TopicError as exc:
            log.debug("ignored: %s", exc)
            return
        if not _ROBOT_ID.match(serial):
            log.warning("ignored %s: serial number %r is not a valid robot id", topic, serial)
            return
        v = self._vehicles.get(serial)
        if v is None:
            headers = HeaderCounter(manufacturer, serial, version=self.settings.version)
            v = _Vehicle(serial, manufacturer, VehicleTracker(serial), headers)
            self._vehicles[serial] = v
        if v.worker is None or v.worker.done():
            v.worker = asyncio.create_task(self._serve(v), name=f"vda-{serial}")
        data = payload if isinstance(payload, bytes) else str(payload or "").encode()
        v.inbox.put(name, data)

    async def _serve(self, v: _Vehicle) -> None:
        while True:
            name, data = await v.inbox.get()
            try:
                await self._handle(v, name, data)
            except (ValidationError, ValueError) as exc:
                log.warning("robot %s: %s message refused: %s", v.robot_id, name, _first(exc))
            except Exception:
                log.exception("robot %s: %s message failed", v.robot_id, name)

    async def _handle(self, v: _Vehicle, name: str, data: bytes) -> None:
        if name == "connection":
            if not data:  # a retained message cleared
                return
            await self._on_connection(v, VdaConnection.model_validate_json(data))
        elif name == "state":
            await self._on_state(v, VdaState.model_validate_json(data))
        elif name == "visualization" and v.online:
            await self._on_visualization(v, VdaVisualization.model_validate_json(data))
        elif name == "factsheet":
            v.factsheet = json.loads(data)

    async def _on_connection(self, v: _Vehicle, message: VdaConnection) -> None:
        v.manufacturer = message.manufacturer
        v.headers.manufacturer = message.manufacturer
        v.headers.version = message.version
        if message.connectionState == "ONLINE":
            v.state = "online"
            if not v.online:
                # Standard's way to learn where it stands now, without waiting for its next state.
                await self._request(
                    v, request(f"sr-{secrets.token_hex(4)}", "stateRequest"), force=True
                )
            return
        v.state = "offline" if message.connectionState == "OFFLINE" else "connection_broken"
        if v.online:
            v.online = False
            log.info("robot %s %s (VDA 5050)", v.robot_id, v.state)
            await self.listener.on_disconnect(v.robot_id)

    async def _on_state(self, v: _Vehicle, state: VdaState) -> None:
        v.headers.version = state.version  # answer in the vehicle's own minor version
        if not v.online:
            await self._recall(v, state)
            v.online, v.state, v.seq = True, "online", 0
            v.session = f"vda-{secrets.token_hex(6)}"
            hello = Hello(
                robot_id=v.robot_id,
                agent_version=f"vda5050/{state.version}/{v.manufacturer}"[:64],
                agent_session=v.session,
                progress=v.tracker.progress(state),
            )
            log.info("robot %s online (VDA 5050, %s)", v.robot_id, v.manufacturer)
            await self.listener.on_connect(v.robot_id, hello)
        tf_state = v.tracker.to_state(state)
        if tf_state is not None:
            try:
                await self.listener.on_state(v.robot_id, tf_state)
            except FrameRefused as exc:
                log.warning("robot %s: state refused: %s", v.robot_id, exc)
        for draft in v.tracker.observe(state):
            await self._apply(v, draft, tf_state.pose if tf_state else None)
        if v.pending is not None and not _active(state, v.tracker.order):
            await self._send_now(v, v.pending)
        if self.latency_probe is not None:
            self.latency_probe("state", time.time() - _epoch_s(state.timestamp))

    async def _recall(self, v: _Vehicle, state: VdaState) -> None:
        """A vehicle running an order this bridge has not sent: the one it sent before."""
        if self.memory is None or v.tracker.order is not None or not state.orderId:
            return
        try:
            order = await self.memory.recall(v.robot_id)
        except Exception:  # the vehicle still comes online; its order is reconciled then
            log.exception("robot %s: its last order not recalled", v.robot_id)
            return
        if order is not None and order.order_id == state.orderId:
            v.tracker.resume(order, state)
            log.info("robot %s: following order %s again", v.robot_id, order.order_id)

    async def _apply(self, v: _Vehicle, draft: EventDraft, pose: Pose | None) -> None:
        v.seq += 1
        event = Event(
            robot_id=v.robot_id,
            agent_session=v.session,
            seq=v.seq,
            kind=draft.kind,
            order_id=draft.order_id,
            node_id=draft.node_id,
            station=draft.station,
            reason=draft.reason,
            pose=pose,
            obstacle=draft.obstacle,
            blocked_for_s=draft.blocked_for_s,
            obstacle_at=draft.obstacle_at,
        )
        try:
            await self.listener.on_event(v.robot_id, event)
        except FrameRefused as exc:
            log.warning("robot %s: %s refused: %s", v.robot_id, draft.kind, exc)

    async def _on_visualization(self, v: _Vehicle, vis: VdaVisualization) -> None:
        pos = vis.agvPosition
        on_position = getattr(self.listener, "on_position", None)
        if pos is None or on_position is None:
            return
        await on_position(v.robot_id, Pose(x_m=pos.x, y_m=pos.y, yaw_rad=pos.theta))
        if self.latency_probe is not None:
            self.latency_probe("visualization", time.time() - _epoch_s(vis.timestamp))

    # -- sending -----------------------------------------------------------------------------

    def _online(self, robot_id: str) -> _Vehicle:
        v = self._vehicles.get(robot_id)
        if v is None or not v.online or self._client is None:
            raise AgentNotConnected(robot_id)
        return v

    async def _request(self, v: _Vehicle, action: Action, *, force: bool = False) -> None:
        body = instant_actions(v.headers.header("instantActions"), [action]).wire()
        if v.headers.version.startswith("2.0."):
            body["instantActions"] = body["actions"]  # vda-5050-lib 1.4 reads the 1.1 name
        await self._publish(v, "instantActions", body, force=force)

    async def _publish(
        self, v: _Vehicle, name: TopicName, body: dict[str, object], *, force: bool = False
    ) -> None:
        client = self._client
        if client is None or not (v.online or force):
            raise AgentNotConnected(v.robot_id)
        topic = self.settings.namespace.topic(v.manufacturer, v.robot_id, name)
        try:
            await client.publish(topic, json.dumps(body, separators=(",", ":")), qos=1)
        except aiomqtt.MqttError:
            raise AgentNotConnected(v.robot_id) from None


def _active(state: VdaState, order: Order | None) -> bool:
    """The vehicle still runs an order (the standard's test: nodes, edges or actions left)."""
    if state.nodeStates or state.edgeStates or state.driving:
        return True
    ids = {a.action_id for n in order.nodes for a in n.actions} if order is not None else set()
    return any(a.actionId in ids and a.actionStatus not in TERMINAL for a in state.actionStates)


def _epoch_s(timestamp: str) -> float:
    from datetime import datetime

    return datetime.fromisoformat(timestamp.replace("Z", "+00:00")).timestamp()


def _first(exc: Exception) -> str:
    if isinstance(exc, ValidationError):
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        return f"{where}: {err['msg']}"
    return str(exc)
