"""Uniform-grid spatial index over the campus footprints (DESIGN.md "Plant and sensors", "Speed").

The LRF ray cast (§3.2.2, 30 m range) and the collision attribution read only
the footprints near the robot. Each footprint is listed in every grid cell its
bounding box touches (a CSR layout: one contiguous id run per cell); a query
gathers one slice per grid row, then keeps the footprints that truly intersect
the query disk and, when ``z`` is given, whose vertical extent contains ``z``
(the LRF is a plane 0.60 m up, §4).
"""

from __future__ import annotations

import numpy as np


def _csr(lo: np.ndarray, hi: np.ndarray, origin: np.ndarray, cell: float, nx: int,
         ny: int) -> tuple[np.ndarray, np.ndarray]:
    """(cell start offsets (nx*ny + 1,), footprint ids) for AABBs ``lo``-``hi`` (K, 2)."""
    i0 = np.clip(np.floor((lo - origin) / cell).astype(int), 0, [nx - 1, ny - 1])
    i1 = np.clip(np.floor((hi - origin) / cell).astype(int), 0, [nx - 1, ny - 1])
    cells, ids = [], []
    for k in range(len(lo)):
        gx, gy = np.meshgrid(np.arange(i0[k, 0], i1[k, 0] + 1), np.arange(i0[k, 1], i1[k, 1] + 1))
        c = (gy * nx + gx).ravel()
        cells.append(c)
        ids.append(np.full(len(c), k))
    cells_a = np.concatenate(cells) if cells else np.zeros(0, int)
    ids_a = np.concatenate(ids) if ids else np.zeros(0, int)
    order = np.argsort(cells_a, kind="stable")
    start = np.searchsorted(cells_a[order], np.arange(nx * ny + 1))
    return start, ids_a[order]


class FootprintIndex:
    """Index of boxes (N, 7) [cx, cy, yaw, hx, hy, z_min, z_max] and circles (M, 5)
    [cx, cy, r, z_min, z_max]."""

    def __init__(self, boxes: np.ndarray, circles: np.ndarray, cell: float = 10.0) -> None:
        self.boxes = np.asarray(boxes, dtype=float).reshape(-1, 7)
        self.circles = np.asarray(circles, dtype=float).reshape(-1, 5)
        self.cell = float(cell)
        b, c = self.boxes, self.circles
        ac, as_ = np.abs(np.cos(b[:, 2])), np.abs(np.sin(b[:, 2]))
        ext = np.column_stack([ac * b[:, 3] + as_ * b[:, 4], as_ * b[:, 3] + ac * b[:, 4]])
        b_lo, b_hi = b[:, :2] - ext, b[:, :2] + ext
        c_lo, c_hi = c[:, :2] - c[:, 2:3], c[:, :2] + c[:, 2:3]
        all_lo, all_hi = np.vstack([b_lo, c_lo]), np.vstack([b_hi, c_hi])
        lo = all_lo.min(axis=0) if len(all_lo) else np.zeros(2)
        hi = all_hi.max(axis=0) if len(all_hi) else np.zeros(2)
        self.origin = lo
        self.nx = int(np.floor((hi[0] - lo[0]) / cell)) + 1
        self.ny = int(np.floor((hi[1] - lo[1]) / cell)) + 1
        self._box_start, self._box_ids = _csr(b_lo, b_hi, lo, cell, self.nx, self.ny)
        self._circ_start, self._circ_ids = _csr(c_lo, c_hi, lo, cell, self.nx, self.ny)
        self._cos, self._sin = np.cos(b[:, 2]), np.sin(b[:, 2])

    @staticmethod
    def from_campus(campus, cell: float = 10.0) -> FootprintIndex:
        """Index a ``Campus``'s footprints (in ``Campus.footprints`` order)."""
        boxes, circles = campus.footprint_arrays()
        return FootprintIndex(boxes, circles, cell)

    def _candidates(self, start: np.ndarray, ids: np.ndarray, n: int, x: float, y: float,
                    radius: float) -> np.ndarray:
        ix0, iy0 = np.floor((np.array([x, y]) - radius - self.origin) / self.cell).astype(int)
        ix1, iy1 = np.floor((np.array([x, y]) + radius - self.origin) / self.cell).astype(int)
        ix0, iy0 = max(ix0, 0), max(iy0, 0)
        ix1, iy1 = min(ix1, self.nx - 1), min(iy1, self.ny - 1)
        if ix0 > ix1 or iy0 > iy1 or n == 0:
            return np.zeros(0, int)
        runs = [ids[start[r * self.nx + ix0]:start[r * self.nx + ix1 + 1]]
                for r in range(iy0, iy1 + 1)]
        mark = np.zeros(n, bool)
        mark[np.concatenate(runs)] = True
        return np.flatnonzero(mark)

    def query_ids(self, x: float, y: float, radius: float,
                  z: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Indices into ``boxes`` and ``circles`` of footprints meeting the disk (and height z)."""
        bi = self._candidates(self._box_start, self._box_ids, len(self.boxes), x, y, radius)
        ci = self._candidates(self._circ_start, self._circ_ids, len(self.circles), x, y, radius)
        b = self.boxes[bi]
        dx, dy = x - b[:, 0], y - b[:, 1]
        c, s = self._cos[bi], self._sin[bi]
        ex = np.maximum(np.abs(c * dx + s * dy) - b[:, 3], 0.0)
        ey = np.maximum(np.abs(-s * dx + c * dy) - b[:, 4], 0.0)
        keep_b = ex * ex + ey * ey <= radius * radius
        cc = self.circles[ci]
        keep_c = np.hypot(x - cc[:, 0], y - cc[:, 1]) <= radius + cc[:, 2]
        if z is not None:
            keep_b &= (b[:, 5] <= z) & (z <= b[:, 6])
            keep_c &= (cc[:, 3] <= z) & (z <= cc[:, 4])
        return bi[keep_b], ci[keep_c]

    def query(self, x: float, y: float, radius: float,
              z: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(boxes (M, 5) [cx, cy, yaw, hx, hy], circles (K, 3) [cx, cy, r]) near (x, y)."""
        bi, ci = self.query_ids(x, y, radius, z)
        return self.boxes[bi, :5], self.circles[ci, :3]
