"""The agent's VDA 5050 link: the same face as ``AgentLinkClient``, over an MQTT broker.

``VdaLinkClient.run()`` keeps one MQTT session to the broker until ``close()``:

- its last will is the retained ``connection`` message CONNECTIONBROKEN; on
  connecting it publishes ONLINE (retained) and its factsheet, and on ``close()``
  OFFLINE, as VDA 5050 2.1 section 6.14 asks;
- orders (``order`` topic) go to the ``LinkHandler`` as TowFleet orders: an order
  TowFleet wrote maps back exactly, another vendor's is planned on the robot's
  map (``robot_agent.vda5050_orders``); a refused one stays out and the state says
  why (errors ``validationError`` / ``noRouteError`` / ``orderUpdateError``);
- instant actions (``instantActions``) go to the handler, with their outcome in
  the state's ``actionStates``; ``stateRequest`` and ``factsheetRequest`` are
  answered at once;
- the mission's events (``send_event``) advance the VDA view of the order
  (``protocol.vda5050.vehicle_view``) and publish a state at once; otherwise a
  state goes out every ``1 / state_rate_hz`` s and a visualization at
  ``visualization_rate_hz``.

Nothing is replayed after a reconnect: VDA 5050 state is whole each time, so the
next state tells the master everything the lost ones did.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import random
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import aiomqtt
from pydantic import ValidationError

from protocol.agent_link import (
    EventKind,
    InstantAction,
    ObstacleKind,
    Order,
    Point,
    Pose,
    State,
    Telemetry,
)
from protocol.hospital_map import HospitalMap
from protocol.robot import RobotSpec
from protocol.vda5050.actions import INSTANT_FROM_VDA, REPORT_REQUESTS
from protocol.vda5050.broker import Broker
from protocol.vda5050.factsheet import factsheet
from protocol.vda5050.messages import (
    VDA_VERSION,
    Action,
    VdaError,
    VdaInstantActions,
    VdaOrder,
)
from protocol.vda5050.orders import VdaOrderError, from_vda_order, is_towfleet_order
from protocol.vda5050.topics import DEFAULT_MANUFACTURER, HeaderCounter, TopicName, VdaNamespace
from protocol.vda5050.updates import begins_at_base_end, stitch_update
from protocol.vda5050.vehicle_view import OrderView, vda_state
from protocol.vda5050.wire import visualization_body
from robot_agent.link_client import LinkHandler
from robot_agent.vda5050_orders import plan_foreign_order
from routing import planner_for

log = logging.getLogger("towfleet.agent.vda5050")
StationLane = Callable[[str], tuple[str, float]]


@dataclass(frozen=True)
class VdaClientSettings:
    namespace: VdaNamespace = field(default_factory=VdaNamespace)
    manufacturer: str = DEFAULT_MANUFACTURER
    map_id: str | None = None  # default: the map's name
    version: str = VDA_VERSION  # header version written (a 2.0 master may need "2.0.0")
    state_rate_hz: float = 1.0  # [Hz] state without changes (the standard: at least every 30 s)
    visualization_rate_hz: float = 10.0  # [Hz] position only
    keepalive_s: int = 5  # [s] MQTT keepalive: a silent robot's will fires after 1.5x this
    backoff_initial_s: float = 0.2  # [s]
    backoff_max_s: float = 5.0  # [s]


class VdaLinkClient:
    """One robot's VDA 5050 link over MQTT; see the module docstring."""

    def __init__(
        self,
        broker: Broker,
        robot_id: str,
        handler: LinkHandler,
        *,
        hospital: HospitalMap,
        spec: RobotSpec,
        settings: VdaClientSettings | None = None,
    ) -> None:
        self.broker = broker
        self.robot_id = robot_id
        self.settings = s = settings or VdaClientSettings()
        self.map_id = s.map_id or hospital.name
        self.view = OrderView()
        self.errors: deque[str] = deque(maxlen=20)  # refused orders and actions, for diagnostics
        self.connections = 0
        self.last_close: tuple[int, str] | None = None
        self.published: deque[tuple[str, dict[str, object]]] | None = None  # tests: record
        self._handler = handler
        self._hospital = hospital
        self._spec = spec
        self._headers = HeaderCounter(s.manufacturer, robot_id, version=s.version)
        self._client: aiomqtt.Client | None = None
        self._connected = asyncio.Event()
        self._closing = asyncio.Event()
        self._changed = asyncio.Event()
        self._cancels: list[str] = []  # cancelOrder actions waiting for the executor's word
        self._planned_from: tuple[str, Pose] | None = None  # a third-party order's start pose

    # -- the AgentLinkClient face ------------------------------------------------------

    @property
    def connected(self) -> bool:
        return self._connected.is_set()

    @property
    def unacked_events(self) -> tuple[object, ...]:
        return ()

    async def wait_connected(self, timeout_s: float) -> None:
        await asyncio.wait_for(self._connected.wait(), timeout_s)

    async def send_event(
        self,
        kind: EventKind,
        *,
        order_id: str | None = None,
        node_id: str | None = None,
        station: str | None = None,
        reason: str | None = None,
        pose: Pose | None = None,
        tag_id: int | None = None,
        obstacle: ObstacleKind | None = None,
        blocked_for_s: float | None = None,
        obstacle_at: Point | None = None,
    ) -> None:
        """A mission event: the VDA view advances and a state goes out now (the
        protective field's ``blocked`` shows as a warning in the state's errors)."""
        order = self.view.order
        if order is None or order_id != order.orderId:
            return
        at = (obstacle_at.x_m, obstacle_at.y_m) if obstacle_at is not None else None
        self.view.on_event(
            kind, node_id, reason, obstacle=obstacle, blocked_for_s=blocked_for_s, obstacle_at=at
        )
        if kind == "cancelled":
            for action_id in self._cancels:
                self.view.instant_done(action_id, "cancelOrder", "FINISHED", reason)
            self._cancels.clear()
        self._changed.set()

    async def send_telemetry(self, telemetry: Telemetry) -> bool:
        """VDA 5050 has no topic for camera thumbnails: nothing is sent."""
        return False

    async def close(self) -> None:
        """Publish OFFLINE (retained), disconnect, and make ``run()`` return."""
        self._closing.set()
        client = self._client
        if client is not None and self.connected:
            with contextlib.suppress(aiomqtt.MqttError):
                await self._publish(client, "connection", {"connectionState": "OFFLINE"},
                                    qos=1, retain=True)  # fmt: skip

    async def run(self) -> None:
        backoff_s = self.settings.backoff_initial_s
        while not self._closing.is_set():
            linked = await self._connect_once()
            if self._closing.is_set():
                break
            backoff_s = self.settings.backoff_initial_s if linked else backoff_s
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._closing.wait(), backoff_s * random.uniform(0.8, 1.2))
            backoff_s = min(self.settings.backoff_max_s, backoff_s * 2.0)

    # -- one session -----------------------------------------------------------------------

    def _topic(self, name: TopicName) -> str:
        return self.settings.namespace.topic(self.settings.manufacturer, self.robot_id, name)

    async def _connect_once(self) -> bool:
        broken = {**self._headers.header("connection"), "connectionState": "CONNECTIONBROKEN"}
        will = aiomqtt.Will(self._topic("connection"), json.dumps(broken), qos=1, retain=True)
        try:
            async with aiomqtt.Client(
                **self.broker.client_kwargs(),
                identifier=f"towfleet-{self.robot_id}",
                keepalive=self.settings.keepalive_s,
                will=will,
            ) as client:
                self._client = client
                await self._session(client)
                return True
        except aiomqtt.MqttError as exc:
            self.last_close = (1006, str(exc))
            log.info("broker %s: %s", self.broker, exc)
        finally:
            self._client = None
            self._connected.clear()
        return self.connections > 0

    async def _session(self, client: aiomqtt.Client) -> None:
        await client.subscribe([(self._topic("order"), 1), (self._topic("instantActions"), 1)])
        await self._publish(client, "connection", {"connectionState": "ONLINE"}, qos=1, retain=True)
        await self._publish_factsheet(client)
        self._connected.set()
        self.connections += 1
        log.info("VDA 5050 link up on %s as %s", self.broker, self._topic("state"))
        helpers = [asyncio.create_task(self._states(client)),
                   asyncio.create_task(self._visualizations(client))]  # fmt: skip
        receive = asyncio.create_task(self._receive(client))
        closing = asyncio.create_task(self._closing.wait())
        try:
            done, _ = await asyncio.wait({receive, closing}, return_when=asyncio.FIRST_COMPLETED)
            if receive in done:
                receive.result()  # the broker went away: MqttError to the reconnect loop
        finally:
            for task in (*helpers, receive, closing):
                task.cancel()

    async def _receive(self, client: aiomqtt.Client) -> None:
        async for message in client.messages:
            raw = message.payload if isinstance(message.payload, bytes) else b""
            topic = str(message.topic)
            try:
                if topic.endswith("/order"):
                    await self._on_order(VdaOrder.model_validate_json(raw))
                else:
                    await self._on_instant_actions(
                        client, VdaInstantActions.model_validate_json(raw)
                    )
            except ValidationError as exc:
                err = exc.errors()[0]
                where = ".".join(str(p) for p in err["loc"])
                self._refuse("validationError", f"{topic.rsplit('/', 1)[-1]}.{where}: {err['msg']}")
            self._changed.set()

    # -- orders and actions ----------------------------------------------------------------

    async def _on_order(self, order: VdaOrder) -> None:
        current = self.view.order
        if current is not None and current.orderId == order.orderId:
            if order.orderUpdateId == current.orderUpdateId:
                return  # the same order again: the standard says ignore it
            if order.orderUpdateId < current.orderUpdateId:
                self._refuse("orderUpdateError", f"orderUpdateId {order.orderUpdateId} is older "
                             f"than {current.orderUpdateId}", order.orderId)  # fmt: skip
                return
            try:  # an update begins at the base's end: the order made whole again
                order = stitch_update(current, order)
            except VdaOrderError as exc:
                self._refuse("orderUpdateError", str(exc), order.orderId)
                return
        new_order = current is None or current.orderId != order.orderId
        stitches = current is not None and begins_at_base_end(current, order)
        if new_order and self._busy() and not stitches:
            active = current.orderId if current else ""
            self._refuse("orderUpdateError", f"order {order.orderId} does not extend the active "
                         f"order {active}: cancel it first (cancelOrder)", order.orderId)  # fmt: skip
            return
        try:
            tf_order, node_ids = self._towfleet_order(order)
        except VdaOrderError as exc:
            kind = "noRouteError" if "no route" in str(exc) else "validationError"
            self._refuse(kind, str(exc), order.orderId)
            return
        self.view.start(order, node_ids)
        await self._handler.on_order(tf_order)

    def _busy(self) -> bool:
        """An active order (VDA 5050: nodes or edges left to traverse)."""
        nodes, edges = self.view.remaining()
        return bool(nodes or edges)

    def _towfleet_order(self, order: VdaOrder) -> tuple[Order, dict[str, str]]:
        if is_towfleet_order(order):
            tf = from_vda_order(order, station_lane=self._station_lane)
            return tf, {n.node_id: n.node_id for n in tf.nodes}
        state = self._handler.current_state()
        if state is None:
            raise VdaOrderError("order: the robot does not know where it is yet")
        # an update is planned from where the order began, so the part driven already
        # plans to the same nodes and the executor goes on from the node it reached
        if self._planned_from is None or self._planned_from[0] != order.orderId:
            self._planned_from = (order.orderId, state.pose)
        return plan_foreign_order(order, self._hospital, self._planned_from[1])

    def _station_lane(self, station: str) -> tuple[str, float]:
        try:
            st = self._hospital.station(station)
        except KeyError:
            raise VdaOrderError(f"nodes: unknown station {station!r}") from None
        return st.lane, planner_for(self._hospital).graph.station_at[station][1]

    async def _on_instant_actions(self, client: aiomqtt.Client, message: VdaInstantActions) -> None:
        for action in message.actions:
            await self._instant(client, action)

    async def _instant(self, client: aiomqtt.Client, action: Action) -> None:
        kind = action.actionType
        if kind in REPORT_REQUESTS:
            self.view.instant_done(action.actionId, kind, "FINISHED")
            if kind == "factsheetRequest":
                await self._publish_factsheet(client)
            self._changed.set()  # stateRequest: the state goes out now
            return
        tf_type = INSTANT_FROM_VDA.get(kind)
        if tf_type is None:
            self.view.instant_done(action.actionId, kind, "FAILED", "not supported")
            self._refuse("unsupportedActionType", f"instant action {kind!r} is not supported")
            return
        if tf_type == "cancel" and (self.view.order is None or self.view.done):
            self.view.instant_done(action.actionId, kind, "FAILED", "no order to cancel")
            self._refuse("noOrderToCancel", "cancelOrder: no order is running")
            return
        order_id = self.view.order.orderId if self.view.order else None
        await self._handler.on_instant_action(
            InstantAction(
                action_id=_action_id(action.actionId),
                action_type=tf_type,
                order_id=order_id if tf_type == "cancel" else None,
            )
        )
        if tf_type == "cancel":
            self._cancels.append(action.actionId)
            self.view.instant_done(action.actionId, kind, "RUNNING")
        else:
            self.view.instant_done(action.actionId, kind, "FINISHED")

    def _refuse(self, error_type: str, text: str, order_id: str | None = None) -> None:
        log.warning("robot %s: %s: %s", self.robot_id, error_type, text)
        self.errors.append(f"{error_type}: {text}")
        refs = [{"referenceKey": "orderId", "referenceValue": order_id}] if order_id else None
        error = VdaError.model_validate({"errorType": error_type, "errorLevel": "WARNING",
                                         "errorDescription": text[:500], "errorReferences": refs})  # fmt: skip
        self.view.errors = [*self.view.errors[-7:], error]

    # -- publishing ------------------------------------------------------------------------

    async def _publish(self, client: aiomqtt.Client, name: TopicName, body: dict[str, object],
                       *, qos: int = 0, retain: bool = False) -> None:  # fmt: skip
        message = body if "headerId" in body else {**self._headers.header(name), **body}
        if self.published is not None:
            self.published.append((name, message))
        # QoS 0 is confirmed once written to the socket; waiting for that without a timer
        # (aiomqtt's default 10 s timeout costs a task per message) is safe because a
        # broken session cancels the publishing tasks (``_session``)
        timeout = math.inf if qos == 0 else None
        await client.publish(self._topic(name), json.dumps(message, separators=(",", ":")),
                             qos=qos, retain=retain, timeout=timeout)  # fmt: skip

    async def _publish_factsheet(self, client: aiomqtt.Client) -> None:
        sheet = factsheet(self._spec, self._headers.header("factsheet"))
        await self._publish(client, "factsheet", sheet.wire(), qos=1, retain=True)

    async def _states(self, client: aiomqtt.Client) -> None:
        period_s = 1.0 / self.settings.state_rate_hz
        loop = asyncio.get_running_loop()
        due = loop.time() + period_s
        while True:
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._changed.wait(), max(0.0, due - loop.time()))
            if self._changed.is_set():
                self._changed.clear()  # a change goes out now; the periodic one stays due
            else:
                due = next_tick(due, period_s, loop.time())
            state = self._current_state()
            if state is None:
                continue
            try:
                header = self._headers.header("state")
                body = vda_state(self.view, state, header, map_id=self.map_id).wire()
                await self._publish(client, "state", body)
            except aiomqtt.MqttError:
                continue
            except Exception:  # one bad state must not end the stream
                log.exception("robot %s: state not published", self.robot_id)

    async def _visualizations(self, client: aiomqtt.Client) -> None:
        period_s = 1.0 / self.settings.visualization_rate_hz
        loop = asyncio.get_running_loop()
        due = loop.time()
        while True:
            due = next_tick(due, period_s, loop.time())
            await asyncio.sleep(due - loop.time())
            state = self._current_state()
            if state is None:
                continue
            header = self._headers.header("visualization")
            body = visualization_body(state, header, map_id=self.map_id)
            with contextlib.suppress(aiomqtt.MqttError):
                await self._publish(client, "visualization", body)

    def _current_state(self) -> State | None:
        try:
            return self._handler.current_state()
        except Exception:
            log.exception("agent failed to report its state")
            return None


def next_tick(due: float, period_s: float, now: float) -> float:
    """The tick after ``due`` on a fixed rate that keeps its phase.

    Ticks missed while the loop was late are skipped, not sent in a burst, and the
    next one stays on the original grid: a late loop must not move every link's ticks
    to the same moment, or a process holding many links (``bench link``) would
    publish them all at once from then on."""
    due += period_s
    if due < now:
        due += math.ceil((now - due) / period_s) * period_s
    return due


def _action_id(value: str) -> str:
    """A VDA action id as a TowFleet identifier (letters, digits, _ . : -, 64 at most)."""
    cleaned = "".join(c if c.isalnum() or c in "_.:-" else "_" for c in value)[:64]
    return cleaned if cleaned[:1].isalnum() else f"a{cleaned}"[:64]
