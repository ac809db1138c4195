"""One robot in the 3D scene: its body and wheels, heading, docked chair, and the
overlays of what its agent is doing (waypoints, virtual arc, planned route), which it
hands to the fleet-wide overlay nodes (``web.overlays``: one node per kind for the
whole fleet; the trail is drawn there too, from the ``FleetView``'s trails).

Nodes are created once; each refresh sends only what changed (a pose that moved,
a colour that changed), so 20 robots at 15 Hz cost a few small messages per frame.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser

from protocol.geometry import Pose2D, wrap_angle
from protocol.hospital_map import HospitalMap
from protocol.robot import DEFAULT_WHEELCHAIR, WHEELCHAIR_CATALOG, RobotSpec, WheelchairModel
from protocol.states import RobotStatus
from web.glb import glb_bytes
from web.meshes import robot_mesh, wheelchair_mesh
from web.models import RobotInfo, Telemetry, finite_points
from web.overlays import FleetLayer
from web.parts import chair_in_robot, polyline_segments, yaw_quat
from web.route import fade_colors, route_geometry
from web.status import RGB, robot_has_order, robot_mode_rgb, robot_status_rgb

POSE_TAU_S = 0.08  # [s] display smoothing of reported poses (first-order lag)
SNAP_DISTANCE_M = 1.0  # [m] farther jumps are shown at once, not glided
POSE_EPS_M = 0.002  # [m] smaller moves are not sent to browsers
YAW_EPS_RAD = 0.003
HALO_TINT = 0.45  # the halo's colour: floor + 0.45 (status colour - floor)
WAYPOINT_RGB: RGB = (230, 0, 200)
ARC_RGB: RGB = (0, 190, 255)
Z_ROUTE_M, Z_WAYPOINT_M = 0.03, 0.05  # [m] overlay heights above the floor
Z_ARC_M = 0.10  # [m] the arc's line above the 9 cm waypoint dots that run along it
QUIET_STATUSES = frozenset({RobotStatus.IDLE, RobotStatus.BUSY, RobotStatus.CHARGING})


def smooth_pose(shown: Pose2D, target: Pose2D, *, dt_s: float, tau_s: float) -> Pose2D:
    """One step of a first-order lag toward the reported pose:
    p <- p + a (p* - p), a = 1 - exp(-dt / tau), yaw through its wrapped difference.
    Jumps beyond ``SNAP_DISTANCE_M`` snap."""
    if shown.distance_to(target) > SNAP_DISTANCE_M or tau_s <= 0:
        return target
    a = 1.0 - math.exp(-max(dt_s, 0.0) / tau_s)
    return Pose2D(
        shown.x_m + a * (target.x_m - shown.x_m),
        shown.y_m + a * (target.y_m - shown.y_m),
        wrap_angle(shown.yaw_rad + a * wrap_angle(target.yaw_rad - shown.yaw_rad)),
    )


def robot_caption(label: str, status: str) -> str:
    """The robot's name, and its status only when it wants a look: a working fleet's
    statuses are its halo colours and the fleet table, twenty of them in words
    (with the mode, its light's colour) crowded the map."""
    return label if status in QUIET_STATUSES else f"{label} · {status}"


@functools.lru_cache(maxsize=256)
def robot_glb(spec: RobotSpec, body_rgb: RGB, mode_rgb: RGB, halo_rgb: RGB) -> bytes:
    """The robot's one mesh in these colours; a fleet shares a few (status, mode) pairs."""
    mesh = robot_mesh(
        spec.drive, spec.camera, body_rgb=body_rgb, mode_rgb=mode_rgb, halo_rgb=halo_rgb
    )
    return glb_bytes(mesh)


@functools.lru_cache(maxsize=32)
def wheelchair_glb(model: WheelchairModel) -> bytes:
    return glb_bytes(wheelchair_mesh(model))


def halo_rgb(status_rgb: RGB, floor_rgb: RGB) -> RGB:
    """The halo's colour: floor + HALO_TINT (status colour - floor), opaque."""
    tint = fade_colors(status_rgb, floor_rgb, np.array([HALO_TINT]))[0]
    return (int(tint[0]), int(tint[1]), int(tint[2]))


class ChairNode:
    """A wheelchair drawn under ``name``: one mesh of its model, swapped when the
    model changes."""

    def __init__(self, scene: viser.SceneApi, name: str) -> None:
        self.scene = scene
        self.root = scene.add_frame(name, show_axes=False, visible=False)
        self.model: str | None = None
        self.pose: Pose2D | None = None
        self.mesh: viser.GlbHandle | None = None

    def show(self, model: WheelchairModel, pose: Pose2D) -> None:
        if model.name != self.model:
            if self.mesh is None:
                self.mesh = self.scene.add_glb(
                    f"{self.root.name}/model", wheelchair_glb(model), cast_shadow=False
                )
            else:
                self.mesh.glb_data = wheelchair_glb(model)
            self.model = model.name
        if pose != self.pose:
            self.root.position = (pose.x_m, pose.y_m, 0.0)
            self.root.wxyz = yaw_quat(pose.yaw_rad)
            self.pose = pose
        if not self.root.visible:
            self.root.visible = True

    def hide(self) -> None:
        if self.root.visible:
            self.root.visible = False

    def remove(self) -> None:
        self.root.remove()


@dataclass(frozen=True)
class OverlayLayers:
    """The fleet-wide nodes a robot's overlays go to (in G, under ``/paths``)."""

    waypoints: FleetLayer
    arcs: FleetLayer
    routes: FleetLayer

    def drop(self, robot_id: str) -> None:
        for layer in (self.waypoints, self.arcs, self.routes):
            layer.drop(robot_id)


class RobotAvatar:
    """Body nodes live under ``/robots/{id}`` (moved as one frame); its overlays are
    its parts of the fleet-wide ``layers``."""

    def __init__(
        self,
        scene: viser.SceneApi,
        robot_id: str,
        *,
        spec: RobotSpec,
        layers: OverlayLayers,
        on_click: Callable[[str, int], None] | None = None,
    ) -> None:
        self.scene = scene
        self.robot_id = robot_id
        self.spec = spec
        self.prefix = f"/robots/{robot_id}"
        self._add_body()
        self.layers = layers
        self.route_key: Any = None
        self.shown: Pose2D | None = None
        self.sent: dict[str, Any] = {}
        if on_click is not None:
            self.body.on_click(lambda event: on_click(robot_id, event.client_id))

    def _add_body(self) -> None:
        """One mesh for all of the robot (deck, wheels, mast, camera, ramp, mode light,
        heading arrow, halo): one draw call where there were eleven. Its colours are in
        its vertices; a status or mode change sends a new mesh (a few kB, rare)."""
        scene = self.scene
        self.root = scene.add_frame(self.prefix, show_axes=False)
        grey: RGB = (150, 150, 150)  # until the first status arrives
        self.colours: tuple[RGB, RGB, RGB] = (grey, grey, grey)
        self.body = scene.add_glb(
            f"{self.prefix}/body", robot_glb(self.spec, *self.colours), cast_shadow=False
        )
        self.label = scene.add_label(
            f"{self.prefix}/label", self.robot_id, position=(0.0, 0.0, 0.9), anchor="bottom-center"
        )
        self.chair = ChairNode(scene, f"{self.prefix}/chair")

    def _changed(self, key: str, value: Any) -> bool:
        old = self.sent.get(key, _MISSING)
        same = (
            isinstance(old, np.ndarray)
            and isinstance(value, np.ndarray)
            and old.shape == value.shape
            and np.array_equal(old, value)
        ) or (not isinstance(value, np.ndarray) and old == value)
        if same:
            return False
        self.sent[key] = value
        return True

    def update(
        self,
        robot: RobotInfo,
        *,
        pose: Pose2D | None,
        telemetry: Telemetry | None,
        docked_chair: str | None,
        hmap: HospitalMap | None,
        floor_rgb: RGB,
        dt_s: float,
    ) -> None:
        self._update_body(robot, pose, telemetry, dt_s, floor_rgb)
        self._update_chair(docked_chair)
        self._update_overlays(telemetry, hmap, show_route=robot_has_order(robot.status))

    def _update_body(
        self,
        robot: RobotInfo,
        pose: Pose2D | None,
        tel: Telemetry | None,
        dt_s: float,
        floor_rgb: RGB,
    ) -> None:
        if self._changed("visible", pose is not None):
            self.root.visible = pose is not None
        if pose is not None:
            self.shown = (
                pose
                if self.shown is None
                else smooth_pose(self.shown, pose, dt_s=dt_s, tau_s=POSE_TAU_S)
            )
            last = self.sent.get("pose")
            if last is None or (
                last.distance_to(self.shown) > POSE_EPS_M
                or abs(wrap_angle(last.yaw_rad - self.shown.yaw_rad)) > YAW_EPS_RAD
            ):
                self.sent["pose"] = self.shown
                self.root.position = (self.shown.x_m, self.shown.y_m, 0.0)
                self.root.wxyz = yaw_quat(self.shown.yaw_rad)
        mode = (tel.mode if tel is not None else None) or robot.mode
        if self._changed("colours", (robot.status, mode, floor_rgb)):
            status_rgb = robot_status_rgb(robot.status)
            colours = (status_rgb, robot_mode_rgb(mode), halo_rgb(status_rgb, floor_rgb))
            if colours != self.colours:  # two modes may share a colour: no new mesh then
                self.colours = colours
                self.body.glb_data = robot_glb(self.spec, *colours)
        text = robot_caption(robot.label, robot.status)
        if self._changed("label", text):
            self.label.text = text

    def _update_chair(self, model_name: str | None) -> None:
        """An unknown model name still shows a chair: the default one."""
        if model_name is None:
            self.chair.hide()
            return
        model = WHEELCHAIR_CATALOG.get(model_name, WHEELCHAIR_CATALOG[DEFAULT_WHEELCHAIR])
        self.chair.show(model, chair_in_robot(model))

    def _update_overlays(
        self, tel: Telemetry | None, hmap: HospitalMap | None, *, show_route: bool
    ) -> None:
        """Waypoints and arc as the agent sends them; the route only while the robot
        has an order (a faulted robot's last route is history, not a plan)."""
        wps = finite_points(tel.waypoints) if tel is not None else []
        points = np.array([[x, y, Z_WAYPOINT_M] for x, y in wps], dtype=np.float32)
        self.layers.waypoints.put_rgb(self.robot_id, points.reshape(-1, 3), WAYPOINT_RGB)
        arc = finite_points(tel.arc) if tel is not None else []
        segments = polyline_segments(np.array(arc), Z_ARC_M).astype(np.float32)
        self.layers.arcs.put_rgb(self.robot_id, segments.reshape(-1, 2, 3), ARC_RGB)
        route = tuple(tel.route) if tel is not None and show_route else ()
        if route != self.route_key:  # routes change only when re-planned
            self.route_key = route
            geo = route_geometry(route, hmap, z_m=Z_ROUTE_M)
            self.layers.routes.put(self.robot_id, geo.segments, geo.rgb)

    def remove(self) -> None:
        self.root.remove()
        self.layers.drop(self.robot_id)  # its waypoints, arc and route leave the fleet's nodes


_MISSING = object()
