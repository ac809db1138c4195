"""Read back the GLB files the dashboard sends (``web.glb``): the chunks, the JSON and
the arrays its accessors point at, decoded independently of the writer so tests
can check a scene node's geometry and colours with numbers."""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

COMPONENTS = {5121: "<u1", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}


@dataclass(frozen=True)
class GlbMesh:
    vertices: np.ndarray  # (V, 3)
    faces: np.ndarray  # (F, 3)
    rgb: np.ndarray  # (V, 3) sRGB 0..255 (from the linear COLOR_0)
    gltf: dict[str, Any]

    def where(self, rgb: tuple[int, int, int]) -> np.ndarray:
        """The vertices drawn in this colour (to within rounding)."""
        return self.vertices[np.all(np.abs(self.rgb - np.asarray(rgb)) <= 1, axis=1)]


def _linear_to_srgb(c: np.ndarray) -> np.ndarray:
    return 255.0 * np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


@dataclass(frozen=True)
class GlbFile:
    gltf: dict[str, Any]
    binary: bytes

    def view(self, index: int) -> bytes:
        """The bytes of one buffer view (an image's JPEG, say)."""
        view = self.gltf["bufferViews"][index]
        start = view.get("byteOffset", 0)
        return self.binary[start : start + view["byteLength"]]

    def accessor(self, index: int) -> np.ndarray:
        acc = self.gltf["accessors"][index]
        view = self.gltf["bufferViews"][acc["bufferView"]]
        width = WIDTH[acc["type"]]
        array = np.frombuffer(
            self.binary,
            dtype=COMPONENTS[acc["componentType"]],
            count=acc["count"] * width,
            offset=view.get("byteOffset", 0) + acc.get("byteOffset", 0),
        )
        return array.reshape(-1, width) if width > 1 else array


def read_glb_file(data: bytes) -> GlbFile:
    """The JSON and the binary chunk of a GLB 2.0 file, its header checked."""
    magic, version, length = struct.unpack_from("<III", data, 0)
    assert (magic, version, length) == (0x46546C67, 2, len(data)), "not a GLB 2.0 file"
    json_len, json_type = struct.unpack_from("<II", data, 12)
    assert json_type == 0x4E4F534A
    gltf = json.loads(data[20 : 20 + json_len])
    bin_len, bin_type = struct.unpack_from("<II", data, 20 + json_len)
    assert bin_type == 0x004E4942
    return GlbFile(gltf, data[28 + json_len : 28 + json_len + bin_len])


def read_glb(data: bytes) -> GlbMesh:
    """A vertex-coloured mesh's vertices, faces and sRGB colours."""
    glb = read_glb_file(data)
    gltf, accessor = glb.gltf, glb.accessor
    (primitive,) = gltf["meshes"][0]["primitives"]
    colours = accessor(primitive["attributes"]["COLOR_0"]).astype(np.float64)
    return GlbMesh(
        vertices=accessor(primitive["attributes"]["POSITION"]).astype(np.float64),
        faces=accessor(primitive["indices"]).reshape(-1, 3).astype(np.int64),
        rgb=np.round(_linear_to_srgb(colours[:, :3])),
        gltf=gltf,
    )
