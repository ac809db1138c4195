"""After a ride: back to the depot (or a charger when low), unless a queued ride waits.

On the ward map the Depot is at (8, 2) on the blue corridor, Charger 2 at (10, 5) on
the green branch to Ward A (10, 7.5). Simulated agents over the real link.
"""

from __future__ import annotations

import asyncio

import pytest
from server_kit import DatabaseTarget, Kit, running

from harness.scripted_robot import Script, ScriptedRobot
from protocol.agent_link import Order
from protocol.hospital_map import HospitalMap
from server.services.homing import Homing


def kinds(agent: ScriptedRobot) -> list[str]:
    return [o.order_id.split("-")[0] for o in agent.orders]


async def ride_to_ward_a(kit: Kit, agent: ScriptedRobot) -> str:
    """One ride Lobby -> Ward A, held once at its node 1, then released to completion."""
    ride = await kit.request_ride("Lobby", "Ward A")
    await kit.until(lambda: agent.holding)
    agent.release()
    await kit.until(lambda: not agent.holding)
    agent._released.clear()  # the next order holds at its node 1 again
    await kit.ride_until(ride["id"], "completed")
    return str(ride["id"])


async def held_on_the_way_home(kit: Kit) -> tuple[ScriptedRobot, Order]:
    """tow-1 from (12, 2) rides Lobby -> Ward A, then holds at node 1 of its next order."""
    agent = await kit.agent("tow-1", x=12.0, y=2.0, script=Script(hold_at=1))
    await ride_to_ward_a(kit, agent)
    await kit.until(lambda: agent.holding and len(agent.orders) == 2)
    return agent, agent.orders[1]


def is_return_home(order: Order, station: str) -> bool:
    return (
        order.order_id.startswith("return-tow-1-")
        and order.nodes[-1].station == station
        and not [a for n in order.nodes for a in n.actions]
        and {e.drive_mode for e in order.edges} == {"standalone"}
    )


@pytest.mark.e2e
async def test_after_a_ride_the_robot_drives_home_idle_and_stays_there(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        agent, back = await held_on_the_way_home(kit)
        assert is_return_home(back, "Depot"), back
        # from where the robot reported itself after the ride: at Ward A
        assert (back.nodes[0].position.x_m, back.nodes[0].position.y_m) == (10.0, 7.5)
        # on its way home the robot is idle and its order is not cancelled as a stray
        await asyncio.sleep(0.6)  # a few assignment passes and agent states
        await kit.refresh()
        assert kit.robot_status("tow-1") == "idle"
        assert [a for a in agent.actions if a.order_id == back.order_id] == []
        agent.release()
        await kit.until(lambda: agent.order_status == "finished")
        assert (agent.pose.x_m, agent.pose.y_m) == (8.0, 2.0)
        await asyncio.sleep(0.6)
        assert len(agent.orders) == 2  # at home: nothing more is sent


@pytest.mark.e2e
async def test_a_ride_requested_on_the_way_home_takes_the_robot_from_where_it_is(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        agent, _ = await held_on_the_way_home(kit)
        second = await kit.request_ride("Lobby", "Radiology")
        taken = await kit.ride_until(second["id"], "to_pickup")
        assert taken["robot_id"] == "tow-1"
        await kit.until(lambda: len(agent.orders) == 3)
        ride = agent.orders[2]
        assert ride.order_id.startswith(f"ride-{second['id']}-")
        # planned from where the robot stood on its way home, not from the depot
        start, held = ride.nodes[0].position, agent.orders[1].nodes[0].position
        assert (start.x_m, start.y_m) == (held.x_m, held.y_m) != (8.0, 2.0)
        # the ride order replaced the return order: no cancel for it
        assert [a for a in agent.actions if a.order_id == agent.orders[1].order_id] == []
        agent.release()
        await kit.ride_until(second["id"], "completed")
        # from Radiology (18, 2) home again
        await kit.until(lambda: len(agent.orders) == 4 and agent.order_status == "finished")
        assert is_return_home(agent.orders[3], "Depot")
        assert (agent.pose.x_m, agent.pose.y_m) == (8.0, 2.0)


@pytest.mark.e2e
async def test_a_queued_ride_is_assigned_at_the_destination_without_a_return(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        # slow steps: the assigner plans from the last reported pose (5 Hz states)
        agent = await kit.agent("tow-1", x=12.0, y=2.0, script=Script(step_s=0.3))
        first = await kit.request_ride("Lobby", "Ward A")
        waiting = await kit.request_ride("Lobby", "Radiology")
        await kit.ride_until(first["id"], "completed", timeout_s=15.0)
        await kit.ride_until(waiting["id"], "completed", timeout_s=15.0)
        assert kinds(agent)[:2] == ["ride", "ride"]
        second = agent.orders[1]  # from Ward A, where the first ride ended
        assert (second.nodes[0].position.x_m, second.nodes[0].position.y_m) == (10.0, 7.5)
        # and after the last ride, home: from Radiology (18, 2) back to the Depot
        await kit.until(lambda: len(agent.orders) == 3 and agent.order_status == "finished")
        assert is_return_home(agent.orders[2], "Depot"), kinds(agent)
        assert (agent.pose.x_m, agent.pose.y_m) == (8.0, 2.0)


@pytest.mark.e2e
async def test_a_robot_low_on_battery_after_its_ride_goes_to_the_nearest_charger(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        # slow steps: the dispatcher has the robot's pose at Ward A when the ride ends
        agent = await kit.agent("tow-1", x=12.0, y=2.0, script=Script(hold_at=1, step_s=0.3))
        ride = await kit.request_ride("Lobby", "Ward A")
        await kit.until(lambda: agent.holding)
        agent.battery_soc = 0.15  # below charge_below_soc (0.25) by the end of the ride
        agent.script.charge_per_step = 0.0  # stays charging for the test
        agent.release()
        await kit.ride_until(ride["id"], "completed")
        await kit.until(lambda: kit.robot_status("tow-1") == "charging")
        assert kinds(agent) == ["ride", "charge"]
        charge = agent.orders[1]
        assert charge.nodes[-1].station == "Charger 2"  # 2.5 m from Ward A; the Depot is 7.5
        assert [a.action_type for a in charge.nodes[-1].actions] == ["charge"]


@pytest.mark.e2e
async def test_a_robot_is_sent_to_a_free_home_station_when_the_depot_is_taken(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    # the choice of home alone: with traffic on, a robot parked on the Depot, which every
    # ride from the Lobby drives through, is sent aside first (the test below)
    async with running(database, ward, agents=("parked", "tow-1"), traffic=False) as kit:
        await kit.agent("parked", x=8.0, y=2.0)  # stands on the Depot
        # nearer the Lobby than "parked", so it takes the ride
        agent = await kit.agent("tow-1", x=3.0, y=2.0, script=Script(hold_at=1))
        await ride_to_ward_a(kit, agent)
        await kit.until(lambda: len(agent.orders) == 2)
        back = agent.orders[1]
        assert back.order_id.startswith("return-tow-1-")
        assert back.nodes[-1].station == "Charger 2"  # parked there, not charging
        assert not [a for n in back.nodes for a in n.actions]
        await kit.refresh()
        assert kit.robot_status("tow-1") == "idle"
        assert len(kit.agents["parked"].orders) == 0  # at home already


@pytest.mark.slow
async def test_a_robot_parked_on_the_depot_makes_way_and_the_ride_is_done(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("parked", "tow-1"), traffic=True) as kit:
        parked = await kit.agent("parked", x=8.0, y=2.0)  # on the Depot, on the only way
        agent = await kit.agent("tow-1", x=3.0, y=2.0, script=Script(hold_at=1))
        await ride_to_ward_a(kit, agent)
        aside = parked.orders[0]
        assert aside.order_id.startswith("return-parked-")
        # off the ride's way (Lobby -> Depot -> green branch -> Ward A): east on blue or red
        assert aside.nodes[-1].station in ("Radiology", "Cardiology")
        await kit.refresh()
        assert kit.robot_status("parked") == "idle"


@pytest.mark.slow
async def test_a_robot_that_connects_away_from_home_is_left_where_it_is(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        agent = await kit.agent("tow-1", x=14.0, y=2.0)
        await asyncio.sleep(0.6)  # a few dispatcher passes
        assert agent.orders == []  # only a ride's end sends a robot home


def test_home_is_within_a_metre_of_a_depot_or_charger(ward: HospitalMap) -> None:
    from server.services.floor_plan import FloorPlan

    floor = FloorPlan(ward, transfer_cost_m=5.0)
    homing = Homing(db=None, floor=floor, fleet=None, sender=None)  # type: ignore[arg-type]
    assert homing.home_at(8.5, 2.0) == "Depot"
    assert homing.home_at(10.0, 5.9) == "Charger 2"
    assert homing.home_at(10.0, 7.5) is None  # Ward A
    assert homing.home_at(6.5, 2.0) is None  # between Charger 1 (5, 2) and the Depot
