"""The 3D scene built from an inline map and a FleetView, inspected on the viser server."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import viser

from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap
from protocol.robot import WHEELCHAIR_CATALOG
from tests.web.glb_reader import read_glb
from web.avatar import ARC_RGB, WAYPOINT_RGB, ChairNode
from web.fleet_view import FleetView
from web.floor import STATION_KIND_RGB
from web.models import RideInfo, RobotInfo
from web.parts import CHAIR_SEAT_RGB, WALL_RGB, WHEEL_RGB
from web.scene import FleetScene
from web.status import ROBOT_MODE_RGB, ROBOT_STATUS_RGB


def server_nodes(server: viser.ViserServer) -> dict[str, Any]:
    """The node registry of viser's server-side scene (what browsers will receive)."""
    return dict(server.scene._handle_from_node_name)


def robot(
    robot_id: str, x: float, status: str = "idle", *, y: float = 2.0, **extra: Any
) -> RobotInfo:
    return RobotInfo.model_validate(
        {"id": robot_id, "status": status, "pose": {"x": x, "y": y, "yaw_rad": 0.0}, **extra}
    )


def zigzag_y(k: int) -> float:
    """A path that swerves 5 cm every point: no point of its trail is simplified away."""
    return 2.0 + 0.05 * (k % 2)


def test_map_builds_floor_walls_stations_and_areas(
    server: viser.ViserServer, small_map: HospitalMap
) -> None:
    scene = FleetScene(server)
    scene.build_map(small_map)
    names = scene.node_names()
    assert {"/map/floor", "/map/walls", "/map/station_markers"} <= names
    stations = {n.split("/")[3] for n in names if n.startswith("/map/stations/")}
    assert stations == {"Depot", "Ward A bed 1", "Radiology", "Lab"}
    assert {"/map/areas/0", "/map/areas/1"} <= names
    assert names <= set(server_nodes(server))
    label = scene.map_nodes["/map/stations/Lab/label"]
    assert label.text == "Lab"  # the disc's colour says it is a destination
    assert tuple(label.position[:2]) == pytest.approx((9.0, 5.0))
    # every station's disc in one mesh, in its kind's colour, centred on the station
    markers = read_glb(scene.map_nodes["/map/station_markers"].glb_data)
    lab = markers.where(STATION_KIND_RGB["destination"])
    assert len(markers.vertices) == 4 * 32 and len(lab) == 2 * 32  # Radiology and Lab
    lab = lab[np.hypot(lab[:, 0] - 9.0, lab[:, 1] - 5.0) < 0.5]  # Lab's disc alone
    assert len(lab) == 32 and lab[:, :2].mean(axis=0) == pytest.approx((9.0, 5.0), abs=1e-6)
    assert np.hypot(lab[:, 0] - 9.0, lab[:, 1] - 5.0) == pytest.approx([0.12] * 32, abs=1e-6)


def test_the_walls_are_one_mesh_of_a_box_per_segment(
    server: viser.ViserServer, small_map: HospitalMap
) -> None:
    scene = FleetScene(server)
    scene.build_map(small_map)
    walls = scene.map_nodes["/map/walls"]
    boxes = np.asarray(walls.vertices).reshape(-1, 8, 3)  # one closed rectangle of four segments
    assert len(boxes) == 4 and tuple(walls.color) == WALL_RGB
    south, east = boxes[0], boxes[1]  # (0, 0) -> (12, 0), then (12, 0) -> (12, 8)
    assert np.ptp(south, axis=0) == pytest.approx((12.15, 0.15, 1.2), abs=1e-5)
    assert south.mean(axis=0) == pytest.approx((6.0, 0.0, 0.6), abs=1e-5)
    assert np.ptp(east, axis=0) == pytest.approx((0.15, 8.15, 1.2), abs=1e-5)  # yawed 90 degrees
    assert east.mean(axis=0) == pytest.approx((12.0, 4.0, 0.6), abs=1e-5)


def test_robots_get_body_wheels_heading_mode_colour_and_label(
    server: viser.ViserServer, small_map: HospitalMap
) -> None:
    view = FleetView()
    view.set_map(small_map)
    view.load_robots(
        [robot("tow-01", 2.0, mode="docking"), robot("tow-02", 5.0, "estopped")], now_s=0.0
    )
    scene = FleetScene(server)
    scene.build_map(small_map)
    scene.sync(view, now_s=0.0)
    names = scene.node_names()
    for rid in ("tow-01", "tow-02"):
        base = f"/robots/{rid}"
        assert {base, f"{base}/body", f"{base}/label"} <= names
        # the whole robot is one mesh (one draw call): nothing else drawn under its frame
        drawn = {n for n in server_nodes(server) if n.startswith(f"{base}/")}
        assert drawn == {f"{base}/body", f"{base}/label", f"{base}/chair"}
    assert names <= set(server_nodes(server))
    a, b = scene.avatars["tow-01"], scene.avatars["tow-02"]
    assert tuple(a.root.position) == pytest.approx((2.0, 2.0, 0.0))
    assert a.label.text == "tow-01"  # an idle robot's status is its halo's colour
    assert b.label.text == "tow-02 · estopped"
    mesh_a, mesh_b = read_glb(a.body.glb_data), read_glb(b.body.glb_data)
    # the deck in the status colour, the mode light in the mode colour
    deck = mesh_b.where(ROBOT_STATUS_RGB["estopped"])
    assert len(deck) == 8 and np.ptp(deck[:, 0]) == pytest.approx(0.56, abs=0.1)
    assert len(mesh_a.where(ROBOT_MODE_RGB["docking"])) == 8
    # the halo: the status colour 45 % of the way from the floor's
    floor, red = np.array(scene.floor_rgb), np.array(ROBOT_STATUS_RGB["estopped"])
    tint = tuple(int(c) for c in np.round(floor + 0.45 * (red - floor)))
    halo = mesh_b.where(tint)  # type: ignore[arg-type]
    assert len(halo) == 32 and np.hypot(halo[:, 0], halo[:, 1]).max() == pytest.approx(0.7)
    # the heading arrow points forward (+x), above the deck, its tip 0.55 m ahead
    tip = mesh_a.where((255, 255, 255))
    assert tip[:, 0].max() == pytest.approx(0.55) and tip[:, 0].min() == pytest.approx(0.1)
    assert np.all(tip[:, 2] > 0.2)
    # the front-left wheel is wheel 1: +x forward, +y left (DESIGN.md)
    wheels = mesh_a.where(WHEEL_RGB)
    front_left = wheels[(wheels[:, 0] > 0) & (wheels[:, 1] > 0)]
    assert len(wheels) == 64 and front_left[:, :2].mean(axis=0) == pytest.approx((0.20, 0.18))


def test_a_status_or_mode_change_recolours_the_robot_mesh(server: viser.ViserServer) -> None:
    view = FleetView()
    view.load_robots([robot("a", 2.0, "idle", mode="standalone")], now_s=0.0)
    scene = FleetScene(server)
    scene.sync(view, now_s=0.0)
    body = scene.avatars["a"].body
    idle = body.glb_data
    assert len(read_glb(idle).where(ROBOT_STATUS_RGB["idle"])) == 8
    scene.sync(view, now_s=0.1)
    assert body.glb_data is idle  # nothing changed: nothing resent
    view.load_robots([robot("a", 2.0, "paused", mode="standalone")], now_s=0.2)
    scene.sync(view, now_s=0.2)
    paused = read_glb(body.glb_data)
    assert len(paused.where(ROBOT_STATUS_RGB["paused"])) == 8
    assert len(paused.where(ROBOT_STATUS_RGB["idle"])) == 0
    view.load_robots([robot("a", 2.0, "paused", mode="docking")], now_s=0.3)
    scene.sync(view, now_s=0.3)
    docking = read_glb(body.glb_data)
    assert len(docking.where(ROBOT_MODE_RGB["docking"])) == 8
    assert len(docking.where(ROBOT_MODE_RGB["standalone"])) == 0
    assert scene.avatars["a"].body is body  # the same node, its mesh swapped


def test_moves_are_smoothed_then_reach_the_reported_pose(server: viser.ViserServer) -> None:
    view = FleetView()
    view.load_robots([robot("a", 2.0)], now_s=0.0)
    scene = FleetScene(server)
    scene.sync(view, now_s=0.0)
    view.load_robots([robot("a", 2.5)], now_s=0.1)
    scene.sync(view, now_s=1 / 15)
    x_after_one_frame = scene.avatars["a"].root.position[0]
    assert 2.0 < x_after_one_frame < 2.5  # glides, does not jump
    for k in range(2, 30):
        scene.sync(view, now_s=k / 15)
    assert scene.avatars["a"].root.position[0] == pytest.approx(2.5, abs=0.003)
    view.load_robots([robot("a", 9.0)], now_s=3.0)  # a 6.5 m jump snaps at once
    scene.sync(view, now_s=2.1)
    assert scene.avatars["a"].root.position[0] == pytest.approx(9.0)


def test_robots_gone_from_the_view_leave_the_scene(server: viser.ViserServer) -> None:
    view = FleetView()
    scene = FleetScene(server)
    for k in range(3):  # both move: each has a trail
        view.load_robots([robot("a", 1.0 + 0.3 * k), robot("b", 3.0 + 0.3 * k)], now_s=k * 0.1)
        scene.sync(view, now_s=k * 0.1)
    trails = scene.trails
    assert set(trails.body.parts) | set(trails.head.parts) == {"a", "b"}
    view.load_robots([robot("b", 3.6)], now_s=0.3)
    scene.sync(view, now_s=0.3)
    assert set(scene.avatars) == {"b"}
    assert not any(n.startswith("/robots/a") for n in server_nodes(server))
    # its trail left the fleet's trail node; b's stayed
    assert set(trails.body.parts) | set(trails.head.parts) == {"b"}


def test_overlays_follow_telemetry(server: viser.ViserServer, small_map: HospitalMap) -> None:
    view = FleetView()
    view.set_map(small_map)
    view.load_robots([robot("a", 4.0, "busy")], now_s=0.0)
    telemetry = {
        "robot_id": "a",
        "pose": {"x": 4.0, "y": 2.0, "yaw_rad": 0.0},
        "waypoints": [[4.2, 2.0], [4.4, 2.0], [4.6, 2.0]],
        "arc": [[9.0, 2.0], [9.7, 2.3], [10.0, 3.0]],
        "route": [{"color": "blue", "start": "Ward A bed 1", "end": "Radiology"}],
    }
    view.apply_event({"type": "robot.telemetry", "seq": 1, "data": telemetry}, now_s=0.0)
    scene = FleetScene(server)
    scene.build_map(small_map)
    scene.sync(view, now_s=0.0)
    layers = scene.layers
    # one node per kind for the whole fleet, each holding this robot's part
    overlay_nodes = {n for n in server_nodes(server) if n.startswith("/paths/")}
    assert overlay_nodes == {
        "/paths/waypoints",
        "/paths/arcs",
        "/paths/routes",
        "/paths/trails",  # a frame: drawn by none
        "/paths/trails/body",
        "/paths/trails/head",
    }
    waypoints, arc = layers.waypoints.node, layers.arcs.node
    assert waypoints.visible and np.asarray(waypoints.points)[:, 0] == pytest.approx(
        [4.2, 4.4, 4.6], abs=1e-2
    )
    assert np.all(np.asarray(waypoints.colors) == WAYPOINT_RGB)  # a colour per point
    assert arc.visible and np.asarray(arc.points).shape == (2, 2, 3)
    # drawn apart from the waypoint dots: its own colour, above them
    arc_z = np.asarray(arc.points)[:, :, 2]
    assert np.all(arc_z > np.asarray(waypoints.points)[:, 2].max() + 0.04)
    assert tuple(np.asarray(arc.colors).reshape(-1, 3)[0]) == ARC_RGB != WAYPOINT_RGB
    leg = layers.routes.node  # every leg in one node, each segment in its lane's colour
    pts = np.asarray(leg.points)
    assert leg.visible
    rgb = np.asarray(leg.colors)[:, 0]
    band = np.all(rgb == (30, 90, 220), axis=1)  # the blue lane's tape colour
    assert band.any() and np.all(rgb[~band] == (18, 54, 132))  # chevrons: darker
    assert np.all(pts[~band, :, 2] > pts[band, :, 2].max() + 0.015)  # and above the band
    pts = pts[band]
    assert pts[0, 0, :2] == pytest.approx((4.0, 2.0), abs=0.02)
    assert pts[-1, 1, :2] == pytest.approx((10.0, 6.0), abs=0.02)
    # nothing changed: no node is resent
    sends = [layer.sends for layer in (layers.waypoints, layers.arcs, layers.routes)]
    scene.sync(view, now_s=0.05)
    assert [layer.sends for layer in (layers.waypoints, layers.arcs, layers.routes)] == sends
    # the lane is lost: the agent drops its waypoints and the dispatcher marks a fault;
    # the last route stays in the telemetry but is no longer a plan
    lost = dict(telemetry, waypoints=[], arc=None)
    view.apply_event({"type": "robot.telemetry", "seq": 2, "data": lost}, now_s=0.1)
    view.load_robots([robot("a", 4.0, "fault")], now_s=0.1)
    scene.sync(view, now_s=0.1)
    assert not waypoints.visible and not arc.visible and not leg.visible


def test_the_fleet_s_waypoints_are_one_node_holding_every_robot_s(
    server: viser.ViserServer,
) -> None:
    view = FleetView()
    view.load_robots([robot(rid, x) for rid, x in (("a", 1.0), ("b", 5.0), ("c", 9.0))], now_s=0)
    for seq, (rid, x) in enumerate((("a", 1.0), ("b", 5.0), ("c", 9.0))):
        wps = [[x + 0.2 * k, 2.0] for k in range(1, 4 + seq)]
        tel = {"robot_id": rid, "pose": {"x": x, "y": 2.0, "yaw_rad": 0.0}, "waypoints": wps}
        view.apply_event({"type": "robot.telemetry", "seq": seq + 1, "data": tel}, now_s=0.0)
    scene = FleetScene(server)
    scene.sync(view, now_s=0.0)
    node = scene.layers.waypoints.node
    xs = np.asarray(node.points)[:, 0]
    assert len(xs) == 3 + 4 + 5  # every robot's waypoints in one point cloud
    for x, n in ((1.0, 3), (5.0, 4), (9.0, 5)):  # each robot's, near it
        assert np.sum((xs > x) & (xs < x + 1.1)) == n
    assert len(np.asarray(node.colors)) == len(xs)
    # one robot's waypoints change: the node is resent once, with the others untouched
    sends = scene.layers.waypoints.sends
    tel = {"robot_id": "b", "pose": {"x": 5.0, "y": 2.0, "yaw_rad": 0.0}, "waypoints": [[5.5, 2.0]]}
    view.apply_event({"type": "robot.telemetry", "seq": 9, "data": tel}, now_s=0.1)
    scene.sync(view, now_s=0.1)
    assert scene.layers.waypoints.sends == sends + 1
    xs = np.asarray(node.points)[:, 0]
    assert len(xs) == 3 + 1 + 5 and np.sum((xs > 5.0) & (xs < 6.1)) == 1


def test_chairs_wait_at_pickup_then_ride_on_the_robot(
    server: viser.ViserServer, small_map: HospitalMap
) -> None:
    view = FleetView()
    view.set_map(small_map)
    view.load_robots([robot("a", 1.5, ride_id="r1")], now_s=0.0)
    queued = {
        "id": "r1",
        "status": "queued",
        "pickup": "Ward A bed 1",
        "destination": "Radiology",
        "robot_id": "a",
        "created_at": "2025-01-01T10:00:00Z",
        "updated_at": "2025-01-01T10:00:00Z",
    }
    view.load_rides([RideInfo.model_validate(queued)])
    scene = FleetScene(server)
    scene.build_map(small_map)
    scene.sync(view, now_s=0.0)
    chair = scene.waiting["r1"]
    assert chair.root.visible and chair.model == "standard-18"
    assert chair.root.position[0] == pytest.approx(4.0 - WHEELCHAIR_CATALOG["standard-18"].l_v_m)
    assert "/waiting/r1/model" in server_nodes(server)  # the whole chair one mesh
    seat = read_glb(chair.mesh.glb_data if chair.mesh else b"").where(CHAIR_SEAT_RGB)
    model = WHEELCHAIR_CATALOG["standard-18"]
    assert np.ptp(seat[:, 1]) == pytest.approx(model.seat_width_m, abs=1e-6)
    assert not scene.avatars["a"].chair.root.visible

    towing = dict(queued, status="towing", updated_at="2025-01-01T10:04:00Z")
    view.load_rides([RideInfo.model_validate(towing)])
    scene.sync(view, now_s=0.1)
    assert "r1" not in scene.waiting
    docked = scene.avatars["a"].chair
    assert docked.root.visible
    assert tuple(docked.root.position) == pytest.approx(
        (-WHEELCHAIR_CATALOG["standard-18"].l_v_m, 0.0, 0.0)
    )


def test_a_chair_of_another_model_swaps_its_mesh_in_place(server: viser.ViserServer) -> None:
    chair = ChairNode(server.scene, "/waiting/r9")
    standard, wide = WHEELCHAIR_CATALOG["standard-18"], WHEELCHAIR_CATALOG["extra-wide-26"]
    chair.show(standard, Pose2D(1.0, 2.0, 0.0))
    mesh = chair.mesh
    assert mesh is not None and chair.root.visible
    seat = read_glb(mesh.glb_data).where(CHAIR_SEAT_RGB)
    assert np.ptp(seat[:, 1]) == pytest.approx(standard.seat_width_m, abs=1e-6)
    chair.show(wide, Pose2D(1.0, 2.0, 0.0))
    assert chair.mesh is mesh and chair.model == "extra-wide-26"  # one node, a new mesh
    seat = read_glb(mesh.glb_data).where(CHAIR_SEAT_RGB)
    assert np.ptp(seat[:, 1]) == pytest.approx(wide.seat_width_m, abs=1e-6)
    wheels = read_glb(mesh.glb_data).where(WHEEL_RGB)  # 3 cm tyres on the wider track
    assert np.ptp(wheels[:, 1]) == pytest.approx(wide.main_wheel_track_m + 0.03, abs=1e-6)


def test_trails_are_one_fading_node_and_a_head_since_its_last_refresh(
    server: viser.ViserServer,
) -> None:
    view = FleetView()
    scene = FleetScene(server)
    for k in range(20):
        view.load_robots(
            [
                robot("a", 1.0 + 0.1 * k, y=zigzag_y(k)),
                robot("b", 1.0 + 0.1 * k, y=5 + zigzag_y(k)),
            ],
            now_s=float(k),
        )
        scene.sync(view, now_s=float(k))
    trails = scene.trails
    assert {"/paths/trails/body", "/paths/trails/head"} <= set(server_nodes(server))
    body = trails.body.node  # refreshed every second: both robots' 20 points, one node
    pts = np.asarray(body.points)
    assert body.visible and pts.shape == (38, 2, 3)
    a_pts, a_rgb = trails.body.part("a")
    assert a_pts.shape == (19, 2, 3) and np.all(np.abs(a_pts[:, :, 1] - 2.025) < 0.03)
    assert a_pts[0, 0, 0] == pytest.approx(1.0, abs=1e-3)
    assert a_pts[-1, 1, 0] == pytest.approx(2.9, abs=1e-3)
    assert not trails.head.node.visible
    floor = np.array(scene.floor_rgb)
    rgb = a_rgb.astype(int)
    assert rgb.shape == (19, 2, 3)
    assert np.abs(rgb[0, 0] - floor).sum() < np.abs(rgb[-1, 1] - floor).sum()  # older is fainter
    # each robot's trail in its own colour
    assert not np.array_equal(trails.body.part("b")[1][-1], a_rgb[-1])


def test_a_moving_robot_resends_only_the_trail_heads(server: viser.ViserServer) -> None:
    view = FleetView()
    scene = FleetScene(server)
    for k in range(40):  # 20 frames a second: the bodies were last refreshed at 1.0 s
        view.load_robots(
            [robot("a", 1.0 + 0.1 * k, y=zigzag_y(k)), robot("b", 1.0)], now_s=k * 0.05
        )
        scene.sync(view, now_s=k * 0.05)
    trails = scene.trails
    body_sends = trails.body.sends
    view.load_robots([robot("a", 5.0), robot("b", 1.0)], now_s=1.96)
    scene.sync(view, now_s=1.96)
    assert trails.body.sends == body_sends  # the head grew, not the body
    head_sends = trails.head.sends
    scene.sync(view, now_s=1.97)
    assert trails.head.sends == head_sends  # nothing moved: nothing resent
    body, head = trails.body.part("a")[0], trails.head.part("a")[0]
    assert (len(body), len(head)) == (20, 20)  # 41 points: no gap, no overlap
    assert head[0, 0, 0] == pytest.approx(body[-1, 1, 0])
    assert head[-1, 1, 0] == pytest.approx(5.0)
    assert len(np.asarray(trails.head.node.points)) == 20  # b stood still: no head
    # a second later the bodies take the whole trails again and the heads are hidden
    scene.sync(view, now_s=2.5)
    assert trails.body.sends == body_sends + 1
    assert trails.body.part("a")[0].shape == (40, 2, 3)
    assert not trails.head.node.visible
    # a straight run is drawn as one segment, its colour fading along it
    for k in range(40):
        view.load_robots([robot("a", 5.0 + 0.1 * k), robot("b", 1.0)], now_s=3.0 + k * 0.05)
    scene.sync(view, now_s=6.0)
    straight = trails.body.part("a")[0]
    assert len(straight) < 45 and straight[-1, 1, :2] == pytest.approx((8.9, 2.0), abs=1e-3)
