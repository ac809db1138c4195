"""The Rides tab's "Docking help": shown while a ride's docking waits for staff, with
the robot's measured offset; its Retry docking button asks the dispatcher, and a
refusal's reason is shown."""

from __future__ import annotations

from datetime import UTC, datetime

import httpx
import pytest
import viser

from tests.web.test_gui import RecordingActions
from web.client import ApiError, DispatcherClient
from web.fleet_view import FleetView
from web.gui import FleetGui
from web.models import RideInfo

REPORT = (
    "chair out of reach: its casters stand 29.6 cm to the patient's left and 1.2 cm behind "
    "the floor marks; move it onto the marks, then retry docking"
)


class RetryActions(RecordingActions):
    def __init__(self) -> None:
        super().__init__()
        self.retried: list[str] = []

    def retry_docking(self, ride_id: str) -> RideInfo:
        if self.error is not None:
            raise self.error
        self.retried.append(ride_id)
        return RideInfo(id=ride_id, status="docking", pickup="Lab", destination="Radiology",
                        created_at=datetime(2025, 1, 1, tzinfo=UTC))  # fmt: skip


def ride(rid: str, status: str, blocked: str | None, minute: int = 0) -> dict[str, object]:
    return {"type": "ride.updated", "data": {
        "id": rid, "status": status, "pickup": "Lab", "destination": "Radiology",
        "robot_id": "tow-01", "docking_blocked": blocked,
        "created_at": f"2025-01-01T10:{rid}:00Z", "updated_at": f"2025-01-01T11:{minute:02d}:00Z"}}  # fmt: skip


def test_retry_docking_is_offered_only_while_a_docking_waits(server: viser.ViserServer) -> None:
    actions = RetryActions()
    gui = FleetGui(server.gui, actions, is_admin=False)
    view = FleetView()
    view.apply_event(ride("21", "docking", None), now_s=0)
    view.apply_event(ride("22", "towing", None), now_s=0)
    gui.refresh(view, now_s=0.0)
    help_ = gui.rides.docking_help
    assert not help_.folder.visible and help_.retry_button.disabled
    assert help_.retry_selected() == "no docking waits for staff"
    assert actions.retried == []

    view.apply_event(ride("23", "docking", REPORT), now_s=1)
    gui.refresh(view, now_s=1.0)
    assert help_.folder.visible and not help_.retry_button.disabled
    assert help_.choice.options == ("23 · Lab · robot tow-01",)
    assert "29.6 cm to the patient&#x27;s left" in help_.report.content
    assert help_.retry_selected() == "ride 23: the robot measures the chair again"
    assert actions.retried == ["23"]
    assert help_.retry_button.disabled  # one click, one retry

    actions.error = ApiError(409, "ride 23 is docking and robot tow-01 has not reported ...")
    help_.retry_button.disabled = False
    message = help_.retry_selected()
    assert message == (
        "ride 23 not retried: HTTP 409: ride 23 is docking and robot tow-01 has not reported ..."
    )
    assert not help_.retry_button.disabled and "color:red" in help_.result.content

    view.apply_event(ride("23", "towing", None, minute=5), now_s=2)
    gui.refresh(view, now_s=2.0)
    assert help_.retry_button.disabled and help_.choice.options == ("(no docking waits)",)


async def test_the_client_posts_the_retry_with_the_staff_token() -> None:
    seen: list[tuple[str, str]] = []
    refusal = "ride 7 is towing: only a ride whose docking waits for staff can retry docking"

    def handler(request: httpx.Request) -> httpx.Response:
        seen.append((request.url.raw_path.decode(), request.headers["authorization"]))
        if request.url.path.endswith("/7/retry-docking"):
            return httpx.Response(409, json={"detail": refusal, "message": refusal})
        body = {"id": "6", "status": "docking", "pickup": "Lab", "destination": "Radiology",
                "created_at": "2025-01-01T10:00:00Z", "docking_blocked": None}  # fmt: skip
        return httpx.Response(200, json=body)

    client = DispatcherClient("http://dispatcher.test:8000/", token="s3cret",
                              transport=httpx.MockTransport(handler))  # fmt: skip
    assert (await client.retry_docking("6", bearer="s3cret")).status == "docking"
    with pytest.raises(ApiError) as info:
        await client.retry_docking("7", bearer="s3cret")
    assert info.value.reason == f"HTTP 409: {refusal}"
    assert seen == [("/api/v1/rides/6/retry-docking", "Bearer s3cret"),
                    ("/api/v1/rides/7/retry-docking", "Bearer s3cret")]  # fmt: skip
    await client.aclose()
