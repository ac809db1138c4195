"""The real agent link client against the real hub on loopback uvicorn."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import dataclass, field

import pytest
from link_loopback import FAST_LINK, LoopbackDispatcher, RecordingListener, Tokens, until
from manual_clock import ManualClock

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


async def test_state_streams_at_5_hz(
    clocked_dispatcher: LoopbackDispatcher,
    clock: ManualClock,
    tokens: Tokens,
    listener: RecordingListener,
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
    url = clocked_dispatcher.url
    client = AgentLinkClient(url, "r1", tokens.r1, AgentSide(state=state), clock=clock)
    async with running(client):
        await client.wait_connected(3.0)
        await listener.wait_for(lambda: len(listener.of("state")) == 1)  # the first at once
        for sent in range(2, 7):  # one second of the link's clock: five more, 0.2 s apart
            await clock.advance(0.2)
            await listener.wait_for(lambda sent=sent: len(listener.of("state")) == sent)
        assert clock.now_s + 0.2 in clock.deadlines()  # and the next one is due 0.2 s on
    assert len(listener.of("state")) == 6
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
    clocked_dispatcher: LoopbackDispatcher,
    clock: ManualClock,
    tokens: Tokens,
    listener: RecordingListener,
) -> None:
    url = clocked_dispatcher.url
    client = AgentLinkClient(url, "r1", tokens.r1, AgentSide(), settings=QUIET, clock=clock)

    def both_beats_armed() -> bool:
        # the hub's heartbeat sender and the agent's, each due one interval from now; the
        # agent arms its own only once the hello's ack has reached it, which can come after
        # the hub has reported the connect
        due = clock.now_s + QUIET.heartbeat_interval_s
        return sum(abs(t.deadline_s - due) < 1e-9 for t in clock.pending()) == 2

    async with running(client):
        await listener.wait_for(lambda: listener.kinds() == ["connect"])
        for _ in range(15):  # 1.5 s of the link's clock: 2.5 heartbeat timeouts, no states
            await until(both_beats_armed, "both ends to arm their next heartbeat")
            await clock.advance(QUIET.heartbeat_interval_s)
            heard = clock.now_s + FAST_LINK.heartbeat_timeout_s  # the hub's timer, re-armed
            await until(
                lambda heard=heard: any(abs(d - heard) < 1e-9 for d in clock.deadlines()),
                "the hub to hear a beat",
            )
        assert clocked_dispatcher.hub.is_connected("r1")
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


async def test_close_cuts_a_reconnect_wait_short(clock: ManualClock) -> None:
    slow = LinkClientSettings(backoff_initial_s=5.0, open_timeout_s=0.5)
    client = AgentLinkClient(
        "ws://127.0.0.1:9", "r1", "t", AgentSide(), settings=slow, clock=clock
    )  # nothing listens
    task = asyncio.create_task(client.run())
    await until(lambda: bool(clock.pending()), "the refused client to wait")
    (wait,) = clock.pending()
    assert 4.0 <= wait.duration_s <= 6.0  # 5 s, jittered by 20 %
    assert not client.connected
    await client.close()
    await asyncio.wait_for(task, 2.0)
    assert clock.now_s == 0.0  # run() returned with none of the wait gone by


async def test_reconnect_waits_double_up_to_the_cap_with_20_percent_jitter(
    clock: ManualClock,
) -> None:
    backoff = LinkClientSettings(backoff_initial_s=0.2, backoff_max_s=1.0, open_timeout_s=0.5)
    client = AgentLinkClient(
        "ws://127.0.0.1:9", "r1", "t", AgentSide(), settings=backoff, clock=clock
    )  # nothing listens: every attempt is refused at once
    task = asyncio.create_task(client.run())
    waits: list[float] = []
    try:
        for _ in range(5):
            await until(lambda: bool(clock.pending()), "the next reconnect wait")
            (wait,) = clock.pending()
            waits.append(wait.duration_s)
            await clock.advance_to(wait.deadline_s)
    finally:
        await client.close()
        await asyncio.wait_for(task, 2.0)
    ratios = [w / nominal for w, nominal in zip(waits, [0.2, 0.4, 0.8, 1.0, 1.0], strict=True)]
    assert all(0.8 - 1e-9 <= r <= 1.2 + 1e-9 for r in ratios), waits


async def test_an_agent_given_several_dispatchers_moves_to_the_next_one_that_answers(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener, clock: ManualClock
) -> None:
    dead = "ws://127.0.0.1:9"  # nothing listens: a replica that died
    client = AgentLinkClient(
        [dead, dispatcher.url], "r1", tokens.r1, AgentSide(), settings=QUIET, clock=clock
    )
    assert client.url == "ws://127.0.0.1:9/api/v1/agents/r1/link"
    async with running(client):
        await until(lambda: bool(clock.pending()), "the refused first attempt to wait")
        (wait,) = clock.pending()
        assert 0.04 <= wait.duration_s <= 0.06  # one round not yet tried: no doubling
        assert client.url == dispatcher.link("r1")  # the next one, tried after the wait
        await clock.advance_to(wait.deadline_s)
        await client.wait_connected(3.0)
        await listener.wait_for(lambda: listener.kinds() == ["connect"])
    assert client.connections == 1


def test_an_empty_list_of_dispatchers_is_refused() -> None:
    with pytest.raises(ValueError, match="dispatcher URL: give at least one"):
        AgentLinkClient([], "r1", "t", AgentSide())
