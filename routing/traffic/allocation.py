"""Who may enter which resource: reservations granted ahead along routes, released behind.

Each robot with an order has a *plan*: the steps of each of its order's edges
(``ResourceMap.steps``). It holds the resources from where it stands up to the
end of its *base*, the edges released to it; the rest of the order is its
horizon. ``TrafficTable.extend`` grants the next edges when every step on them
may be entered:

- a slot or junction (exclusive) only if no other robot holds it;
- a segment only if no other robot *claims* it the other way. A robot claims, in
  every corridor where it holds something, each resource its remaining route drives
  there with its direction, so a robot that will turn back in a dead-end corridor
  (to a pickup and back) keeps the stretch it drives in and out to itself and two
  robots never meet head-on in it; opposite ways over parts of one corridor that
  never overlap do not meet;
- never a station slot where a chair waits for a ride, unless for the robot coming
  for it (``chairs``: the chair stands on the tape);
- never a resource reported blocked (but a robot in it may drive on in it, round
  or away from the obstacle), and never ending a base inside a junction
  or another station's slot (the robot would wait where it blocks a crossing):
  such edges are granted together with the next one, or not at all;
- an urgent robot waiting for a resource keeps others from newly taking it or
  its corridor the other way (right of way).

A robot standing with no order holds the resource under it alone; a robot starting
in a resource where others stand too (parked side by side) may drive out of it, but
not through one standing ahead of it on its way.

No robot is granted a slot or junction while another robot (standing, waiting or
driving) is physically between it and that resource on its way: on one tape nobody
overtakes, so a robot granted a junction beyond the one in front of it would hold
what the one in front needs next, and each would wait for the other unseen (the
one behind is held by its protective field, not by the table). ``wait_for``
is the graph "robot waits for robot"; a cycle in it is a deadlock
(``find_cycle``).
"""

from __future__ import annotations

from collections.abc import Collection, Iterable
from dataclasses import dataclass, field
from typing import TypeVar

from protocol.agent_link import Order
from routing.traffic.convoy import reaches_first
from routing.traffic.resources import ResourceMap, Step

T = TypeVar("T")
Claims = dict[str, set[tuple[str, int]]]  # corridor -> (resource, direction) still to drive
BESIDE_M = 0.5  # [m] a robot standing less than this ahead of another is beside it, not ahead
IN_THE_WAY_M = 0.6  # [m] a robot centre this close to a tape blocks it (two half-widths, less)


@dataclass(frozen=True, slots=True)
class Hold:
    robot_id: str
    resource: str
    direction: int  # +1 / -1 in the corridor frame; 0: standing with no order


@dataclass(frozen=True, slots=True)
class Refusal:
    """Why a robot may not enter ``resource`` yet: held or claimed by ``by`` (or blocked)."""

    resource: str
    by: tuple[str, ...]
    reason: str


@dataclass(frozen=True, slots=True)
class Grant:
    released_edges: int  # edges 0 .. released_edges - 1 are in the base
    refusal: Refusal | None  # why the base stops short of the order's end


@dataclass
class Plan:
    """One robot's order as resources: ``edges[k]`` the steps of edge k."""

    edges: list[list[Step]]
    final: str | None  # the resource of the last node (where the robot ends up)
    urgent: bool = False
    released_edges: int = 0
    edge: int = 0  # the edge the robot is on (= its last node index)
    done_m: float = 0.0  # driven along that edge
    dock_node: int | None = None  # the node where it docks: nothing past it until docked
    docked: bool = False

    @property
    def held_at_dock(self) -> bool:
        """The base may not yet grow past the dock node (the robot has not docked)."""
        return self.dock_node is not None and not self.docked


def plan_of(order: Order, resources: ResourceMap, *, urgent: bool) -> Plan:
    """``order``'s edges as resource steps, ending where its last node lies."""
    edges = [resources.steps(e.lane_id, e.start_s_m, e.end_s_m, e.direction) for e in order.edges]
    last = order.nodes[-1].position
    docks = [
        i for i, n in enumerate(order.nodes) if any(a.action_type == "dock" for a in n.actions)
    ]
    dock = docks[0] if docks and docks[0] < len(edges) else None
    return Plan(edges, resources.at(last.lane_id, last.s_m), urgent=urgent, dock_node=dock)


@dataclass
class TrafficTable:
    resources: ResourceMap
    holds: dict[str, dict[str, int]] = field(default_factory=dict)  # robot -> resource -> dir
    plans: dict[str, Plan] = field(default_factory=dict)
    blocked: dict[str, str] = field(default_factory=dict)  # resource -> what blocks it
    waits: dict[str, Refusal] = field(default_factory=dict)  # robot -> why it waits
    standing_at: dict[str, tuple[float, float]] = field(default_factory=dict)  # robot -> (x, y)
    at: dict[str, tuple[float, float]] = field(default_factory=dict)  # every robot's last (x, y)
    chairs: dict[str, str] = field(default_factory=dict)  # slot -> robot its chair waits for

    # -- robots standing, and their orders ------------------------------------------------

    def stand(
        self, robot_id: str, resource: str | None, *, xy: tuple[float, float] | None = None
    ) -> None:
        """A robot with no order, standing on ``resource`` (None: off every tape) at floor
        point ``xy`` (None: not known)."""
        self.plans.pop(robot_id, None)
        self.waits.pop(robot_id, None)
        self.holds[robot_id] = {} if resource is None else {resource: 0}
        if xy is None or resource is None:
            self.standing_at.pop(robot_id, None)
        else:
            self.standing_at[robot_id] = xy

    def admit(
        self, robot_id: str, plan: Plan, *, released_edges: int = 0, hold_back: tuple[str, ...] = ()
    ) -> Grant:
        """A new order: keep what the robot stands on, then grant what is free ahead;
        nothing ahead while robots ``hold_back`` stand where the table does not know (a
        fleet just connected: they wait in ``waits`` as those it waits for)."""
        standing = set(self.holds.get(robot_id, {}))
        first = plan.edges[0][0].resource if plan.edges and plan.edges[0] else plan.final
        here = {r: 0 for r in standing | ({first} if first else set())}
        self.holds[robot_id] = here
        self.plans[robot_id] = plan
        plan.released_edges = released_edges
        self._hold_base(robot_id, plan)
        if hold_back and plan.released_edges < len(plan.edges):
            ahead = plan.edges[plan.released_edges]
            why = f"where {', '.join(hold_back)} stand is not known yet"
            self.waits[robot_id] = Refusal(ahead[0].resource if ahead else "", hold_back, why)
            return Grant(plan.released_edges, self.waits[robot_id])
        return self.extend(robot_id)

    def trial(self, robot_id: str, plan: Plan) -> Grant:
        """What ``admit`` would grant ``plan`` now, the robot's current plan set aside;
        the table is left as it was."""
        holds, old_plan, wait = (
            self.holds.get(robot_id),
            self.plans.pop(robot_id, None),
            self.waits.get(robot_id),
        )
        try:
            fresh = Plan(plan.edges, plan.final, urgent=plan.urgent, dock_node=plan.dock_node)
            return self.admit(robot_id, fresh)
        finally:
            _put(self.holds, robot_id, holds)
            _put(self.plans, robot_id, old_plan)
            _put(self.waits, robot_id, wait)

    def forget(self, robot_id: str) -> None:
        self.standing_at.pop(robot_id, None)
        self.at.pop(robot_id, None)
        self.plans.pop(robot_id, None)
        self.holds.pop(robot_id, None)
        self.waits.pop(robot_id, None)

    # -- progress -------------------------------------------------------------------------

    def progress(self, robot_id: str, edge: int, done_m: float, *, clear_m: float) -> set[str]:
        """The robot is ``done_m`` along edge ``edge``: release what lies ``clear_m`` behind.

        Returns the released resources.
        """
        plan = self.plans.get(robot_id)
        if plan is None:
            return set()
        plan.edge, plan.done_m = edge, done_m
        keep = self._needed(plan, clear_m)
        held = self.holds.setdefault(robot_id, {})
        gone = {r for r in held if r not in keep}
        for r in gone:
            del held[r]
        self._hold_base(robot_id, plan)
        return gone

    def _needed(self, plan: Plan, clear_m: float) -> set[str]:
        """Resources the robot is in or still to drive through in its base."""
        need: set[str] = set()
        if plan.edge >= len(plan.edges):
            return {plan.final} if plan.final else set()
        for k in range(plan.edge, max(plan.released_edges, plan.edge + 1)):
            if k >= len(plan.edges):
                break
            for step in plan.edges[k]:
                if k == plan.edge and step.exit_m < plan.done_m - clear_m:
                    continue  # left behind, the chair too
                need.add(step.resource)
        if plan.edge > 0 and plan.done_m < clear_m and plan.edges[plan.edge - 1]:
            need.add(plan.edges[plan.edge - 1][-1].resource)  # the chair is still in it
        if plan.released_edges >= len(plan.edges) and plan.final:
            need.add(plan.final)
        return need

    def _hold_base(self, robot_id: str, plan: Plan) -> None:
        held = self.holds.setdefault(robot_id, {})
        for k in range(plan.edge, min(plan.released_edges, len(plan.edges))):
            for step in plan.edges[k]:
                if k > plan.edge or step.exit_m >= plan.done_m:
                    held[step.resource] = step.direction

    # -- granting ahead -------------------------------------------------------------------

    def extend(self, robot_id: str) -> Grant:
        """Release as many further edges as may be entered now."""
        plan = self.plans[robot_id]
        refusal: Refusal | None = None
        while plan.released_edges < len(plan.edges):
            if plan.held_at_dock and plan.released_edges >= (plan.dock_node or 0):
                break  # the way on from the pickup: once docked (a convoy may form behind)
            block = self._block(plan, plan.released_edges)
            steps = [s for k in block for s in plan.edges[k]]
            refusal = self.refusal(robot_id, steps) or self._robot_ahead(robot_id, plan, block)
            if refusal is not None:
                break
            plan.released_edges = block[-1] + 1
            self._hold_base(robot_id, plan)
        if refusal is None:
            if plan.released_edges >= len(plan.edges) and plan.final:
                self.holds[robot_id].setdefault(plan.final, 0)
            self.waits.pop(robot_id, None)
        else:
            self.waits[robot_id] = refusal
        return Grant(plan.released_edges, refusal)

    def _robot_ahead(self, robot_id: str, plan: Plan, block: list[int]) -> Refusal | None:
        """A robot physically on the way to a slot or junction of the edges ``block``
        (between this robot and it, in its base or in ``block``): it cannot pass."""
        steps = [(k, st) for k in block for st in plan.edges[k]]
        exclusive = [
            i for i, (_, st) in enumerate(steps) if self.resources.resources[st.resource].exclusive
        ]
        if not exclusive:
            return None
        # up to the block's last slot or junction: every one of them lies beyond the robot
        way = self._base_ahead(plan) + steps[: exclusive[-1]]
        target = steps[exclusive[-1]][1].resource
        on_way = {st.resource for _, st in way}
        for other, held in self.holds.items():
            xy = self.at.get(other)
            if other == robot_id or xy is None or not on_way.intersection(held):
                continue
            for k, st in way:
                along = self.resources.along_step(st, xy[0], xy[1], within_m=IN_THE_WAY_M)
                if along is None or (k == plan.edge and along <= plan.done_m + BESIDE_M):
                    continue
                return Refusal(target, (other,), f"robot {other} is on the way to {target}")
        return None

    def _in_way_of(self, other: str, robot_id: str, resource: str) -> bool:
        """Whether ``robot_id`` stands or drives on ``other``'s granted way to ``resource``."""
        plan, xy = self.plans.get(other), self.at.get(robot_id)
        if plan is None or xy is None:
            return False
        for k, st in self._base_ahead(plan):
            if st.resource == resource:
                return False
            along = self.resources.along_step(st, xy[0], xy[1], within_m=IN_THE_WAY_M)
            if along is not None and (k > plan.edge or along > plan.done_m + BESIDE_M):
                return True
        return False

    def on_way(self, robot_id: str) -> list[str]:
        """Robots whose last reported centre lies on ``robot_id``'s granted way ahead of it
        (one that connected or stopped there after the grant, one waiting there at the end
        of its own base, one ahead going the same way): a robot held there by its
        protective field waits for them, though this table granted it the way."""
        plan = self.plans.get(robot_id)
        if plan is None:
            return []
        way = self._base_ahead(plan)
        out = []
        for other, xy in self.at.items():
            if other == robot_id:
                continue
            for k, st in way:
                along = self.resources.along_step(st, xy[0], xy[1], within_m=IN_THE_WAY_M)
                if along is not None and (k > plan.edge or along > plan.done_m + BESIDE_M):
                    out.append(other)
                    break
        return out

    def _base_ahead(self, plan: Plan) -> list[tuple[int, Step]]:
        """The released steps the robot has still to drive, with their edge index."""
        out: list[tuple[int, Step]] = []
        for k in range(plan.edge, min(plan.released_edges, len(plan.edges))):
            out += [(k, st) for st in plan.edges[k] if k > plan.edge or st.exit_m > plan.done_m]
        return out

    def _block(self, plan: Plan, k: int) -> list[int]:
        """Edges granted together from edge ``k``: a base never ends inside an exclusive
        resource that is not the order's last node."""
        block = [k]
        while block[-1] < len(plan.edges) - 1:
            if plan.held_at_dock and block[-1] + 1 == plan.dock_node:
                break  # it waits in its own pickup's slot, docking
            last = plan.edges[block[-1]]
            if not last or not self.resources.resources[last[-1].resource].exclusive:
                break
            block.append(block[-1] + 1)
        return block

    def refusal(self, robot_id: str, steps: Iterable[Step]) -> Refusal | None:
        """Why ``robot_id`` may not enter every one of ``steps`` now (None: it may)."""
        steps = list(steps)
        mine = self._claims(robot_id, extra=steps)
        for step in steps:
            why = self._refuse_step(robot_id, step, mine)
            if why is not None:
                return why
        return None

    def _refuse_step(self, robot_id: str, step: Step, mine: Claims) -> Refusal | None:
        r = step.resource
        res = self.resources.resources[r]
        if r in self.blocked and r not in self.holds.get(robot_id, {}):
            return Refusal(r, (), f"{r} is blocked: {self.blocked[r]}")
        if self.chairs.get(r, robot_id) != robot_id and r not in self.holds.get(robot_id, {}):
            return Refusal(r, (), f"a chair waits in {r} for its ride")
        others = [rid for rid, held in self.holds.items() if rid != robot_id and r in held]
        if others and self.holds.get(robot_id, {}).get(r) == 0:
            # it stands in there already (parked beside another): it drives out, unless
            # one of them stands ahead on its way
            others = [o for o in others if self._standing_ahead(o, step)]
        # one granted r but behind this robot on its way there reaches r after it: it does
        # not keep this one, standing in its way, from driving on (it would wait for ever)
        others = [o for o in others if not self._in_way_of(o, robot_id, r)]
        if others and (res.exclusive or any(self.holds[o][r] == 0 for o in others)):
            return Refusal(r, tuple(sorted(others)), f"{r} is occupied by {', '.join(others)}")
        # head-on: another will drive the other way through a resource of this corridor
        # that this robot's remaining route drives through too (the corridor has no room
        # to pass); robots going opposite ways in parts of it that never overlap (one deep
        # in a dead end, the other leaving it ahead) do not meet
        wanted = mine.get(res.corridor, {(r, step.direction)})
        against = [
            rid
            for rid, claims in self._all_claims(robot_id).items()
            if any(
                (x, -d) in claims.get(res.corridor, set())
                and not self._past_my_chair(rid, robot_id, x, res.corridor)
                for x, d in wanted
            )
        ]
        if against:
            return Refusal(
                r,
                tuple(sorted(against)),
                f"corridor {res.corridor} is driven the other way by {', '.join(sorted(against))}",
            )
        if not self._urgent(robot_id):
            for rid, wait in self.waits.items():
                if rid == robot_id or not self._urgent(rid) or wait.resource != r:
                    continue
                return Refusal(r, (rid,), f"{r} is kept for urgent robot {rid}")
        return None

    def reaches_first(self, other: str, first: str, then: Collection[str]) -> bool:
        """Whether ``other`` drives into slot ``first`` before any of ``then``, not granted
        it yet (``routing.traffic.convoy``)."""
        plan = self.plans.get(other)
        return plan is not None and reaches_first(plan, self.holds.get(other, {}), first, then)

    def _past_my_chair(self, other: str, robot_id: str, resource: str, corridor: str) -> bool:
        """Whether ``other`` comes to ``resource`` only past a slot where a chair waits
        for ``robot_id``: it meets neither the chair nor this robot, which leaves ahead."""
        return any(
            self.reaches_first(other, slot, {resource})
            for slot, rid in self.chairs.items()
            if rid == robot_id and self.resources.resources[slot].corridor == corridor
        )

    def _standing_ahead(self, other: str, step: Step) -> bool:
        xy = self.standing_at.get(other)
        if xy is None or self.holds[other].get(step.resource) != 0:
            return False
        return self.resources.ahead_on(step, xy[0], xy[1], beside_m=BESIDE_M)

    def _urgent(self, robot_id: str) -> bool:
        plan = self.plans.get(robot_id)
        return plan is not None and plan.urgent

    def _claims(self, robot_id: str, *, extra: list[Step] | None = None) -> Claims:
        """The resources and directions of the robot's remaining route in each corridor
        it holds (or would hold with ``extra``)."""
        plan = self.plans.get(robot_id)
        if plan is None:
            return {}
        corridor = {rid: res.corridor for rid, res in self.resources.resources.items()}
        held = {corridor[r] for r in self.holds.get(robot_id, {})}
        held |= {corridor[s.resource] for s in extra or []}
        out: Claims = {}
        for k in range(plan.edge, len(plan.edges)):
            for step in plan.edges[k]:
                c = corridor[step.resource]
                if c in held:
                    out.setdefault(c, set()).add((step.resource, step.direction))
        return out

    def _all_claims(self, robot_id: str) -> dict[str, Claims]:
        return {rid: self._claims(rid) for rid in self.plans if rid != robot_id}

    # -- waiting --------------------------------------------------------------------------

    def wait_for(self) -> dict[str, set[str]]:
        """Robot -> the robots it waits for."""
        return {rid: set(w.by) for rid, w in self.waits.items() if w.by}

    def all_holds(self) -> list[Hold]:
        return [
            Hold(rid, r, d) for rid, held in sorted(self.holds.items()) for r, d in held.items()
        ]


def _put(table: dict[str, T], key: str, value: T | None) -> None:
    if value is None:
        table.pop(key, None)
    else:
        table[key] = value


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of a wait-for graph (robots in order), or None."""
    colour: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        colour[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if colour.get(nxt) == 1:
                return stack[stack.index(nxt) :]
            if colour.get(nxt) is None and (found := visit(nxt)) is not None:
                return found
        stack.pop()
        colour[node] = 2
        return None

    for start in sorted(graph):
        if colour.get(start) is None and (found := visit(start)) is not None:
            return found
    return None


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Disjoint cycles of a wait-for graph: one found, its robots left out, the next."""
    out: list[list[str]] = []
    rest = {k: set(v) for k, v in graph.items()}
    while (cycle := find_cycle(rest)) is not None:
        out.append(cycle)
        gone = set(cycle)
        rest = {k: v - gone for k, v in rest.items() if k not in gone}
    return out
