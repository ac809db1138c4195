"""Granting resources ahead: head-on refused, followers share, slots are exclusive,
urgent robots get right of way, and a wait-for cycle is found."""

from __future__ import annotations

import pytest
from traffic_maps import chargers_in_a_row, corridor_with_spurs

from routing.traffic import ResourceMap, TrafficTable, find_cycle, find_cycles, resources_for
from routing.traffic.allocation import Plan


@pytest.fixture(scope="module")
def spurs() -> ResourceMap:
    return resources_for(corridor_with_spurs())


def drive(rm: ResourceMap, *legs: tuple[str, float, float], urgent: bool = False) -> Plan:
    """A plan of one edge per leg (lane, from s, to s)."""
    edges = [rm.steps(lane, a, b, 1 if b > a else -1) for lane, a, b in legs]
    last = legs[-1]
    return Plan(edges, rm.at(last[0], last[2]), urgent=urgent)


def test_head_on_on_one_tape_the_second_robot_waits_until_the_first_has_left(
    spurs: ResourceMap,
) -> None:
    table = TrafficTable(spurs)
    east = drive(spurs, ("main", 1.0, 14.0), ("spur-e", 0.0, 5.0))
    west = drive(spurs, ("main", 17.0, 4.0), ("spur-w", 0.0, 5.0))
    assert table.admit("a", east).released_edges == 2
    refused = table.admit("b", west)
    assert refused.released_edges == 0
    assert refused.refusal is not None and refused.refusal.by == ("a",)
    assert refused.refusal.reason == "junction:1 is occupied by a"  # a turns there
    # ... and had b started west of that junction, the tape itself is a's way:
    why = table.refusal("b", [s for s in west.edges[0] if s.resource == spurs.at("main", 9.0)])
    assert why is not None and why.reason == "corridor segment:1 is driven the other way by a"
    # a turns into its spur and is 2.5 m up it: the tape behind it is free again
    table.progress("a", 1, 2.5, clear_m=1.6)
    assert table.extend("b").released_edges == 2
    a_holds = set(table.holds["a"])
    assert not a_holds & {s.resource for s in west.edges[0]}


def test_a_follower_shares_the_tape_going_the_same_way(spurs: ResourceMap) -> None:
    table = TrafficTable(spurs)
    lead = drive(spurs, ("main", 5.0, 16.5))
    follower = drive(spurs, ("main", 1.0, 11.0))
    assert table.admit("lead", lead).released_edges == 1
    assert table.admit("follow", follower).released_edges == 1
    middle = spurs.at("main", 9.0)
    assert table.holds["lead"][middle] == table.holds["follow"][middle] == 1
    # the junction where the spur meets the tape is one robot's at a time, even one way
    behind = drive(spurs, ("main", 1.0, 14.0), ("spur-e", 0.0, 5.0))
    assert table.admit("third", behind).refusal is not None
    table.progress("lead", 0, 11.5, clear_m=1.6)  # 1.9 m past the junction
    table.progress("follow", 0, 7.0, clear_m=1.6)  # and the follower past the west one
    assert middle not in table.holds["lead"]
    assert table.extend("third").released_edges == 2


def test_a_slot_is_exclusive_and_a_robot_standing_in_it_keeps_others_out() -> None:
    rm = resources_for(chargers_in_a_row())
    table = TrafficTable(rm)
    table.stand("parked", rm.at("main", 12.0))  # on Charger 1
    grant = table.admit("b", drive(rm, ("main", 3.0, 15.5)))  # to Charger 2, through it
    assert grant.released_edges == 0
    assert grant.refusal is not None and grant.refusal.resource == "slot:Charger 1"
    assert grant.refusal.by == ("parked",)
    table.stand("parked", None)  # it drove off the tapes
    assert table.extend("b").released_edges == 1


def test_a_robot_that_turns_back_in_a_dead_end_keeps_it_to_itself() -> None:
    rm = resources_for(chargers_in_a_row())
    table = TrafficTable(rm)
    # in to Charger 2 and back out again: both directions of the one corridor
    assert table.admit("a", drive(rm, ("main", 3.0, 15.5), ("main", 15.5, 4.0))).released_edges
    other = table.admit("b", drive(rm, ("main", 0.5, 10.0)))
    assert other.released_edges == 0
    assert other.refusal is not None and "the other way by a" in other.refusal.reason


def test_an_urgent_robot_waiting_gets_the_resource_before_a_normal_one(
    spurs: ResourceMap,
) -> None:
    table = TrafficTable(spurs)
    table.stand("parked", spurs.at("spur-e", 5.0))  # on North E
    urgent = table.admit("u", drive(spurs, ("main", 1.0, 14.0), ("spur-e", 0.0, 5.0), urgent=True))
    assert urgent.refusal is not None and urgent.refusal.resource == "slot:North E"
    normal = table.admit("n", drive(spurs, ("main", 17.0, 14.0), ("spur-e", 0.0, 5.0)))
    assert normal.refusal is not None
    table.stand("parked", None)
    assert table.extend("n").refusal is not None  # kept for the urgent robot
    assert table.extend("u").refusal is None


def test_a_cycle_in_the_wait_for_graph_is_found_in_order() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a", "b", "c"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"b"}}) is None
    # one cycle that cannot be broken (its robots cannot move) must not hide another
    two = {"a": {"b"}, "b": {"a"}, "c": {"d"}, "d": {"c", "a"}}
    assert find_cycles(two) == [["a", "b"], ["c", "d"]]


def test_two_robots_parked_in_one_slot_may_each_drive_out_of_it() -> None:
    rm = resources_for(chargers_in_a_row())
    table = TrafficTable(rm)
    slot = rm.at("main", 12.0)  # Charger 1
    assert rm.at("main", 12.3) == slot
    table.stand("parked", slot)
    table.stand("b", slot)  # parked beside it in the same zone (bench start poses)
    grant = table.admit("b", drive(rm, ("main", 12.3, 15.5)))  # out, to Charger 2
    assert grant.refusal is None and grant.released_edges == 1
    outsider = table.admit("c", drive(rm, ("main", 3.0, 15.5)))  # through the slot
    assert outsider.released_edges == 0 and outsider.refusal is not None
    assert outsider.refusal.resource == slot


def test_a_robot_standing_ahead_in_the_same_segment_is_not_driven_through(
    spurs: ResourceMap,
) -> None:
    table = TrafficTable(spurs)  # the tape starts at x = 1: arc length s = x - 1
    segment = spurs.at("main", 8.0)
    assert spurs.at("main", 5.5) == spurs.at("main", 12.0) == segment
    table.stand("behind", segment, xy=(7.0, 2.0))  # s = 6
    table.stand("ahead", segment, xy=(13.0, 2.0))  # s = 12
    table.stand("b", segment, xy=(9.0, 2.0))  # s = 8
    east = table.trial("b", drive(spurs, ("main", 8.0, 13.0)))
    assert east.released_edges == 0 and east.refusal is not None
    assert east.refusal.by == ("ahead",), "the robot behind it is not in its way"
    assert table.holds["b"] == {segment: 0} and "b" not in table.plans, "a trial changes nothing"
    west = table.admit("b", drive(spurs, ("main", 8.0, 7.0)))  # away from the one ahead
    assert west.refusal is None and west.released_edges == 1
    further = table.trial("b", drive(spurs, ("main", 8.0, 5.0)))  # on through the one behind
    assert further.refusal is not None and further.refusal.by == ("behind",)


def test_nobody_is_granted_a_junction_past_the_robot_in_front_of_it(spurs: ResourceMap) -> None:
    table = TrafficTable(spurs)
    table.stand("c", spurs.at("main", 17.0), xy=(17.0, 2.0))  # parked at East End
    lead = drive(spurs, ("main", 9.0, 12.0), ("main", 12.0, 17.0))
    follow = drive(spurs, ("main", 3.0, 12.0), ("main", 12.0, 17.0))
    table.at |= {"lead": (9.0, 2.0), "follow": (3.0, 2.0), "c": (17.0, 2.0)}
    assert table.admit("lead", lead).released_edges == 1  # up to x = 12, not the junction
    assert table.admit("follow", follow).released_edges == 1
    table.at["lead"] = (11.5, 2.0)
    table.forget("c")
    why = table.extend("follow").refusal  # first by id, but behind lead on the tape
    assert why is not None and why.by == ("lead",)
    assert why.reason == "robot lead is on the way to slot:East End"
    assert table.extend("lead").released_edges == 2
    table.progress("lead", 1, 4.5, clear_m=1.6)
    table.at["lead"] = (16.5, 2.0)  # in the slot now: plain exclusivity keeps follow out
    why = table.extend("follow").refusal
    assert why is not None and why.reason == "slot:East End is occupied by lead"


def test_a_robot_found_inside_anothers_grant_ahead_of_it_may_drive_on(
    spurs: ResourceMap,
) -> None:
    table = TrafficTable(spurs)
    follow = drive(spurs, ("main", 3.0, 17.0))
    table.at["follow"] = (3.0, 2.0)
    assert table.admit("follow", follow).released_edges == 1  # nobody known in the way
    table.stand("late", spurs.at("main", 9.0), xy=(9.0, 2.0))  # connected after the grant
    table.at["late"] = (9.0, 2.0)
    ahead = drive(spurs, ("main", 9.0, 14.0), ("spur-e", 0.0, 5.0))
    # follow holds the east junction, but reaches it only after late: late goes first
    assert table.admit("late", ahead).released_edges == 2


def test_a_robot_follows_another_into_a_row_of_pickups_and_leaves_ahead_of_it() -> None:
    """Pickups in a row on a dead-end tape: a robot sent to the one nearer the way out,
    once the other is past it, goes in behind it (no head-on: the other comes out only
    past the chair and the robot docking there), and the other waits at its pickup."""
    rm = resources_for(chargers_in_a_row())
    near, far = rm.at("main", 12.0), rm.at("main", 15.5)  # arc length: x - 1 m

    def ride(to: float) -> Plan:  # in to the pickup, dock there, tow back out
        plan = drive(rm, ("main", 1.0, to), ("main", to, 1.0))
        plan.dock_node = 1
        return plan

    table = TrafficTable(rm)
    a = ride(15.5)
    assert table.admit("a", a).released_edges == 1, "nothing past its pickup until docked"
    table.progress("a", 0, 13.6, clear_m=1.6)  # at x = 15.6: past the near slot
    assert near not in table.holds["a"]
    alone = table.trial("b", ride(12.0))
    assert alone.refusal is not None and alone.refusal.by == ("a",), "no chair: head-on"
    table.chairs = {near: "b"}
    assert table.reaches_first("a", near, {rm.at("main", 7.0)})
    assert table.admit("b", ride(12.0)).released_edges == 1
    table.progress("a", 1, 0.0, clear_m=1.6)
    a.docked = True  # a has its patient: its way out is the near slot, b's
    out = table.extend("a")
    assert out.released_edges == 1 and out.refusal is not None and "b" in out.refusal.reason
    assert far in table.holds["a"] and near in table.holds["b"]


def test_a_robot_that_stands_on_a_granted_way_after_the_grant_is_waited_for(
    spurs: ResourceMap,
) -> None:
    """One that connected on another's way after its grant: the other, held by its
    protective field, waits for it (the wait-for graph sees it; a deadlock if it cannot
    make way), not for an obstacle."""
    table = TrafficTable(spurs)
    assert table.admit("a", drive(spurs, ("main", 1.0, 17.0))).released_edges == 1
    table.stand("b", spurs.at("main", 9.0), xy=(10.0, 2.0))  # 8 m ahead of a
    table.stand("c", spurs.at("main", 0.5), xy=(1.5, 2.0))  # behind a: not on its way
    table.at.update(b=(10.0, 2.0), c=(1.5, 2.0))  # where their states put them
    assert table.on_way("a") == ["b"]
    table.progress("a", 0, 10.0, clear_m=1.6)  # a is past b (round it, or b drove off)
    assert table.on_way("a") == []
