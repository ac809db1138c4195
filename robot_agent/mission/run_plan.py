"""Where a run of edges goes: the lane to follow on each edge and where each edge stops.

A run is the edges from a node where the robot stands to the next node where it
must stop (``run_end``: a station with actions, or the order's end); the nodes
between are transfers (``transfers.TransferPlan``: on the node, or past it along
the old tape). The last edge stops at the run's stop point in G: a station, the
pre-dock pose ahead of a waiting chair, or the towed chair's axle. All of it is
geometry in G, planned once when the run starts; ``edge_run.RunDriver`` drives
it, measuring the steered point against it every tick.
"""

from __future__ import annotations

from protocol.agent_link import Order
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap
from robot_agent.mission.edge_path import EdgePath
from robot_agent.mission.transfers import TransferPlan

TRANSFER_REACH_M = 1.0  # [m] waypoints ending this close to a transfer node reached it


def run_end(order: Order, first_edge: int) -> int:
    """Index of the node where the run starting with ``first_edge`` must stop: a station,
    a node with actions, the order's end, or the last released node (the base's end)."""
    for i in range(first_edge + 1, len(order.nodes)):
        node = order.nodes[i]
        if node.kind != "transfer" or node.actions or i >= len(order.edges):
            return i
        if not order.edges[i].released:
            return i
    return len(order.nodes) - 1


class RunPlan:
    """Edges ``first_edge`` .. ``end_node - 1`` of ``order``, the last one ending at ``stop_g``."""

    def __init__(
        self, order: Order, first_edge: int, *, stop_g: tuple[float, float], hospital: HospitalMap
    ) -> None:
        self.order = order
        self.first_edge = first_edge
        self.end_node = run_end(order, first_edge)
        self.stop_g = stop_g
        self.off_node = False  # cut short: the run ends where no node is
        self.transfers = TransferPlan()
        self._paths = [
            EdgePath.of(order.edges[i], order.nodes[i], order.nodes[i + 1])
            for i in range(first_edge, self.end_node)
        ]
        for k in range(first_edge, self.end_node - 1):
            i = k - first_edge
            self._paths[i] = self.transfers.plan(order, k, self._paths[i], hospital)

    def path(self, edge_index: int) -> EdgePath:
        """The lane followed on edge ``edge_index`` (past a transfer node if it overruns)."""
        return self._paths[edge_index - self.first_edge]

    def is_last(self, edge_index: int) -> bool:
        return edge_index == self.end_node - 1

    def turns_away(self, edge_index: int) -> bool:
        """The lane after edge ``edge_index`` leaves it at an angle: a towed chair pivots."""
        return edge_index in self.transfers.turning

    def edge_stop_g(self, edge_index: int) -> tuple[float, float]:
        """An edge's stop: the run's stop on the last edge, else its transfer's."""
        if self.is_last(edge_index):
            return self.stop_g
        return self.transfers.stops[edge_index]

    def to_stop_m(self, edge_index: int, xy: tuple[float, float]) -> float:
        """Along edge ``edge_index``'s lane from ``xy`` to the edge's stop (< 0: past it)."""
        path = self.path(edge_index)
        return path.progress_m(self.edge_stop_g(edge_index)) - path.progress_m(xy)

    def end_tolerance_m(self, edge_index: int, *, towing: bool, arrive_m: float) -> float:
        """A transfer is reached where the old tape ends; a station needs the stop itself
        (within ``arrive_m``), and so does a towed chair that must pivot onto a lane
        turning away there."""
        pivot = towing and self.turns_away(edge_index)
        return arrive_m if self.is_last(edge_index) or pivot else TRANSFER_REACH_M

    def corner_end_g(self, edge_index: int) -> Pose2D | None:
        """Where the followed path must end, if the old tape turns a corner on a transfer
        onto a lane that turns away: on the node, facing along the edge's end."""
        if edge_index not in self.transfers.corners:
            return None
        x, y = self.transfers.stops[edge_index]
        path = self.path(edge_index)
        return Pose2D(x, y, path.heading_at(path.length_m))

    def cut_short(self, edge_index: int, xy: tuple[float, float], distance_m: float) -> None:
        """End the run ``distance_m`` past ``xy`` along edge ``edge_index``, off any node."""
        path = self.path(edge_index)
        self.stop_g = path.point_at(path.progress_m(xy) + distance_m)
        self.end_node = edge_index + 1
        self.off_node = True
        self._paths = self._paths[: self.end_node - self.first_edge]
