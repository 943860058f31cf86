"""Triangle accumulators for merged scenery meshes (DESIGN.md "Building the scene").

A ``MeshBuffer`` collects boxes, prisms, cylinders, cones, spheres and flat
polygons for one material; ``to_primitive`` hands the merged arrays to the glTF
writer. Coordinates are Drake's z-up world frame. Texture coordinates follow
glTF (u right, v down from the image's top-left), so an atlas region is given
as a pixel rectangle divided by the atlas size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beobot_drake.world.gltf_writer import Material, Primitive

_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class UvRect:
    """A texture region (u0, v0) top-left to (u1, v1) bottom-right; a point gives a flat color."""

    u0: float
    v0: float
    u1: float
    v1: float

    @staticmethod
    def point(u: float, v: float) -> UvRect:
        return UvRect(u, v, u, v)

    def corners(self) -> np.ndarray:
        """UVs of a quad's (bottom-left, bottom-right, top-right, top-left) as seen from outside."""
        return np.array([[self.u0, self.v1], [self.u1, self.v1],
                         [self.u1, self.v0], [self.u0, self.v0]])


class MeshBuffer:
    """Accumulates triangles for one material."""

    def __init__(self) -> None:
        self._pos: list[np.ndarray] = []
        self._nrm: list[np.ndarray] = []
        self._uv: list[np.ndarray] = []
        self._tri: list[np.ndarray] = []
        self._count = 0

    @property
    def num_vertices(self) -> int:
        return self._count

    def add(self, positions: np.ndarray, normals: np.ndarray, uvs: np.ndarray,
            triangles: np.ndarray) -> None:
        """Append raw vertex arrays; ``triangles`` index into this call's vertices."""
        positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        self._pos.append(positions)
        self._nrm.append(np.asarray(normals, dtype=float).reshape(-1, 3))
        self._uv.append(np.asarray(uvs, dtype=float).reshape(-1, 2))
        self._tri.append(np.asarray(triangles, dtype=np.int64).reshape(-1, 3) + self._count)
        self._count += len(positions)

    def add_quad(self, corners: np.ndarray, uvs: np.ndarray) -> None:
        """A planar quad; ``corners`` (4, 3) counter-clockwise seen from the lit side."""
        corners = np.asarray(corners, dtype=float)
        n = np.cross(corners[1] - corners[0], corners[2] - corners[0])
        n = n / np.linalg.norm(n)
        self.add(corners, np.tile(n, (4, 1)), uvs, [[0, 1, 2], [0, 2, 3]])

    def add_polygon(self, xy: np.ndarray, z: float, tile: float,
                    uv_offset: tuple[float, float] = (0.0, 0.0)) -> None:
        """A convex polygon facing up, with world-planar UVs repeating every ``tile`` metres.

        World-planar UVs make overlapping or adjacent pieces of one surface
        continue seamlessly.
        """
        xy = np.asarray(xy, dtype=float)
        n = len(xy)
        area2 = np.sum(xy[:, 0] * np.roll(xy[:, 1], -1) - np.roll(xy[:, 0], -1) * xy[:, 1])
        if area2 < 0:
            xy = xy[::-1]
        pos = np.column_stack([xy, np.full(n, z)])
        uv = np.column_stack([xy[:, 0] / tile + uv_offset[0], -xy[:, 1] / tile + uv_offset[1]])
        tris = np.column_stack([np.zeros(n - 2, int), np.arange(1, n - 1), np.arange(2, n)])
        self.add(pos, np.tile(_UP, (n, 1)), uv, tris)

    def add_prism(self, xy: np.ndarray, z0: float, z1: float, side_uv: UvRect,
                  top_uv: UvRect, side_uvs: list[UvRect] | None = None) -> None:
        """A vertical prism over a convex polygon ``xy`` (counter-clockwise), no bottom face.

        ``side_uvs`` gives one region per side (side i runs from vertex i to
        i+1); otherwise every side uses ``side_uv``. ``top_uv`` is stretched
        over the polygon's bounding box.
        """
        xy = np.asarray(xy, dtype=float)
        n = len(xy)
        for i in range(n):
            a, b = xy[i], xy[(i + 1) % n]
            quad = np.array([[a[0], a[1], z0], [b[0], b[1], z0], [b[0], b[1], z1],
                             [a[0], a[1], z1]])
            rect = side_uvs[i] if side_uvs is not None else side_uv
            self.add_quad(quad, rect.corners())
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        span = np.where(hi - lo > 1e-9, hi - lo, 1.0)
        f = (xy - lo) / span
        uv = np.column_stack([top_uv.u0 + f[:, 0] * (top_uv.u1 - top_uv.u0),
                              top_uv.v1 - f[:, 1] * (top_uv.v1 - top_uv.v0)])
        tris = np.column_stack([np.zeros(n - 2, int), np.arange(1, n - 1), np.arange(2, n)])
        self.add(np.column_stack([xy, np.full(n, z1)]), np.tile(_UP, (n, 1)), uv, tris)

    def add_box(self, cx: float, cy: float, yaw: float, hx: float, hy: float, z0: float,
                z1: float, side_uv: UvRect, top_uv: UvRect | None = None,
                side_uvs: list[UvRect] | None = None) -> None:
        """An oriented box standing on ``z0``; sides ordered -y, +x, +y, -x in the box frame."""
        self.add_prism(box_corners(cx, cy, yaw, hx, hy), z0, z1, side_uv,
                       top_uv if top_uv is not None else side_uv, side_uvs)

    def add_cylinder(self, cx: float, cy: float, r: float, z0: float, z1: float, uv: UvRect,
                     sides: int = 8, r_top: float | None = None, cap: bool = True) -> None:
        """A smooth-shaded vertical cylinder (or frustum when ``r_top`` differs), top capped."""
        r_top = r if r_top is None else r_top
        ang = np.arange(sides + 1) * (2 * np.pi / sides)
        c, s = np.cos(ang), np.sin(ang)
        bottom = np.column_stack([cx + r * c, cy + r * s, np.full(sides + 1, z0)])
        top = np.column_stack([cx + r_top * c, cy + r_top * s, np.full(sides + 1, z1)])
        slope = (r - r_top) / max(z1 - z0, 1e-9)
        nrm = np.column_stack([c, s, np.full(sides + 1, slope)])
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        u = uv.u0 + (uv.u1 - uv.u0) * ang / (2 * np.pi)
        uvs = np.concatenate([np.column_stack([u, np.full(sides + 1, uv.v1)]),
                              np.column_stack([u, np.full(sides + 1, uv.v0)])])
        i = np.arange(sides)
        j = sides + 1
        tris = np.concatenate([np.column_stack([i, i + 1, j + i + 1]),
                               np.column_stack([i, j + i + 1, j + i])])
        self.add(np.concatenate([bottom, top]), np.concatenate([nrm, nrm]), uvs, tris)
        if cap and r_top > 0:
            ring = top[:-1]
            cap_tris = np.column_stack([np.zeros(sides - 2, int), np.arange(1, sides - 1),
                                        np.arange(2, sides)])
            self.add(ring, np.tile(_UP, (sides, 1)),
                     np.tile([uv.u0, uv.v0], (sides, 1)), cap_tris)

    def add_ellipsoid(self, cx: float, cy: float, cz: float, rx: float, ry: float, rz: float,
                      uv: UvRect, rings: int = 5, sectors: int = 8) -> None:
        """A smooth latitude-longitude ellipsoid (tree canopies, fountain tops)."""
        th = np.linspace(0.0, np.pi, rings + 1)
        ph = np.linspace(0.0, 2 * np.pi, sectors + 1)
        T, P = np.meshgrid(th, ph, indexing="ij")
        ux, uy, uz = np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)
        pos = np.column_stack([cx + rx * ux.ravel(), cy + ry * uy.ravel(), cz + rz * uz.ravel()])
        nrm = np.column_stack([ux.ravel() / rx, uy.ravel() / ry, uz.ravel() / rz])
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        uvs = np.column_stack([uv.u0 + (uv.u1 - uv.u0) * (P / (2 * np.pi)).ravel(),
                               uv.v0 + (uv.v1 - uv.v0) * (T / np.pi).ravel()])
        a = (np.arange(rings)[:, None] * (sectors + 1) + np.arange(sectors)[None, :]).ravel()
        b = a + sectors + 1
        tris = np.concatenate([np.column_stack([a, b, b + 1]), np.column_stack([a, b + 1, a + 1])])
        self.add(pos, nrm, uvs, tris)

    def to_primitive(self, material: Material) -> Primitive:
        if not self._pos:
            empty = np.zeros((0, 3))
            return Primitive(material, empty, empty, np.zeros((0, 2)),
                             np.zeros((0, 3), dtype=np.int64))
        return Primitive(material, np.concatenate(self._pos), np.concatenate(self._nrm),
                         np.concatenate(self._uv), np.concatenate(self._tri))


def box_corners(cx: float, cy: float, yaw: float, hx: float, hy: float) -> np.ndarray:
    """Corners (4, 2) of an oriented rectangle, counter-clockwise from (-hx, -hy)."""
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return local @ np.array([[c, s], [-s, c]]) + np.array([cx, cy])
