"""The real agent link client against the real hub on loopback uvicorn."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import dataclass, field

import pytest
from link_loopback import LoopbackDispatcher, RecordingListener, Tokens

from protocol.agent_link import (
    Event,
    Hello,
    InstantAction,
    NodePosition,
    Order,
    OrderNode,
    OrderProgress,
    Pose,
    State,
)
from robot_agent.link_client import AgentLinkClient, LinkClientSettings, LinkClosedError


@dataclass
class AgentSide:
    """A minimal agent behind the client: reports a fixed state, records what it is told."""

    state: State | None = None
    progress: OrderProgress | None = None
    orders: list[Order] = field(default_factory=list)
    actions: list[InstantAction] = field(default_factory=list)

    def current_state(self) -> State | None:
        return self.state

    def current_progress(self) -> OrderProgress | None:
        return self.progress

    async def on_order(self, order: Order) -> None:
        self.orders.append(order)

    async def on_instant_action(self, action: InstantAction) -> None:
        self.actions.append(action)


QUIET = LinkClientSettings(state_rate_hz=0, heartbeat_interval_s=0.1, backoff_initial_s=0.05)


@asynccontextmanager
async def running(client: AgentLinkClient) -> AsyncIterator[asyncio.Task[None]]:
    task = asyncio.create_task(client.run())
    try:
        yield task
    finally:
        await client.close()
        await asyncio.wait_for(task, 3.0)


def one_node_order(order_id: str = "o1") -> Order:
    node = OrderNode(
        node_id="n0",
        sequence_id=0,
        kind="station",
        station="Ward A",
        position=NodePosition(x_m=1.0, y_m=2.0, yaw_rad=0.0, lane_id="red", s_m=1.0),
    )
    return Order(order_id=order_id, nodes=[node])


async def test_a_bad_token_stops_the_client_for_good(dispatcher: LoopbackDispatcher) -> None:
    client = AgentLinkClient(dispatcher.url, "r1", "not-a-token", AgentSide(), settings=QUIET)
    with pytest.raises(LinkClosedError) as err:
        await asyncio.wait_for(client.run(), 3.0)
    assert err.value.code == 4401


async def test_a_token_of_another_robot_is_forbidden(
    dispatcher: LoopbackDispatcher, tokens: Tokens
) -> None:
    client = AgentLinkClient(dispatcher.url, "r1", tokens.r2, AgentSide(), settings=QUIET)
    with pytest.raises(LinkClosedError) as err:
        await asyncio.wait_for(client.run(), 3.0)
    assert (err.value.code, err.value.reason) == (4403, "this token is for robot 'r2', not 'r1'")


async def test_orders_and_instant_actions_reach_the_agent(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    agent = AgentSide(
        progress=OrderProgress(
            order_id="o0", order_update_id=1, last_node_index=2, last_node_id="n2"
        )
    )
    client = AgentLinkClient(dispatcher.url, "r1", tokens.r1, agent, settings=QUIET)
    async with running(client):
        await client.wait_connected(3.0)
        await listener.wait_for(lambda: listener.kinds() == ["connect"])
        (hello,) = listener.of("connect")
        assert isinstance(hello, Hello) and hello.progress == agent.progress
        order = one_node_order()
        await dispatcher.hub.send_order("r1", order)
        pause = InstantAction(action_id="p1", action_type="pause", reason="staff request")
        await dispatcher.hub.send_instant_action("r1", pause)
        await listener.wait_for(lambda: len(agent.actions) == 1)
        assert agent.orders == [order]
        assert agent.actions == [pause]


async def test_state_streams_at_about_5_hz(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    state = State(
        robot_id="r1",
        pose=Pose(x_m=3.0, y_m=4.0, yaw_rad=0.5),
        mode="standalone",
        battery_soc=0.8,
        speed_mps=0.4,
        cross_track_m=-0.02,
        driving=True,
    )
    client = AgentLinkClient(dispatcher.url, "r1", tokens.r1, AgentSide(state=state))
    async with running(client):
        await client.wait_connected(3.0)
        await listener.wait_for(lambda: len(listener.of("state")) >= 1)
        first = len(listener.of("state"))
        await asyncio.sleep(1.0)
        per_second = len(listener.of("state")) - first
    assert 3 <= per_second <= 7
    assert listener.of("state")[-1] == state


async def test_events_sent_while_the_dispatcher_is_down_are_replayed_once(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    client = AgentLinkClient(dispatcher.url, "r1", tokens.r1, AgentSide(), settings=QUIET)
    async with running(client):
        await client.wait_connected(3.0)
        await client.send_event("arrived", order_id="o1", node_id="n1", station="Ward A")
        await client.send_event("docked", order_id="o1", node_id="n1")
        await listener.wait_for(lambda: len(listener.of("event")) == 2)
        await listener.wait_for(lambda: not client.unacked_events)

        await dispatcher.stop()  # the dispatcher restarts; the hub keeps its memory
        await listener.wait_for(lambda: not client.connected)
        await client.send_event("arrived", order_id="o1", node_id="n2")
        await client.send_event("undocked", order_id="o1", node_id="n2")
        await client.send_event("completed", order_id="o1")
        assert [e.seq for e in client.unacked_events] == [3, 4, 5]

        await dispatcher.start()
        await listener.wait_for(lambda: len(listener.of("event")) >= 5, timeout_s=5.0)
        await listener.wait_for(lambda: not client.unacked_events)
    events = listener.of("event")
    assert [e.seq for e in events] == [1, 2, 3, 4, 5]  # type: ignore[attr-defined]
    assert [e.kind for e in events] == ["arrived", "docked", "arrived", "undocked", "completed"]  # type: ignore[attr-defined]
    assert all(isinstance(e, Event) and e.agent_session == client.agent_session for e in events)
    assert client.connections == 2
    assert listener.kinds()[:4] == ["connect", "event", "event", "disconnect"]


async def test_heartbeats_keep_a_quiet_agent_online(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    client = AgentLinkClient(dispatcher.url, "r1", tokens.r1, AgentSide(), settings=QUIET)
    async with running(client):
        await client.wait_connected(3.0)
        await asyncio.sleep(1.5)  # 2.5 heartbeat timeouts without state frames
        assert dispatcher.hub.is_connected("r1")
        assert listener.kinds() == ["connect"]


async def test_an_agent_without_heartbeats_is_disconnected_and_reconnects(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    mute = LinkClientSettings(state_rate_hz=0, heartbeat_interval_s=0, backoff_initial_s=0.05)
    client = AgentLinkClient(dispatcher.url, "r1", tokens.r1, AgentSide(), settings=mute)
    async with running(client):
        await listener.wait_for(lambda: "disconnect" in listener.kinds(), timeout_s=3.0)
        await listener.wait_for(lambda: client.last_close is not None)
        assert client.last_close == (4408, "heartbeat timeout: nothing received for 0.6 s")
        await listener.wait_for(
            lambda: listener.kinds()[:3] == ["connect", "disconnect", "connect"]
        )
    assert client.connections >= 2


async def test_close_says_offline(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    client = AgentLinkClient(dispatcher.url, "r1", tokens.r1, AgentSide(), settings=QUIET)
    async with running(client):
        await client.wait_connected(3.0)
    await listener.wait_for(lambda: listener.kinds() == ["connect", "disconnect"])
    assert dispatcher.hub.connection_state("r1") == "offline"
    assert not dispatcher.hub.is_connected("r1")


def test_a_bad_dispatcher_url_is_refused_naming_it() -> None:
    with pytest.raises(ValueError, match=r"dispatcher URL 'ftp://x' must look like ws://HOST:PORT"):
        AgentLinkClient("ftp://x", "r1", "t", AgentSide())
    client = AgentLinkClient("http://127.0.0.1:8000", "r7", "t", AgentSide())
    assert client.url == "ws://127.0.0.1:8000/api/v1/agents/r7/link"


async def test_close_cuts_a_reconnect_wait_short() -> None:
    slow = LinkClientSettings(backoff_initial_s=5.0, open_timeout_s=0.5)
    client = AgentLinkClient(
        "ws://127.0.0.1:9", "r1", "t", AgentSide(), settings=slow
    )  # nothing listens
    task = asyncio.create_task(client.run())
    await asyncio.sleep(0.3)  # refused, now waiting ~5 s before the next attempt
    assert not client.connected
    loop = asyncio.get_running_loop()
    started = loop.time()
    await client.close()
    await asyncio.wait_for(task, 2.0)
    assert loop.time() - started < 1.0
