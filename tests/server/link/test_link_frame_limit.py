"""The dispatcher serves the agent link with a 512 KiB frame limit (``ws_max_size``)."""

from __future__ import annotations

import asyncio
import base64
import json
from pathlib import Path

import pytest
from raw_link import recv
from server_kit import DatabaseTarget, running
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from protocol.agent_link import (
    MAX_MESSAGE_BYTES,
    MAX_THUMBNAIL_BYTES,
    MAX_WAYPOINTS,
    Ack,
    Hello,
    Telemetry,
    encode_message,
)
from protocol.hospital_map import HospitalMap

JPEG = base64.b64encode(b"\xff\xd8\xff" + b"\0" * (MAX_THUMBNAIL_BYTES - 3)).decode()
PNG = base64.b64encode(b"\x89PNG\r\n\x1a\n" + b"\0" * (MAX_THUMBNAIL_BYTES - 8)).decode()


def largest_telemetry() -> Telemetry:
    line = [(123.456789, -98.765432)] * MAX_WAYPOINTS
    return Telemetry(
        robot_id="r1",
        waypoints=line,
        virtual_arc=line,
        camera_jpeg_b64=JPEG,
        lane_mask_png_b64=PNG,
    )


def test_the_largest_valid_telemetry_fits_the_frame_limit_with_room() -> None:
    size = len(encode_message(largest_telemetry()))
    assert 2 * MAX_THUMBNAIL_BYTES < size < MAX_MESSAGE_BYTES // 2
    assert MAX_MESSAGE_BYTES == 512 * 1024


async def test_a_frame_over_512_kib_closes_the_link_and_the_largest_telemetry_passes(
    tmp_path: Path, ward: HospitalMap
) -> None:
    database = DatabaseTarget(f"sqlite:///{tmp_path / 'towfleet.db'}")  # the limit is uvicorn's
    async with running(database, ward, agents=("r1",)) as kit:
        url = f"ws://127.0.0.1:{kit.port}/api/v1/agents/r1/link"
        headers = {"Authorization": f"Bearer {kit.tokens['r1']}"}
        async with connect(url, additional_headers=headers, proxy=None) as ws:
            hello = Hello(robot_id="r1", agent_version="test", agent_session="s1")
            await ws.send(encode_message(hello))
            assert isinstance(await recv(ws), Ack)  # a heartbeat may come first
            await ws.send(encode_message(largest_telemetry()))
            live = kit.dispatcher.fleet.live_of("r1")
            await kit.until(lambda: live.extras.get("thumbnail_jpeg_b64") == JPEG)
            huge = json.dumps({"type": "heartbeat", "pad": "x" * MAX_MESSAGE_BYTES})
            await ws.send(huge)
            with pytest.raises(ConnectionClosed) as closed:
                async with asyncio.timeout(5.0):
                    while True:
                        await ws.recv()
        assert closed.value.rcvd is not None and closed.value.rcvd.code == 1009
