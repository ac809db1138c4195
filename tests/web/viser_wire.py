"""What a browser's viser WebSocket received, decoded: the scene nodes as the page
knows them (type, visibility, how many points, a label's text), so browser tests can assert on
the overlays with numbers instead of on pixels (where their points are, in what
colours).

viser's wire format (``viser.infra._infra._message_producer``): 8 bytes msgpack
length, 8 bytes compressed length, the zstd-compressed msgpack
``{"messages": [...], "binaryBufferLengths": [...]}``, then the raw arrays, each
starting on an 8-byte boundary of the frame; an array in a message is
``{"__binary_index": i, "dtype": "<f4"}``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import msgspec
import numpy as np
import zstandard


@dataclass
class WireNode:
    type: str
    visible: bool = True
    points: int = 0  # 3-vectors in its latest ``points`` array (point clouds, segments x 2)
    xyz: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # those 3-vectors
    rgb: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.uint8))  # per vector
    text: str = ""  # a label's text

    def set(self, props: dict[str, Any], buffers: list[np.ndarray]) -> None:
        if isinstance(text := props.get("text"), str):
            self.text = text
        if (points := _array(props.get("points"), buffers)) is not None:
            self.xyz = points.astype(np.float64).reshape(-1, 3)
            self.points = len(self.xyz)
        if (colors := _array(props.get("colors"), buffers)) is not None:
            self.rgb = colors.astype(np.uint8).reshape(-1, 3)


@dataclass
class SceneWire:
    """Feed it every binary frame the page received (``ws.on("framereceived")``)."""

    nodes: dict[str, WireNode] = field(default_factory=dict)
    frames: int = 0

    def feed(self, payload: bytes | str) -> None:
        if isinstance(payload, str):
            return
        self.frames += 1
        messages, buffers = decode_frame(payload)
        for message in messages:
            self._apply(message, buffers)

    def _apply(self, message: dict[str, Any], buffers: list[np.ndarray]) -> None:
        name, kind = message.get("name"), message.get("type", "")
        if not isinstance(name, str):
            return
        if kind == "RemoveSceneNodeMessage":
            self.nodes.pop(name, None)
        elif kind == "SetSceneNodeVisibilityMessage" and name in self.nodes:
            self.nodes[name].visible = bool(message.get("visible"))
        elif kind == "SceneNodeUpdateMessage" and name in self.nodes:
            self.nodes[name].set(message.get("updates") or {}, buffers)
        elif kind.endswith("Message") and "props" in message:
            self.nodes[name] = WireNode(kind)
            self.nodes[name].set(message["props"], buffers)

    def under(self, prefix: str) -> dict[str, WireNode]:
        return {n: node for n, node in self.nodes.items() if n.startswith(prefix)}


def decode_frame(payload: bytes) -> tuple[list[dict[str, Any]], list[np.ndarray]]:
    """One binary frame's messages and the arrays they refer to."""
    size = int.from_bytes(payload[:8], "little")
    compressed = int.from_bytes(payload[8:16], "little")
    body = zstandard.ZstdDecompressor().decompress(
        payload[16 : 16 + compressed], max_output_size=size
    )
    decoded = msgspec.msgpack.decode(body)
    buffers, at = [], 16 + compressed
    for length in decoded.get("binaryBufferLengths", []):
        at += (8 - at % 8) % 8
        buffers.append(np.frombuffer(payload, np.uint8, count=length, offset=at))
        at += length
    return list(decoded.get("messages", [])), buffers


def gui_labels(messages: list[dict[str, Any]]) -> dict[str, str]:
    """uuid -> label of every GUI element the messages create and do not remove."""
    labels: dict[str, str] = {}
    for message in messages:
        kind, uuid = message.get("type", ""), message.get("uuid")
        if kind == "GuiRemoveMessage":
            labels.pop(uuid, None)
        elif kind.startswith("Gui") and isinstance(message.get("props"), dict):
            label = message["props"].get("label")
            if isinstance(label, str):
                labels[uuid] = label
    return labels


def _array(placeholder: Any, buffers: list[np.ndarray]) -> np.ndarray | None:
    """The array a binary placeholder stands for (None for anything else)."""
    if not isinstance(placeholder, dict) or "__binary_index" not in placeholder:
        return None
    return buffers[placeholder["__binary_index"]].view(np.dtype(placeholder["dtype"]))
