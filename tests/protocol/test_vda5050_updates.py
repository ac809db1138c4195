"""Order updates as VDA 5050 has them: the dispatcher sends each from the previous
base's last node, the vehicle makes the order whole again, and the TowFleet order it
drives keeps the nodes it has passed, so the executor goes on instead of starting over.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import yaml

from protocol.agent_link import Order
from protocol.hospital_map import HospitalMap
from protocol.vda5050.messages import VdaOrder
from protocol.vda5050.orders import VdaOrderError, from_vda_order, to_vda_order
from protocol.vda5050.topics import HeaderCounter
from protocol.vda5050.updates import begins_at_base_end, stitch_update, update_start
from protocol.vda5050.vehicle_view import OrderView
from routing import plan_route, planner_for
from routing.orders import ride_order, with_base

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "e2e"))
from e2e_kit import e2e_map

HEADERS = HeaderCounter("TowFleet", "robot-a")


@pytest.fixture(scope="module")
def hospital() -> HospitalMap:
    return HospitalMap.model_validate(yaml.safe_load(yaml.safe_dump(e2e_map())))


@pytest.fixture(scope="module")
def ride(hospital: HospitalMap) -> Order:
    return ride_order("ride-3-up", hospital=hospital,
                      to_pickup=plan_route(hospital, "depot-a", "pickup-a", mode="any"),
                      pickup="pickup-a",
                      towing=plan_route(hospital, "pickup-a", "dest-a", mode="towing"),
                      destination="dest-a")  # fmt: skip


def _sent(previous: Order | None, order: Order) -> VdaOrder:
    """The message the dispatcher's bridge publishes for ``order``."""
    return to_vda_order(order, HEADERS.header("order"), map_id="m",
                        from_node=update_start(previous, order))  # fmt: skip


def _back(hospital: HospitalMap, vda: VdaOrder) -> Order:
    graph = planner_for(hospital).graph
    return from_vda_order(
        vda, station_lane=lambda s: (hospital.station(s).lane, graph.station_at[s][1])
    )


def test_an_update_begins_at_the_last_base_node_and_stitches_to_the_whole_order(
    hospital: HospitalMap, ride: Order
) -> None:
    assert len(ride.edges) >= 2, "the ride needs a base and a horizon to release"
    first = with_base(ride, 1, order_update_id=0)
    second = with_base(ride, len(ride.edges), order_update_id=1)
    held = _sent(None, first)
    assert [n.released for n in held.nodes] == [True, True] + [False] * (len(ride.nodes) - 2)
    update = _sent(first, second)
    # VDA 5050: the update's first node is the base's last node, the node before it is left out
    assert (update.nodes[0].nodeId, update.nodes[0].sequenceId) == (ride.nodes[1].node_id, 2)
    assert len(update.nodes) == len(ride.nodes) - 1 and len(update.edges) == len(ride.edges) - 1
    assert begins_at_base_end(held, update)
    whole = stitch_update(held, update)
    assert [(n.nodeId, n.sequenceId, n.released) for n in whole.nodes] == [
        (n.node_id, n.sequence_id, True) for n in ride.nodes
    ]
    assert [e.edgeId for e in whole.edges] == [e.edge_id for e in ride.edges]
    # the TowFleet order the vehicle drives is the dispatcher's, passed nodes included
    assert _back(hospital, whole).model_dump(exclude={"timestamp"}) == second.model_dump(
        exclude={"timestamp"}
    )


def test_the_horizon_comes_back_unreleased_so_the_agent_waits_at_the_base_end(
    hospital: HospitalMap, ride: Order
) -> None:
    held = with_base(ride, 1, order_update_id=0)
    back = _back(hospital, _sent(None, held))
    assert back.base_end == 1 and len(back.nodes) == len(ride.nodes)
    assert [e.released for e in back.edges] == [True] + [False] * (len(ride.edges) - 1)


def test_an_update_that_does_not_begin_at_the_base_end_is_refused_naming_both(
    ride: Order,
) -> None:
    held = _sent(None, with_base(ride, 1, order_update_id=0))
    later = to_vda_order(with_base(ride, len(ride.edges), order_update_id=1),
                         HEADERS.header("order"), map_id="m", from_node=2)  # fmt: skip
    with pytest.raises(VdaOrderError) as err:
        stitch_update(held, later)
    message = str(err.value)
    assert f"nodes[{ride.nodes[2].node_id}]" in message and "sequenceId 4" in message
    assert f"base's last node {ride.nodes[1].node_id!r} (sequenceId 2)" in message


def test_a_whole_order_or_a_resend_is_sent_from_its_first_node(ride: Order) -> None:
    first = with_base(ride, 1, order_update_id=0)
    assert update_start(None, first) == 0
    assert update_start(first, first) == 0  # the same update again: whole, as the first time
    other = ride.model_copy(update={"order_id": "ride-4-up"})
    assert update_start(first, other) == 0
    # a whole order from an older dispatcher still stitches: it begins at sequence 0
    whole = _sent(None, with_base(ride, len(ride.edges), order_update_id=1))
    assert stitch_update(_sent(None, first), whole) == whole


def test_a_base_after_the_horizon_is_refused(hospital: HospitalMap, ride: Order) -> None:
    vda = _sent(None, with_base(ride, 1, order_update_id=0))
    nodes = list(vda.nodes)
    nodes[2] = nodes[2].model_copy(update={"released": True})
    edges = list(vda.edges)
    edges[1] = edges[1].model_copy(update={"released": True})
    nodes[1] = nodes[1].model_copy(update={"released": False})
    edges[0] = edges[0].model_copy(update={"released": False})
    broken = vda.model_copy(update={"nodes": nodes, "edges": edges})
    with pytest.raises(VdaOrderError, match=r"nodes\[.*\]\.released: a base node after"):
        _back(hospital, broken)


def test_the_base_end_keeps_its_actions_and_the_vehicle_goes_on_from_it(ride: Order) -> None:
    first = with_base(ride, 1, order_update_id=0)
    held = _sent(None, first)
    update = _sent(first, with_base(ride, len(ride.edges), order_update_id=1))
    dock = [a.actionId for a in held.nodes[1].actions]
    assert dock, "the ride's pickup node docks"
    # our dispatcher repeats the base end's actions, vda-5050-lib's master leaves them out:
    # either way the node keeps them once
    bare = update.model_copy(
        update={"nodes": [update.nodes[0].model_copy(update={"actions": []}), *update.nodes[1:]]}
    )
    for sent in (update, bare):
        assert [a.actionId for a in stitch_update(held, sent).nodes[1].actions] == dock
    view = OrderView()
    view.start(held, {n.nodeId: n.nodeId for n in held.nodes})
    view.on_event("arrived", held.nodes[1].nodeId, None)
    view.start(stitch_update(held, bare), {n.nodeId: n.nodeId for n in held.nodes})
    # the state's last node stays the pickup: the update does not send the vehicle back
    assert (view.last_node_id, view.last_sequence_id) == (held.nodes[1].nodeId, 2)
    nodes, _ = view.remaining()
    assert [(n.nodeId, n.released) for n in nodes] == [(ride.nodes[2].node_id, True)]
