"""The agent process's link side: state frames, order progress, events in order."""

from __future__ import annotations

import asyncio

import pytest
from mission_kit import CorridorRide

from protocol.agent_link import InstantAction, State
from robot_agent.agent import RobotAgent
from robot_agent.mission.states import MissionState


def agent_on(ride: CorridorRide) -> RobotAgent:
    agent = RobotAgent(
        "r1",
        ride.hw,
        ride.hospital,
        ride.world.spec,
        dispatcher_url="ws://127.0.0.1:9",  # never connected here: events stay buffered
        token="unused",
    )
    agent.executor = ride.executor
    return agent


def test_state_frames_validate_and_carry_the_order_progress() -> None:
    ride = CorridorRide(seed=7)
    agent = agent_on(ride)
    ride.run_until(lambda: ride.world.truth.robot_pose("r1").x_m > 5.0, max_s=30.0)
    state = agent.current_state()
    assert isinstance(state, State)
    State.model_validate(state.model_dump())  # a frame the dispatcher accepts
    assert state.order_id == ride.order.order_id and state.mode == "standalone"
    assert state.order_status == "executing", "traffic releases what a robot left by it"
    assert state.driving and state.speed_mps > 0.3
    assert abs(state.pose.x_m - ride.world.truth.robot_pose("r1").x_m) < 0.05
    progress = agent.current_progress()
    assert progress is not None and progress.last_node_index == 0
    assert progress.edge_distance_done_m > 1.5


@pytest.mark.e2e
def test_events_reach_the_link_buffer_in_order_while_offline() -> None:
    ride = CorridorRide(seed=8)
    agent = agent_on(ride)

    async def drive() -> None:
        sender = asyncio.create_task(agent._send_events())
        while ride.executor.state is not MissionState.FINISHED and ride.world.t_s < 200.0:
            agent.tick()
            for _ in range(2):
                ride.world.step()
            await asyncio.sleep(0)
        await asyncio.sleep(0.05)
        sender.cancel()

    asyncio.run(drive())
    assert agent.current_state().order_status == "finished"  # the order's end, for traffic
    buffered = agent.client.unacked_events
    assert [e.kind for e in buffered] == ["arrived", "docked", "arrived", "undocked", "completed"]
    assert [e.seq for e in buffered] == [1, 2, 3, 4, 5]
    assert all(e.order_id == ride.order.order_id for e in buffered)
    # the link events name the tags that confirmed the arrivals (ward: 1, x-ray: 2)
    assert [e.tag_id for e in buffered] == [1, None, 2, None, None]


def test_instant_actions_from_the_link_reach_the_executor() -> None:
    ride = CorridorRide(seed=9)
    agent = agent_on(ride)
    asyncio.run(agent.on_instant_action(InstantAction(action_id="e1", action_type="estop")))
    assert agent.current_state().estopped
    asyncio.run(agent.on_instant_action(InstantAction(action_id="e2", action_type="release_estop")))
    state = agent.current_state()
    assert not state.estopped and state.paused
