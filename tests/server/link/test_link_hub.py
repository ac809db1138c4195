"""The hub on a real uvicorn, driven by hand-written frames (a raw WebSocket peer).

These pin the wire behaviour: close codes, the hello's ack, de-duplication of
replayed events, error frames, heartbeat timeout, link replacement.
"""

from __future__ import annotations

import asyncio

import pytest
from link_loopback import FAST_LINK, LoopbackDispatcher, RecordingListener, Tokens, until
from manual_clock import ManualClock
from raw_link import close_code, open_link, recv, send
from websockets.asyncio.client import connect

from protocol.agent_link import (
    Ack,
    Event,
    Hello,
    InstantAction,
    LinkError,
    Pose,
    State,
)
from server.link import AgentNotConnected


def hello(robot_id: str = "r1", session: str = "sess1") -> Hello:
    return Hello(robot_id=robot_id, agent_version="test/1", agent_session=session)


def event(seq: int, kind: str = "arrived", session: str = "sess1") -> Event:
    return Event.model_validate(
        {"robot_id": "r1", "agent_session": session, "seq": seq, "kind": kind, "node_id": f"n{seq}"}
    )


async def test_no_token_is_closed_4401(dispatcher: LoopbackDispatcher) -> None:
    ws = await open_link(dispatcher.link("r1"), None)
    assert await close_code(ws) == (4401, "a valid bearer token is required")


async def test_unknown_token_is_closed_4401(dispatcher: LoopbackDispatcher) -> None:
    ws = await open_link(dispatcher.link("r1"), "tft_aaaaaaaaaaaa_" + "x" * 43)
    assert (await close_code(ws))[0] == 4401


async def test_another_robots_token_is_closed_4403(
    dispatcher: LoopbackDispatcher, tokens: Tokens
) -> None:
    ws = await open_link(dispatcher.link("r1"), tokens.r2)
    assert await close_code(ws) == (4403, "this token is for robot 'r2', not 'r1'")


async def test_staff_token_is_closed_4403(dispatcher: LoopbackDispatcher, tokens: Tokens) -> None:
    ws = await open_link(dispatcher.link("r1"), tokens.staff)
    assert await close_code(ws) == (4403, "the agent link needs an agent token, not a staff token")


async def test_query_token_and_hello_get_an_ack(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    ws = await connect(f"{dispatcher.link('r1')}?token={tokens.r1}", proxy=None)
    await send(ws, hello())
    ack = await recv(ws)
    assert ack == Ack(agent_session="sess1", up_to_seq=0, timestamp=ack.timestamp)
    await listener.wait_for(lambda: listener.kinds() == ["connect"])
    assert dispatcher.hub.is_connected("r1")
    assert dispatcher.hub.connection_state("r1") == "online"
    await ws.close()


async def test_hello_for_another_robot_is_refused_naming_the_field(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    ws = await open_link(dispatcher.link("r1"), tokens.r1)
    await send(ws, hello(robot_id="r2"))
    error = await recv(ws)
    assert isinstance(error, LinkError)
    assert error.reason == "hello.robot_id 'r2' is not this link's robot 'r1'"
    assert (await close_code(ws))[0] == 4400
    assert listener.calls == []


async def test_a_state_before_hello_is_refused(
    dispatcher: LoopbackDispatcher, tokens: Tokens
) -> None:
    ws = await open_link(dispatcher.link("r1"), tokens.r1)
    state = State(robot_id="r1", pose=Pose(x_m=1, y_m=2, yaw_rad=0), mode="idle", battery_soc=0.9)
    await send(ws, state)
    await recv(ws)  # the error frame
    assert await close_code(ws) == (4400, "the first frame must be a hello, not 'state'")


async def test_replayed_events_are_applied_once_and_reacked(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    ws = await open_link(dispatcher.link("r1"), tokens.r1)
    await send(ws, hello())
    acks = [await recv(ws)]
    for seq in (1, 1, 2):
        await send(ws, event(seq))
        acks.append(await recv(ws))
    assert [a.up_to_seq for a in acks if isinstance(a, Ack)] == [0, 1, 1, 2]
    await ws.close()
    await listener.wait_for(lambda: "disconnect" in listener.kinds())

    # Same agent session on a new link: the hub says 2 are applied; 2 again is a duplicate.
    ws = await open_link(dispatcher.link("r1"), tokens.r1)
    await send(ws, hello())
    assert (await recv(ws)).up_to_seq == 2  # type: ignore[union-attr]
    await send(ws, event(2))
    await send(ws, event(3))
    assert [(await recv(ws)).up_to_seq for _ in range(2)] == [2, 3]  # type: ignore[union-attr]
    assert [e.seq for e in listener.of("event")] == [1, 2, 3]  # type: ignore[attr-defined]
    await ws.close()


async def test_a_new_agent_session_starts_counting_again(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    for session in ("boot-a", "boot-b"):  # the agent restarted between the two links
        ws = await open_link(dispatcher.link("r1"), tokens.r1)
        await send(ws, hello(session=session))
        assert (await recv(ws)).up_to_seq == 0  # type: ignore[union-attr]
        await send(ws, event(1, session=session))
        assert (await recv(ws)).up_to_seq == 1  # type: ignore[union-attr]
        await ws.close()
    sessions = [e.agent_session for e in listener.of("event")]  # type: ignore[attr-defined]
    assert sessions == ["boot-a", "boot-b"]


async def test_a_bad_frame_gets_an_error_naming_the_field_and_the_link_stays(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    ws = await open_link(dispatcher.link("r1"), tokens.r1)
    await send(ws, hello())
    await recv(ws)
    await ws.send(
        '{"type": "state", "protocol_version": "1.0", "robot_id": "r1", "mode": "idle",'
        ' "pose": {"x_m": 0, "y_m": 0, "yaw_rad": 0}, "battery_soc": 1.7}'
    )
    error = await recv(ws)
    assert isinstance(error, LinkError)
    assert (error.code, error.field) == ("invalid_message", "state.battery_soc")
    assert "less than or equal to 1" in error.reason
    await send(ws, InstantAction(action_id="a1", action_type="pause"))  # wrong direction
    error = await recv(ws)
    assert isinstance(error, LinkError)
    assert error.code == "unexpected_message"
    await send(ws, event(1))
    assert isinstance(await recv(ws), Ack)
    assert len(listener.of("event")) == 1
    await ws.close()


async def test_silence_past_the_timeout_disconnects(
    clocked_dispatcher: LoopbackDispatcher,
    clock: ManualClock,
    tokens: Tokens,
    listener: RecordingListener,
) -> None:
    dispatcher = clocked_dispatcher
    timeout_s = FAST_LINK.heartbeat_timeout_s  # 0.6 s
    ws = await open_link(dispatcher.link("r1"), tokens.r1)
    await send(ws, hello())
    await recv(ws)
    await listener.wait_for(lambda: listener.kinds() == ["connect"])  # silent from t = 0
    await clock.advance(0.5)
    await send(ws, event(1))  # any frame restarts the timer
    assert isinstance(await recv(ws), Ack)
    restarted = clock.now_s + timeout_s
    await until(lambda: restarted in clock.deadlines(), "the hub to restart its timer")
    await clock.advance(timeout_s - 0.01)
    assert dispatcher.hub.is_connected("r1") and "disconnect" not in listener.kinds()
    await clock.advance(0.02)
    await listener.wait_for(lambda: "disconnect" in listener.kinds(), timeout_s=3.0)
    assert not dispatcher.hub.is_connected("r1")
    assert dispatcher.hub.connection_state("r1") == "connection_broken"
    code, reason = await close_code(ws)
    assert (code, reason) == (4408, "heartbeat timeout: nothing received for 0.6 s")
    with pytest.raises(AgentNotConnected, match="robot 'r1' has no open agent link"):
        await dispatcher.hub.send_instant_action(
            "r1", InstantAction(action_id="x", action_type="pause")
        )


async def test_a_newer_link_replaces_the_older_one(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    old = await open_link(dispatcher.link("r1"), tokens.r1)
    await send(old, hello(session="s-old"))
    await recv(old)
    new = await open_link(dispatcher.link("r1"), tokens.r1)
    await send(new, hello(session="s-new"))
    await recv(new)
    assert (await close_code(old))[0] == 4409
    await asyncio.sleep(0.1)
    assert listener.kinds() == ["connect", "connect"]  # no disconnect: the robot stayed online
    assert dispatcher.hub.is_connected("r1")
    await new.close()


async def test_a_failing_listener_gets_the_event_again_after_reconnect(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    listener.fail_event_seqs.add(1)
    ws = await open_link(dispatcher.link("r1"), tokens.r1)
    await send(ws, hello())
    await recv(ws)
    await send(ws, event(1))
    assert await close_code(ws) == (1011, "event 1 not applied; send it again")
    ws = await open_link(dispatcher.link("r1"), tokens.r1)
    await send(ws, hello())
    assert (await recv(ws)).up_to_seq == 0  # type: ignore[union-attr]
    await send(ws, event(1))
    assert (await recv(ws)).up_to_seq == 1  # type: ignore[union-attr]
    assert [e.seq for e in listener.of("event")] == [1]  # type: ignore[attr-defined]
    await ws.close()


async def test_json_nested_too_deeply_gets_an_error_frame_and_the_link_stays(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    ws = await open_link(dispatcher.link("r1"), tokens.r1)
    await send(ws, hello())
    await recv(ws)
    await ws.send("[" * 20_000 + "]" * 20_000)
    error = await recv(ws)
    assert isinstance(error, LinkError)
    assert (error.code, error.field, error.reason) == (
        "invalid_message",
        "(frame)",
        "JSON nested too deeply",
    )
    await send(ws, event(1))
    assert isinstance(await recv(ws), Ack)
    assert len(listener.of("event")) == 1
    await ws.close()


async def test_json_nested_too_deeply_as_the_first_frame_is_closed_4400(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    ws = await open_link(dispatcher.link("r1"), tokens.r1)
    await ws.send("[" * 20_000 + "]" * 20_000)
    error = await recv(ws)
    assert isinstance(error, LinkError)
    assert error.reason == "(frame): JSON nested too deeply"
    assert await close_code(ws) == (4400, "(frame): JSON nested too deeply")
    assert listener.calls == []
