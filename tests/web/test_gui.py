"""The control panel: the ride form posts what is selected and shows refusals,
admin buttons exist only for admins, the robot panel shows camera, mask and plot."""

from __future__ import annotations

import base64
from concurrent.futures import Future
from datetime import UTC, datetime

import cv2
import numpy as np
import pytest
import viser

from protocol.hospital_map import HospitalMap
from web.client import ApiError, DispatcherUnreachable
from web.fleet_view import FleetView
from web.gui import FleetGui
from web.models import RideInfo, RideRequest, RobotAction, RoutePreview
from web.ride_panel import station_choices


class RecordingActions:
    def __init__(self, error: Exception | None = None) -> None:
        self.error = error
        self.previews: list[tuple[str, str]] = []
        self.pending: list[Future[RoutePreview]] = []
        self.hold_previews = False
        self.rides: list[RideRequest] = []
        self.commands: list[tuple[str, RobotAction]] = []
        self.cancelled: list[str] = []

    def create_ride(self, request: RideRequest) -> RideInfo:
        if self.error is not None:
            raise self.error
        self.rides.append(request)
        return RideInfo(
            id="0123456789abcdef",
            status="queued",
            pickup=request.pickup,
            destination=request.destination,
            created_at=datetime(2025, 1, 1, tzinfo=UTC),
        )

    def cancel_ride(self, ride_id: str) -> RideInfo:
        if self.error is not None:
            raise self.error
        self.cancelled.append(ride_id)
        return RideInfo(
            id=ride_id,
            status="cancelled",
            pickup="A",
            destination="B",
            created_at=datetime(2025, 1, 1, tzinfo=UTC),
        )

    def command_robot(self, robot_id: str, action: RobotAction) -> None:
        if self.error is not None:
            raise self.error
        self.commands.append((robot_id, action))

    def preview_route(self, pickup: str, destination: str) -> Future[RoutePreview]:
        self.previews.append((pickup, destination))
        future: Future[RoutePreview] = Future()
        self.pending.append(future)
        if not self.hold_previews:
            self.answer(future, pickup, destination)
        return future

    def answer(self, future: Future[RoutePreview], pickup: str, destination: str) -> None:
        if self.error is not None:
            future.set_exception(self.error)
            return
        leg = {"lane_id": "blue-main", "color": "blue", "start_xy": [4, 2], "end_xy": [10, 6]}
        future.set_result(
            RoutePreview.model_validate(
                {"distance_m": 10.57, "eta_s": 21.1, "transfers": 0, "legs": [leg]}
            )
        )


def test_station_choices_offer_pickups_first_and_no_depots(small_map: HospitalMap) -> None:
    pickups, destinations = station_choices(small_map)
    assert pickups == ("Ward A bed 1", "Radiology", "Lab")
    assert destinations == ("Radiology", "Lab", "Ward A bed 1")


def test_request_form_posts_the_selected_ride(
    server: viser.ViserServer, small_map: HospitalMap
) -> None:
    actions = RecordingActions()
    gui = FleetGui(server.gui, actions, is_admin=False)
    assert gui.rides.request_button.disabled  # no map yet: nothing to request
    gui.rides.set_map(small_map)
    assert not gui.rides.request_button.disabled
    assert (gui.rides.pickup.value, gui.rides.destination.value) == ("Ward A bed 1", "Radiology")
    gui.rides.destination.value = "Lab"
    gui.rides.priority.value = "urgent"
    gui.rides.wheelchair.value = "bariatric-22"
    message = gui.rides.submit_ride()
    assert actions.rides == [
        RideRequest(
            pickup="Ward A bed 1",
            destination="Lab",
            priority="urgent",
            wheelchair_model="bariatric-22",
        )
    ]
    assert message == "ride 01234567 queued: Ward A bed 1 → Lab"
    assert "color:green" in gui.rides.request_result.content


def test_refused_ride_shows_the_dispatcher_reason(
    server: viser.ViserServer, small_map: HospitalMap
) -> None:
    actions = RecordingActions(ApiError(422, "destination: must differ from pickup"))
    gui = FleetGui(server.gui, actions, is_admin=False)
    gui.rides.set_map(small_map)
    message = gui.rides.submit_ride()
    assert message == "ride refused: HTTP 422: destination: must differ from pickup"
    assert "color:red" in gui.rides.request_result.content
    assert "must differ from pickup" in gui.rides.request_result.content


def test_staff_can_stop_robots_only_admins_restart_them(server: viser.ViserServer) -> None:
    staff = FleetGui(server.gui, RecordingActions(), is_admin=False)
    assert set(staff.robot_panel.buttons) == {"estop", "pause"}
    admin = FleetGui(server.gui, RecordingActions(), is_admin=True)
    assert set(admin.robot_panel.buttons) == {"estop", "pause", "resume", "release"}
    assert admin.robot_panel.buttons["estop"].color == "red"


def test_admin_actions_go_to_the_selected_robot(server: viser.ViserServer) -> None:
    actions = RecordingActions()
    gui = FleetGui(server.gui, actions, is_admin=True)
    panel = gui.robot_panel
    assert panel.run_action("estop") == "select a robot first"
    view = FleetView()
    view.apply_event({"type": "robot.updated", "data": {"id": "tow-02", "status": "busy"}}, now_s=0)
    gui.refresh(view, now_s=0.0)
    assert panel.selected == "tow-02"
    assert panel.run_action("estop") == "estop sent to tow-02"
    assert actions.commands == [("tow-02", "estop")]
    actions.error = DispatcherUnreachable("cannot reach the dispatcher at http://x")
    assert (
        panel.run_action("pause") == "pause tow-02 refused: cannot reach the dispatcher at http://x"
    )


def _jpeg_b64(image: np.ndarray) -> str:
    ok, buf = cv2.imencode(".jpg", image)
    assert ok
    return base64.b64encode(buf.tobytes()).decode()


def _png_b64(image: np.ndarray) -> str:
    ok, buf = cv2.imencode(".png", image)
    assert ok
    return base64.b64encode(buf.tobytes()).decode()


def test_robot_panel_shows_thumbnail_mask_and_cross_track(server: viser.ViserServer) -> None:
    gui = FleetGui(server.gui, RecordingActions(), is_admin=False)
    view = FleetView()
    view.apply_event(
        {"type": "robot.updated", "data": {"id": "a", "status": "busy", "name": "Tow A"}}, now_s=0
    )
    frame_bgr = np.zeros((48, 64, 3), dtype=np.uint8)
    frame_bgr[:] = (255, 0, 0)  # pure blue in OpenCV's BGR
    mask = np.zeros((48, 64, 3), dtype=np.uint8)
    mask[:, 20:40] = 255
    for k, d in enumerate([0.01, -0.02, 0.03]):
        telemetry = {
            "robot_id": "a",
            "cross_track_m": d,
            "thumbnail_jpeg_b64": _jpeg_b64(frame_bgr),
        }
        telemetry["mask_png_b64"] = _png_b64(mask)  # the dispatcher relays the mask as PNG
        view.apply_event({"type": "robot.telemetry", "data": telemetry}, now_s=float(k))
    assert gui.refresh(view, now_s=2.0)
    assert not gui.refresh(view, now_s=2.1)  # tables refresh at 2 Hz, not every frame
    panel = gui.robot_panel
    camera = panel.camera.image
    assert (
        camera.shape == (48, 64, 3) and camera[24, 32, 2] > 200 and camera[24, 32, 0] < 50
    )  # shown as RGB
    assert panel.mask.image[24, 30, 0] > 200 and panel.mask.image[24, 5, 0] < 50
    t, d_cm = panel.plot.data
    assert list(t) == [-2.0, -1.0, 0.0]
    assert list(d_cm) == pytest.approx([1.0, -2.0, 3.0])
    assert "Tow A" in panel.summary.content and "busy" in panel.summary.content
    assert "Camera: live" in panel.images_age.content


def test_robot_panel_keeps_the_last_images_while_the_agent_sends_none(
    server: viser.ViserServer,
) -> None:
    """Docking or charging, agents send no images: the last ones stay, with their age."""
    gui = FleetGui(server.gui, RecordingActions(), is_admin=False)
    view = FleetView()
    view.apply_event({"type": "robot.updated", "data": {"id": "a"}}, now_s=0)
    frame = np.full((48, 64, 3), (0, 0, 255), dtype=np.uint8)  # red in BGR
    tel = {"robot_id": "a", "thumbnail_jpeg_b64": _jpeg_b64(frame)}
    view.apply_event({"type": "robot.telemetry", "data": tel}, now_s=1.0)
    view.apply_event(
        {"type": "robot.telemetry", "data": {"robot_id": "a", "mode": "docking"}}, now_s=5.0
    )
    gui.refresh(view, now_s=13.0)
    panel = gui.robot_panel
    assert panel.camera.image.shape == (48, 64, 3) and panel.camera.image[24, 32, 0] > 200
    assert "last image 12 s ago" in panel.images_age.content


def test_corrupt_thumbnail_shows_a_placeholder(server: viser.ViserServer) -> None:
    gui = FleetGui(server.gui, RecordingActions(), is_admin=False)
    view = FleetView()
    view.apply_event({"type": "robot.updated", "data": {"id": "a"}}, now_s=0)
    view.apply_event(
        {
            "type": "robot.telemetry",
            "data": {"robot_id": "a", "thumbnail_jpeg_b64": "bm90IGEganBlZw=="},
        },
        now_s=0,
    )
    gui.refresh(view, now_s=1.0)
    image = gui.robot_panel.camera.image
    assert image.shape[:2] == (120, 160) and int(image[5, 5, 0]) == 225


def test_cancel_offers_only_rides_without_a_patient_on_board(server: viser.ViserServer) -> None:
    actions = RecordingActions()
    gui = FleetGui(server.gui, actions, is_admin=False)
    view = FleetView()
    for rid, status in (
        ("11", "queued"),
        ("12", "towing"),
        ("13", "to_pickup"),
        ("14", "completed"),
    ):
        ride = {
            "id": rid,
            "status": status,
            "pickup": "Lab",
            "destination": "Radiology",
            "created_at": f"2025-01-01T10:{rid}:00Z",
        }
        view.apply_event({"type": "ride.updated", "data": ride}, now_s=0)
    gui.refresh(view, now_s=0.0)
    panel = gui.rides
    assert panel.cancel_choice.options == (
        "11 · queued · Lab → Radiology",
        "13 · to_pickup · Lab → Radiology",
    )
    assert not panel.cancel_button.disabled
    panel.cancel_choice.value = "13 · to_pickup · Lab → Radiology"  # type: ignore[misc]
    assert panel.cancel_selected() == "ride 13 cancelled"
    assert actions.cancelled == ["13"]
    actions.error = ApiError(409, "ride 11 is docking; it can no longer be cancelled")
    panel.cancel_choice.value = "11 · queued · Lab → Radiology"  # type: ignore[misc]
    assert (
        panel.cancel_selected()
        == "ride 11 not cancelled: HTTP 409: ride 11 is docking; it can no longer be cancelled"
    )
    assert "color:red" in panel.cancel_result.content


def test_cancel_is_disabled_without_cancellable_rides(server: viser.ViserServer) -> None:
    gui = FleetGui(server.gui, RecordingActions(), is_admin=False)
    gui.refresh(FleetView(), now_s=0.0)
    assert gui.rides.cancel_button.disabled
    assert gui.rides.cancel_selected() == "no ride selected"


def test_choosing_stations_previews_the_route(
    server: viser.ViserServer, small_map: HospitalMap
) -> None:
    actions = RecordingActions()
    gui = FleetGui(server.gui, actions, is_admin=False, scene=server.scene)
    gui.rides.set_map(small_map)
    assert actions.previews[-1] == ("Ward A bed 1", "Radiology")
    assert "Route: 11 m, about 21 s, 0 lane changes: blue" in gui.rides.route_info.content
    assert gui.rides.preview_nodes == []  # the form's defaults are described, not drawn
    gui.rides.request_preview(draw=True)  # what a person choosing a station triggers
    (band,) = gui.rides.preview_nodes  # band and chevrons: one node
    assert band.name == "/preview/legs"
    colours = {tuple(c) for c in np.asarray(band.colors).reshape(-1, 3)}
    assert colours == {(30, 90, 220), (18, 54, 132)}  # the blue tape, its chevrons darker
    gui.rides.submit_ride()
    assert gui.rides.preview_nodes == []  # the ride's robot now shows its own route
    gui.rides.destination.value = "Ward A bed 1"  # type: ignore[misc]  # same as pickup: no route
    assert actions.previews[-1] != ("Ward A bed 1", "Ward A bed 1")
    assert gui.rides.route_info.content == "" and gui.rides.preview_nodes == []


def test_route_preview_shows_why_there_is_none(
    server: viser.ViserServer, small_map: HospitalMap
) -> None:
    actions = RecordingActions(
        ApiError(422, "destination: no towing route from Ward A bed 1 to Lab")
    )
    gui = FleetGui(server.gui, actions, is_admin=False)
    gui.rides.set_map(small_map)
    assert "no route: HTTP 422: destination: no towing route" in gui.rides.route_info.content


def test_a_late_preview_answer_does_not_replace_a_newer_one(
    server: viser.ViserServer, small_map: HospitalMap
) -> None:
    actions = RecordingActions()
    actions.hold_previews = True
    gui = FleetGui(server.gui, actions, is_admin=False)
    gui.rides.set_map(small_map)
    gui.rides.destination.value = "Lab"  # type: ignore[misc]
    newest = actions.pending[-1]
    actions.error = ApiError(422, "destination: no towing route")
    actions.answer(newest, "Ward A bed 1", "Lab")
    actions.error = None
    for older in actions.pending[:-1]:
        actions.answer(older, "Ward A bed 1", "Radiology")  # answers arriving out of order
    assert "no towing route" in gui.rides.route_info.content


def test_a_chair_too_wide_for_the_expander_is_flagged(server: viser.ViserServer) -> None:
    gui = FleetGui(server.gui, RecordingActions(), is_admin=False)
    assert gui.rides.chair_info.content == ""
    gui.rides.wheelchair.value = "extra-wide-26"  # type: ignore[misc]  # viser's setter
    assert (
        "casters 0.62 m apart, wider than the Expander reaches (0.56 m)"
        in gui.rides.chair_info.content
    )
    gui.rides.wheelchair.value = "bariatric-22"  # type: ignore[misc]
    assert gui.rides.chair_info.content == ""
