"""The 3D fleet scene: the floor from the map, then every robot and waiting chair,
and what stands in the robots' way (``web.floor_overlay``).

``FleetScene.build_map`` draws the static part once per map (floor texture,
walls, station and area labels); ``FleetScene.sync`` runs at the render rate and
moves what the ``FleetView`` says moved. The robots' overlays are one node per kind
for the whole fleet (``web.overlays``), each resent at most once a sync and only
when one of its robots' parts changed. All messages of one sync are grouped with
``server.atomic()`` so a browser never shows half an update. Scene state lives on
the viser server, so every browser that connects sees the same fleet.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import cv2
import numpy as np
import viser

from protocol.hospital_map import HospitalMap
from protocol.robot import WHEELCHAIR_CATALOG, RobotSpec
from web.avatar import ChairNode, OverlayLayers, RobotAvatar
from web.fleet_view import FleetView
from web.floor import STATION_KIND_RGB, FloorImage, render_floor
from web.floor_overlay import FloorOverlay
from web.glb import LINEAR_MIPMAP_NEAREST, glb_bytes, image_quad_glb
from web.meshes import merged, part_mesh
from web.overlays import FleetLayer, FleetTrails
from web.parts import WALL_RGB, CylinderPart, wall_boxes
from web.route import ROUTE_WIDTH_PX
from web.status import RGB, stable_rgb

FLOOR_JPEG_QUALITY = 88
STATION_MARKER_RADIUS_M = 0.12  # [m]
# The camera looks at the floor from the south, 60 degrees down: steep enough that
# the labels of one ward do not stack on each other, shallow enough to see the walls
# and robots as solids. The control panel is docked to the right, so a 960 x 600
# window leaves the 3D view about as wide as it is high: the floor is fitted to that.
CAMERA_ELEVATION_RAD = math.radians(60.0)
CAMERA_DIRECTION = np.array([0.0, -math.cos(CAMERA_ELEVATION_RAD), math.sin(CAMERA_ELEVATION_RAD)])
VIEW_ASPECT = 0.95  # width / height of the 3D view the floor must fit in
VIEW_FILL = 0.92  # of the view's half-width and half-height the floor may use


def station_caption(name: str, area_names: list[str]) -> str:
    """A station's name without the name of the area it is named after ("ward-a-3"
    in "ward-a" reads "3"): the area's own label says the rest, and seven pickups
    along a ward no longer print their ward seven times over each other."""
    prefixes = [a for a in area_names if name.startswith(f"{a}-") and len(name) > len(a) + 1]
    return name[len(max(prefixes, key=len)) + 1 :] if prefixes else name


def fit_distance(
    points: np.ndarray, direction: np.ndarray, *, fov_rad: float, aspect: float = VIEW_ASPECT
) -> float:
    """Smallest distance d along the unit ``direction`` from which a camera looking
    back at the origin sees every point (relative to the origin) in its view.

    With f = -direction the view axis, r = f x z / |f x z| its right and u = r x f its
    up, a point p lies at depth d - p . direction and shows when
    |p . r| <= t_h (d - p . direction) and |p . u| <= t_v (d - p . direction), where
    t_v = VIEW_FILL tan(fov / 2) (viser's fov is vertical) and t_h = aspect t_v; so
    d = max over the points of max(|p . r| / t_h, |p . u| / t_v) + p . direction.
    """
    forward = -direction
    right = np.cross(forward, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    t_v = VIEW_FILL * np.tan(fov_rad / 2)
    t_h = aspect * t_v
    need = np.maximum(np.abs(points @ right) / t_h, np.abs(points @ up) / t_v)
    return float(np.max(need + points @ direction))


class FleetScene:
    """Owns every scene node the dashboard creates; ``nodes`` maps names to handles."""

    def __init__(
        self,
        server: viser.ViserServer,
        *,
        spec: RobotSpec | None = None,
        on_robot_click: Callable[[str, int], None] | None = None,
    ) -> None:
        self.server = server
        self.scene = server.scene
        self.spec = spec or RobotSpec()
        self.on_robot_click = on_robot_click
        self.map: HospitalMap | None = None
        self.map_nodes: dict[str, Any] = {}
        self.avatars: dict[str, RobotAvatar] = {}
        self.waiting: dict[str, ChairNode] = {}
        self.floor_rgb: RGB = (206, 204, 197)
        self._last_sync_s: float | None = None
        self.scene.set_up_direction("+z")
        # No image-based lighting: viser's default HDRI made every frame cost about a
        # second in software WebGL (0.8 -> 39 animation frames/s for the bare map,
        # cli/bench/browser_pages.py); a sky light in its place keeps walls and robots bright.
        # No shadows either: with 20 robots they halved the frame rate there.
        self.scene.configure_environment_map(None)
        self.scene.configure_default_lights(cast_shadow=False)
        self.scene.add_light_hemisphere(
            "/lights/sky", sky_color=(255, 255, 255), ground_color=(150, 150, 150), intensity=2.0
        )
        self.layers = OverlayLayers(
            waypoints=FleetLayer(
                self.scene, "/paths/waypoints", "points", point_size=0.09, point_shape="circle"
            ),
            arcs=FleetLayer(self.scene, "/paths/arcs", "segments", thickness=4.0),
            routes=FleetLayer(self.scene, "/paths/routes", "segments", thickness=ROUTE_WIDTH_PX),
        )
        self.trails = FleetTrails(self.scene, "/paths/trails")
        self.floor = FloorOverlay(self.scene)  # people, parked objects, blocked robots

    # -- static map -----------------------------------------------------------
    def build_map(self, hmap: HospitalMap) -> None:
        """(Re)draw the floor, walls and labels; robots stay, their overlays are redrawn."""
        for node in self.map_nodes.values():
            node.remove()
        self.map_nodes = {}
        self.map = hmap
        self.floor_rgb = hmap.floor.tile_rgb
        self._add_floor(render_floor(hmap))
        self._add_walls(hmap)
        self._add_station_markers(hmap)
        area_names = [area.name for area in hmap.areas]
        for st in hmap.stations:
            self._add_station_label(st.name, station_caption(st.name, area_names), st.pose)
        for i, area in enumerate(hmap.areas):
            cx, cy = np.asarray(area.polygon, dtype=np.float64).mean(axis=0)
            name = f"/map/areas/{i}"
            self._add(
                name,
                self.scene.add_label(
                    name,
                    area.name,
                    position=(float(cx), float(cy), 1.6),
                    font_screen_scale=1.3,
                    anchor="center-center",
                ),
            )
        for avatar in self.avatars.values():
            avatar.route_key = None
        self._aim_camera(*hmap.floor.size_m)

    def _add(self, name: str, node: Any) -> None:
        self.map_nodes[name] = node

    def _add_floor(self, floor: FloorImage) -> None:
        """The floor texture on one unlit, opaque rectangle (web.glb.image_quad_glb),
        sampled from the nearest mipmap level: the overview shrinks it about four
        times, where sampling the full image would speckle the grout and tapes, and
        blending two levels (viser's image default) costs a third more a frame."""
        ok, jpeg = cv2.imencode(
            ".jpg",
            cv2.cvtColor(floor.rgb, cv2.COLOR_RGB2BGR),
            [cv2.IMWRITE_JPEG_QUALITY, FLOOR_JPEG_QUALITY],
        )
        if not ok:
            raise RuntimeError("OpenCV could not encode the floor as JPEG")
        glb = image_quad_glb(jpeg.tobytes(), floor.size_m, min_filter=LINEAR_MIPMAP_NEAREST)
        self._add("/map/floor", self.scene.add_glb("/map/floor", glb, cast_shadow=False))

    def _add_walls(self, hmap: HospitalMap) -> None:
        """Every wall segment in one mesh of one colour: one draw call for the map's walls."""
        boxes = [box for i, wall in enumerate(hmap.walls) for box in wall_boxes(wall, i)]
        if boxes:
            mesh = merged([part_mesh(box) for box in boxes])
            self._add(
                "/map/walls",
                self.scene.add_mesh_simple(
                    "/map/walls",
                    mesh.vertices_m,
                    mesh.faces,
                    color=WALL_RGB,
                    flat_shading=True,
                    cast_shadow=False,
                ),
            )

    def _add_station_markers(self, hmap: HospitalMap) -> None:
        """A disc at every station in its kind's colour, all in one vertex-coloured mesh."""
        discs = [
            CylinderPart(
                st.name,
                STATION_MARKER_RADIUS_M,
                0.02,
                (st.pose.x, st.pose.y, 0.01),
                STATION_KIND_RGB.get(st.kind, (0, 0, 0)),
                sides=16,
            )
            for st in hmap.stations
        ]
        if discs:
            glb = glb_bytes(merged([part_mesh(disc) for disc in discs]))
            name = "/map/station_markers"
            self._add(name, self.scene.add_glb(name, glb, cast_shadow=False))

    def _add_station_label(self, name: str, caption: str, pose: Any) -> None:
        """The station's caption, small, just above its disc (whose colour is its kind)."""
        base = f"/map/stations/{name}"
        self._add(
            f"{base}/label",
            self.scene.add_label(
                f"{base}/label",
                caption,
                position=(pose.x, pose.y, 0.35),
                font_screen_scale=0.8,
                anchor="bottom-center",
            ),
        )

    def _aim_camera(self, width_m: float, height_m: float) -> None:
        """Look at the floor's centre from the south, as close as lets it all show."""
        cam = self.server.initial_camera
        centre = np.array([width_m / 2, height_m / 2, 0.0])
        corners = np.array([[x, y, 0.0] for x in (0.0, width_m) for y in (0.0, height_m)])
        distance = fit_distance(corners - centre, CAMERA_DIRECTION, fov_rad=cam.fov)
        cam.look_at = tuple(centre)
        cam.position = tuple(centre + distance * CAMERA_DIRECTION)
        cam.up = (0.0, 0.0, 1.0)

    # -- live state -----------------------------------------------------------
    def sync(self, view: FleetView, *, now_s: float) -> None:
        """Bring robots, overlays and waiting chairs in line with ``view``."""
        dt_s = 0.0 if self._last_sync_s is None else now_s - self._last_sync_s
        self._last_sync_s = now_s
        with self.server.atomic():
            for gone in set(self.avatars) - set(view.robots):
                self.avatars.pop(gone).remove()
            for robot_id, robot in view.robots.items():
                avatar = self.avatars.get(robot_id)
                if avatar is None:
                    avatar = RobotAvatar(
                        self.scene,
                        robot_id,
                        spec=self.spec,
                        layers=self.layers,
                        on_click=self.on_robot_click,
                    )
                    self.avatars[robot_id] = avatar
                avatar.update(
                    robot,
                    pose=view.poses.get(robot_id),
                    telemetry=view.telemetry.get(robot_id),
                    docked_chair=view.docked_chair(robot_id),
                    hmap=view.map,
                    floor_rgb=self.floor_rgb,
                    dt_s=dt_s,
                )
            self._sync_overlays(view, now_s)
            self._sync_waiting(view)
            self.floor.sync(snapshot=view.fresh_floor(now_s), robots=view.robots, poses=view.poses)

    def _sync_overlays(self, view: FleetView, now_s: float) -> None:
        """Resend each fleet-wide overlay node whose robots' parts changed this frame."""
        trails = {
            rid: (trail, stable_rgb(rid))
            for rid, trail in view.trails.items()
            if rid in view.robots
        }
        self.trails.sync(trails, self.floor_rgb, now_s)
        for layer in (self.layers.waypoints, self.layers.arcs, self.layers.routes):
            layer.flush()

    def _sync_waiting(self, view: FleetView) -> None:
        """A chair at the pickup station of every ride still waiting for its robot."""
        wanted = view.waiting_chairs()
        for ride_id in set(self.waiting) - set(wanted):
            self.waiting.pop(ride_id).remove()
        for ride_id, (pose, model) in wanted.items():
            node = self.waiting.get(ride_id)
            if node is None:
                node = self.waiting[ride_id] = ChairNode(self.scene, f"/waiting/{ride_id}")
            node.show(WHEELCHAIR_CATALOG[model], pose)

    def node_names(self) -> set[str]:
        """Every node this scene created and still holds (map, robots, chairs)."""
        names = set(self.map_nodes)
        layers = (self.layers.waypoints, self.layers.arcs, self.layers.routes)
        names |= {layer.name for layer in (*layers, *self.trails.layers)}
        names |= self.floor.node_names()
        for avatar in self.avatars.values():
            names.add(avatar.root.name)
            names |= {avatar.body.name, avatar.label.name, avatar.chair.root.name}
            if avatar.chair.mesh is not None:
                names.add(avatar.chair.mesh.name)
        for chair in self.waiting.values():
            names.add(chair.root.name)
            if chair.mesh is not None:
                names.add(chair.mesh.name)
        return names
