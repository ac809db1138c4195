"""What a browser's viser WebSocket received, decoded: the scene nodes as the page
knows them (type, visibility, how many points), so browser tests can assert on
the overlays with numbers instead of on pixels.

viser's wire format (``viser.infra._infra._message_producer``): 8 bytes msgpack
length, 8 bytes compressed length, the zstd-compressed msgpack
``{"messages": [...], "binaryBufferLengths": [...]}``, then the raw arrays; an
array in a message is ``{"__binary_index": i, "dtype": "<f4"}``.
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


@dataclass
class SceneWire:
    """Feed it every binary frame the page received (``ws.on("framereceived")``)."""

    nodes: dict[str, WireNode] = field(default_factory=dict)
    frames: int = 0

    def feed(self, payload: bytes | str) -> None:
        if isinstance(payload, str):
            return
        self.frames += 1
        size = int.from_bytes(payload[:8], "little")
        compressed = int.from_bytes(payload[8:16], "little")
        body = zstandard.ZstdDecompressor().decompress(
            payload[16 : 16 + compressed], max_output_size=size
        )
        decoded = msgspec.msgpack.decode(body)
        lengths = list(decoded.get("binaryBufferLengths", []))
        for message in decoded.get("messages", []):
            self._apply(message, lengths)

    def _apply(self, message: dict[str, Any], lengths: list[int]) -> None:
        name, kind = message.get("name"), message.get("type", "")
        if not isinstance(name, str):
            return
        if kind == "RemoveSceneNodeMessage":
            self.nodes.pop(name, None)
        elif kind == "SetSceneNodeVisibilityMessage" and name in self.nodes:
            self.nodes[name].visible = bool(message.get("visible"))
        elif kind == "SceneNodeUpdateMessage" and name in self.nodes:
            points = (message.get("updates") or {}).get("points")
            if points is not None:
                self.nodes[name].points = _vectors(points, lengths)
        elif kind.endswith("Message") and "props" in message:
            points = message["props"].get("points")
            self.nodes[name] = WireNode(kind, points=_vectors(points, lengths) if points else 0)

    def under(self, prefix: str) -> dict[str, WireNode]:
        return {n: node for n, node in self.nodes.items() if n.startswith(prefix)}


def _vectors(array: Any, lengths: list[int]) -> int:
    """How many 3-vectors an array placeholder holds."""
    if not isinstance(array, dict) or "__binary_index" not in array:
        return 0
    itemsize = np.dtype(array["dtype"]).itemsize
    return lengths[array["__binary_index"]] // (3 * itemsize)
