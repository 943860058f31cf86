"""A minimal glTF 2.0 writer for merged, textured scenery (DESIGN.md "Building the scene").

Drake's VTK render cost grows with the number of registered geometries, so the
campus writes each area as one glTF file holding a few primitives (one per
material). Textures are PNG files referenced by URI; a material either tiles its
texture (REPEAT sampler, for roads and ground) or clamps it (atlases).

Geometry is given in Drake's z-up world frame and stored y-up, as glTF requires:
Drake rotates glTF files by +90 deg about x on load, so a point (x, y, z) is
written as (x, z, -y).
"""

from __future__ import annotations

import base64
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

_ARRAY_BUFFER = 34962
_ELEMENT_ARRAY_BUFFER = 34963
_FLOAT = 5126
_UNSIGNED_SHORT = 5123
_UNSIGNED_INT = 5125
_REPEAT = 10497
_CLAMP_TO_EDGE = 33071
_LINEAR = 9729


@dataclass(frozen=True)
class Material:
    """A glTF PBR material: a base color texture (URI relative to the .gltf) or a flat color."""

    name: str
    texture_uri: str = ""
    repeat: bool = True
    base_color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    roughness: float = 0.9


@dataclass
class Primitive:
    """One triangle list with one material; arrays are in Drake's z-up frame."""

    material: Material
    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray
    triangles: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        n = len(self.positions)
        for name, arr, width in (("positions", self.positions, 3), ("normals", self.normals, 3),
                                 ("uvs", self.uvs, 2)):
            if arr.shape != (n, width):
                raise ValueError(f"Primitive {self.material.name}: {name} has shape "
                                 f"{arr.shape}, expected ({n}, {width})")
        if self.triangles.ndim != 2 or self.triangles.shape[1] != 3:
            raise ValueError(f"Primitive {self.material.name}: triangles has shape "
                             f"{self.triangles.shape}, expected (M, 3)")
        if len(self.triangles) and (self.triangles.min() < 0 or self.triangles.max() >= n):
            raise ValueError(f"Primitive {self.material.name}: triangle index out of range "
                             f"[0, {n})")


def _to_y_up(v: np.ndarray) -> np.ndarray:
    return np.stack([v[:, 0], v[:, 2], -v[:, 1]], axis=1)


class _Buffer:
    """Accumulates 4-byte aligned binary chunks and their bufferViews/accessors."""

    def __init__(self) -> None:
        self.chunks: list[bytes] = []
        self.size = 0
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def add(self, data: np.ndarray, component: int, kind: str, target: int,
            with_bounds: bool) -> int:
        raw = np.ascontiguousarray(data).tobytes()
        self.views.append({"buffer": 0, "byteOffset": self.size, "byteLength": len(raw),
                           "target": target})
        pad = (-len(raw)) % 4
        self.chunks.append(raw + b"\0" * pad)
        self.size += len(raw) + pad
        count = int(data.size) if kind == "SCALAR" else int(data.shape[0])
        acc = {"bufferView": len(self.views) - 1, "componentType": component,
               "count": count, "type": kind}
        if with_bounds:
            acc["min"] = [float(x) for x in data.min(axis=0)]
            acc["max"] = [float(x) for x in data.max(axis=0)]
        self.accessors.append(acc)
        return len(self.accessors) - 1


def write_gltf(path: str | Path, primitives: list[Primitive], *, embed: bool = False) -> None:
    """Write ``primitives`` as one mesh in a glTF 2.0 file at ``path``.

    ``embed`` stores the binary buffer as a base64 data URI; otherwise it goes
    to ``<stem>.bin`` beside the file. Output bytes depend only on the inputs.
    """
    path = Path(path)
    buf = _Buffer()
    materials: list[dict] = []
    textures: list[dict] = []
    images: list[dict] = []
    # No mipmaps: on Mesa (llvmpipe) a mipmapped tiled ground plane took 43 ms
    # per 320x240 frame against 5 ms with plain linear filtering.
    samplers = [
        {"magFilter": _LINEAR, "minFilter": _LINEAR, "wrapS": _REPEAT, "wrapT": _REPEAT},
        {"magFilter": _LINEAR, "minFilter": _LINEAR,
         "wrapS": _CLAMP_TO_EDGE, "wrapT": _CLAMP_TO_EDGE},
    ]
    mat_index: dict[Material, int] = {}
    image_index: dict[str, int] = {}
    gl_prims = []
    for prim in primitives:
        if len(prim.triangles) == 0:
            continue
        m = prim.material
        if m not in mat_index:
            pbr: dict = {"baseColorFactor": [float(c) for c in m.base_color],
                         "metallicFactor": 0.0, "roughnessFactor": float(m.roughness)}
            if m.texture_uri:
                if m.texture_uri not in image_index:
                    image_index[m.texture_uri] = len(images)
                    images.append({"uri": m.texture_uri})
                textures.append({"sampler": 0 if m.repeat else 1,
                                 "source": image_index[m.texture_uri]})
                pbr["baseColorTexture"] = {"index": len(textures) - 1}
            mat_index[m] = len(materials)
            materials.append({"name": m.name, "pbrMetallicRoughness": pbr})
        pos = _to_y_up(prim.positions).astype(np.float32)
        nrm = _to_y_up(prim.normals).astype(np.float32)
        uv = np.asarray(prim.uvs, dtype=np.float32)
        small = len(pos) < 65536
        idx = prim.triangles.astype(np.uint16 if small else np.uint32).reshape(-1)
        attrs = {
            "POSITION": buf.add(pos, _FLOAT, "VEC3", _ARRAY_BUFFER, True),
            "NORMAL": buf.add(nrm, _FLOAT, "VEC3", _ARRAY_BUFFER, False),
            "TEXCOORD_0": buf.add(uv, _FLOAT, "VEC2", _ARRAY_BUFFER, False),
        }
        ind = buf.add(idx, _UNSIGNED_SHORT if small else _UNSIGNED_INT, "SCALAR",
                      _ELEMENT_ARRAY_BUFFER, False)
        gl_prims.append({"attributes": attrs, "indices": ind, "material": mat_index[m],
                         "mode": 4})
    if not gl_prims:
        raise ValueError(f"{path}: no non-empty primitives to write")
    blob = b"".join(buf.chunks)
    if embed:
        uri = "data:application/octet-stream;base64," + base64.b64encode(blob).decode("ascii")
    else:
        uri = path.with_suffix(".bin").name
        path.with_suffix(".bin").write_bytes(blob)
    doc = {
        "asset": {"version": "2.0", "generator": "beobot_drake.world.gltf_writer"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": path.stem}],
        "meshes": [{"name": path.stem, "primitives": gl_prims}],
        "materials": materials,
        "buffers": [{"byteLength": len(blob), "uri": uri}],
        "bufferViews": buf.views,
        "accessors": buf.accessors,
    }
    if textures:
        doc["textures"] = textures
        doc["images"] = images
        doc["samplers"] = samplers
    path.write_text(json.dumps(doc, sort_keys=True, separators=(",", ":")) + "\n")
