"""robot.telemetry payloads carry the camera images only when asked to."""

from __future__ import annotations

from server.services.views import LiveRobot


def test_images_are_left_out_of_state_telemetry_but_the_rest_stays() -> None:
    live = LiveRobot("tow-01", pose=(1.0, 2.0, 0.5), mode="standalone")
    live.extras = {
        "waypoints": [[1.0, 2.0], [1.5, 2.0]],
        "arc": None,
        "thumbnail_jpeg_b64": "/9j/AAAA",
        "mask_png_b64": "iVBORw0K",
    }
    full = live.telemetry_data()
    assert (full["thumbnail_jpeg_b64"], full["mask_png_b64"]) == ("/9j/AAAA", "iVBORw0K")
    assert "arc" not in full  # None extras are never sent
    lean = live.telemetry_data(images=False)
    assert "thumbnail_jpeg_b64" not in lean and "mask_png_b64" not in lean
    assert lean["waypoints"] == [[1.0, 2.0], [1.5, 2.0]]
    assert lean["pose"] == {"x": 1.0, "y": 2.0, "yaw_rad": 0.5}
    assert {k: v for k, v in full.items() if k not in lean} == {
        "thumbnail_jpeg_b64": "/9j/AAAA",
        "mask_png_b64": "iVBORw0K",
    }
