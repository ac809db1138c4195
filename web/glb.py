"""A vertex-coloured triangle mesh as binary glTF (GLB 2.0), for ``scene.add_glb``.

viser's ``add_mesh_simple`` takes one colour per mesh; a GLB carries one per
vertex, so a robot of many coloured parts is one node and one draw call. The
file holds one mesh of one primitive: indices, ``POSITION`` and ``COLOR_0``,
no normals (three.js then shades it flat, as viser's boxes are), and a plain
material (not metallic, fully rough: viser's own standard material).

glTF vertex colours are linear; three.js renders in sRGB, so the sRGB colours
of the parts are linearised here (IEC 61966-2-1) and arrive on screen as given.
"""

from __future__ import annotations

import json
import struct

import numpy as np

from web.meshes import ColouredMesh

GLB_MAGIC = 0x46546C67  # "glTF"
CHUNK_JSON = 0x4E4F534A  # "JSON"
CHUNK_BIN = 0x004E4942  # "BIN\0"
FLOAT, UNSIGNED_SHORT, UNSIGNED_INT = 5126, 5123, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963


def srgb_to_linear(rgb: np.ndarray) -> np.ndarray:
    """c_lin = c / 12.92 for c <= 0.04045, else ((c + 0.055) / 1.055)^2.4; c = rgb / 255."""
    c = np.asarray(rgb, dtype=np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _padded(data: bytes, fill: bytes) -> bytes:
    return data + fill * (-len(data) % 4)


def glb_bytes(mesh: ColouredMesh) -> bytes:
    """The GLB file of ``mesh``: 16-bit indices while the vertices allow it."""
    index_type = "<u2" if len(mesh.vertices_m) < 2**16 else "<u4"
    arrays = [
        (np.ascontiguousarray(mesh.faces, dtype=index_type).tobytes(), ELEMENT_ARRAY_BUFFER),
        (np.ascontiguousarray(mesh.vertices_m, dtype="<f4").tobytes(), ARRAY_BUFFER),
        (srgb_to_linear(mesh.rgb).astype("<f4").tobytes(), ARRAY_BUFFER),
    ]
    views, binary = [], b""
    for data, target in arrays:
        views.append({"buffer": 0, "byteOffset": len(binary), "byteLength": len(data)})
        views[-1]["target"] = target
        binary += _padded(data, b"\0")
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
    gltf = {
        "asset": {"version": "2.0", "generator": "towfleet web.glb"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [
            {
                "primitives": [
                    {
                        "attributes": {"POSITION": 1, "COLOR_0": 2},
                        "indices": 0,
                        "material": 0,
                        "mode": 4,  # triangles
                    }
                ]
            }
        ],
        "materials": [{"pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 1.0}}],
        "buffers": [{"byteLength": len(binary)}],
        "bufferViews": views,
        "accessors": accessors,
    }
    text = _padded(json.dumps(gltf, separators=(",", ":")).encode(), b" ")
    chunks = struct.pack("<II", len(text), CHUNK_JSON) + text
    chunks += struct.pack("<II", len(binary), CHUNK_BIN) + binary
    return struct.pack("<III", GLB_MAGIC, 2, 12 + len(chunks)) + chunks
