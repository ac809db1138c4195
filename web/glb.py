"""A vertex-coloured triangle mesh as binary glTF (GLB 2.0), for ``scene.add_glb``.

viser's ``add_mesh_simple`` takes one colour per mesh; a GLB carries one per
vertex, so a robot of many coloured parts is one node and one draw call. The
file holds one mesh of one primitive: indices, ``POSITION`` and ``COLOR_0``,
no normals (three.js then shades it flat, as viser's boxes are), and a plain
material (not metallic, fully rough: viser's own standard material).

glTF vertex colours are linear; three.js renders in sRGB, so the sRGB colours
of the parts are linearised here (IEC 61966-2-1) and arrive on screen as given.

``image_quad_glb`` is the floor: one textured rectangle in an unlit, opaque
material (viser's own image node is alpha-blended and double-sided, which software
WebGL pays for on every floor pixel) sampled without mipmaps (see web/scene.py).
Its JPEG is sRGB too and three.js decodes it as such, so it also shows as drawn.
"""

from __future__ import annotations

import json
import struct
from typing import Any

import numpy as np

from web.meshes import ColouredMesh

GLB_MAGIC = 0x46546C67  # "glTF"
CHUNK_JSON = 0x4E4F534A  # "JSON"
CHUNK_BIN = 0x004E4942  # "BIN\0"
FLOAT, UNSIGNED_SHORT, UNSIGNED_INT = 5126, 5123, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
LINEAR, LINEAR_MIPMAP_NEAREST, CLAMP = 9729, 9985, 33071  # sampler filters, wrap


def srgb_to_linear(rgb: np.ndarray) -> np.ndarray:
    """c_lin = c / 12.92 for c <= 0.04045, else ((c + 0.055) / 1.055)^2.4; c = rgb / 255."""
    c = np.asarray(rgb, dtype=np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _padded(data: bytes, fill: bytes) -> bytes:
    return data + fill * (-len(data) % 4)


def _packed(arrays: list[tuple[bytes, int | None]]) -> tuple[bytes, list[dict[str, int]]]:
    """The binary chunk of these arrays, each 4-byte aligned, and their buffer views."""
    views, binary = [], b""
    for data, target in arrays:
        view = {"buffer": 0, "byteOffset": len(binary), "byteLength": len(data)}
        if target is not None:  # an image's view has no GPU buffer target
            view["target"] = target
        views.append(view)
        binary += _padded(data, b"\0")
    return binary, views


def _file(gltf: dict[str, Any], binary: bytes) -> bytes:
    """GLB: a 12-byte header, then the JSON chunk and the BIN chunk."""
    gltf = {"asset": {"version": "2.0", "generator": "towfleet web.glb"}, "scene": 0, **gltf}
    gltf["buffers"] = [{"byteLength": len(binary)}]
    text = _padded(json.dumps(gltf, separators=(",", ":")).encode(), b" ")
    chunks = struct.pack("<II", len(text), CHUNK_JSON) + text
    chunks += struct.pack("<II", len(binary), CHUNK_BIN) + binary
    return struct.pack("<III", GLB_MAGIC, 2, 12 + len(chunks)) + chunks


def glb_bytes(mesh: ColouredMesh) -> bytes:
    """The GLB file of ``mesh``: 16-bit indices while the vertices allow it."""
    index_type = "<u2" if len(mesh.vertices_m) < 2**16 else "<u4"
    binary, views = _packed(
        [
            (np.ascontiguousarray(mesh.faces, dtype=index_type).tobytes(), ELEMENT_ARRAY_BUFFER),
            (np.ascontiguousarray(mesh.vertices_m, dtype="<f4").tobytes(), ARRAY_BUFFER),
            (srgb_to_linear(mesh.rgb).astype("<f4").tobytes(), ARRAY_BUFFER),
        ]
    )
    v = mesh.vertices_m
    accessors = [
        {
            "bufferView": 0,
            "componentType": UNSIGNED_SHORT if index_type == "<u2" else UNSIGNED_INT,
            "count": int(mesh.faces.size),
            "type": "SCALAR",
        },
        {
            "bufferView": 1,
            "componentType": FLOAT,
            "count": len(v),
            "type": "VEC3",
            "min": [float(x) for x in v.min(axis=0)],
            "max": [float(x) for x in v.max(axis=0)],
        },
        {"bufferView": 2, "componentType": FLOAT, "count": len(v), "type": "VEC3"},
    ]
    primitive = {"attributes": {"POSITION": 1, "COLOR_0": 2}, "indices": 0, "material": 0}
    gltf = {
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{**primitive, "mode": 4}]}],  # triangles
        "materials": [{"pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 1.0}}],
        "bufferViews": views,
        "accessors": accessors,
    }
    return _file(gltf, binary)


def image_quad_glb(jpeg: bytes, size_m: tuple[float, float], *, min_filter: int = LINEAR) -> bytes:
    """A flat rectangle (0, 0)-(w, h) at z = 0 facing +z, showing a JPEG image whose
    pixel row 0 runs along y = 0 (glTF's texture coordinate (0, 0) is the image's
    first pixel), in an unlit (KHR_materials_unlit), opaque, one-sided material."""
    w, h = size_m
    binary, views = _packed(
        [
            (np.array([0, 1, 2, 0, 2, 3], "<u2").tobytes(), ELEMENT_ARRAY_BUFFER),
            (np.array([[0, 0, 0], [w, 0, 0], [w, h, 0], [0, h, 0]], "<f4").tobytes(), ARRAY_BUFFER),
            (np.array([[0, 0], [1, 0], [1, 1], [0, 1]], "<f4").tobytes(), ARRAY_BUFFER),
            (jpeg, None),
        ]
    )
    accessors = [
        {"bufferView": 0, "componentType": UNSIGNED_SHORT, "count": 6, "type": "SCALAR"},
        {
            "bufferView": 1,
            "componentType": FLOAT,
            "count": 4,
            "type": "VEC3",
            "min": [0.0, 0.0, 0.0],
            "max": [float(w), float(h), 0.0],
        },
        {"bufferView": 2, "componentType": FLOAT, "count": 4, "type": "VEC2"},
    ]
    material = {
        "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}},
        "extensions": {"KHR_materials_unlit": {}},
    }
    primitive = {"attributes": {"POSITION": 1, "TEXCOORD_0": 2}, "indices": 0, "material": 0}
    gltf = {
        "extensionsUsed": ["KHR_materials_unlit"],
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{**primitive, "mode": 4}]}],
        "materials": [material],
        "textures": [{"sampler": 0, "source": 0}],
        "samplers": [
            {"magFilter": LINEAR, "minFilter": min_filter, "wrapS": CLAMP, "wrapT": CLAMP}
        ],
        "images": [{"bufferView": 3, "mimeType": "image/jpeg"}],
        "bufferViews": views,
        "accessors": accessors,
    }
    return _file(gltf, binary)
