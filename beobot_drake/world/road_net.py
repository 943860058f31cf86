"""The road network the crowd walks and drives on: polylines as straight segments.

Each segment knows its continuations past either end (the next segment of its
polyline, a closed loop's start, or any segment of another road that meets it
there), so a walker or cart reaching an end takes one of them at random. The
disk queries (road length within a radius, a uniform point in a ring) serve
the crowd's spawning. Pure numpy.
"""

from __future__ import annotations

import math

import numpy as np


def as_roads(roads: list[tuple[np.ndarray, float]],
             edge_margin_m: float) -> list[tuple[np.ndarray, float]]:
    """``roads`` as (points (N, 2) float, width) pairs, each checked; raise ``ValueError``.

    A road must be wider than twice ``edge_margin_m`` (the strip people keep
    clear of each edge).
    """
    out = []
    for i, item in enumerate(roads):
        try:
            pts, width = item
        except (TypeError, ValueError):
            raise ValueError(f"roads[{i}] = {item!r}: expected (points (N, 2), width)") from None
        pts = np.asarray(pts, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2 or not np.all(np.isfinite(pts)):
            raise ValueError(f"roads[{i}] points: expected finite (N >= 2, 2), got shape "
                             f"{pts.shape}")
        if not (float(width) > 2.0 * edge_margin_m and math.isfinite(float(width))):
            raise ValueError(f"roads[{i}] width = {width!r}: must be > {2 * edge_margin_m} m")
        out.append((pts, float(width)))
    if not out:
        raise ValueError("roads: need at least one road polyline")
    return out


class RoadNet:
    """Road polylines as straight segments, with continuations at polyline ends.

    ``roads`` come checked from ``as_roads``; ``usable`` is each segment's half
    width less ``edge_margin_m``, the lateral room a walker has.
    """

    def __init__(self, roads: list[tuple[np.ndarray, float]], edge_margin_m: float) -> None:
        a, b, w, first, last = [], [], [], [], []
        for pts, width in roads:
            first.append(len(a))
            for p, q in zip(pts[:-1], pts[1:], strict=True):
                if np.hypot(*(q - p)) > 1e-9:
                    a.append(p)
                    b.append(q)
                    w.append(width)
            last.append(len(a) - 1)
            if last[-1] < first[-1]:
                raise ValueError(f"roads[{len(first) - 1}]: all points coincide")
        self.a = np.array(a)
        self.d = np.array(b) - self.a
        self.length = np.hypot(self.d[:, 0], self.d[:, 1])
        self.t = self.d / self.length[:, None]
        self.n = np.stack([-self.t[:, 1], self.t[:, 0]], axis=1)
        self.width = np.array(w)
        self.usable = 0.5 * self.width - edge_margin_m
        self._link(first, last)

    def _link(self, first: list[int], last: list[int]) -> None:
        """``cont[2 s + end]``: (segment, dir) pairs to go on with past that end of ``s``."""
        n_seg = len(self.a)
        cont: list[list[tuple[int, int]]] = [[] for _ in range(2 * n_seg)]
        for s in range(n_seg):
            cont[2 * s + 1].append((s + 1, 1))
            cont[2 * s].append((s - 1, -1))
        owner = np.zeros(n_seg, dtype=int)
        for k, (f, la) in enumerate(zip(first, last, strict=True)):
            owner[f:la + 1] = k
            cont[2 * la + 1].clear()
            cont[2 * f].clear()
        for k, (f, la) in enumerate(zip(first, last, strict=True)):
            closed = np.allclose(self.a[f], self.a[la] + self.d[la])
            for end_seg, end, q in ((la, 1, self.a[la] + self.d[la]), (f, 0, self.a[f])):
                if closed:
                    cont[2 * end_seg + end].append((f, 1) if end == 1 else (la, -1))
                tau = np.clip(np.einsum("ij,ij->i", q - self.a, self.t), 0.0, self.length)
                dist = np.hypot(*(self.a + self.t * tau[:, None] - q).T)
                reach = 0.5 * np.maximum(self.width, self.width[end_seg])
                for j in np.flatnonzero((dist < reach) & (owner != k)):
                    if tau[j] > reach[j]:
                        cont[2 * end_seg + end].append((j, -1))
                    if tau[j] < self.length[j] - reach[j]:
                        cont[2 * end_seg + end].append((j, 1))
        k_max = max(1, max(len(c) for c in cont))
        self.cont_seg = np.full((2 * n_seg, k_max), -1, dtype=int)
        self.cont_dir = np.ones((2 * n_seg, k_max))
        self.cont_count = np.array([len(c) for c in cont])
        for i, c in enumerate(cont):
            for k, (s, dr) in enumerate(c):
                self.cont_seg[i, k] = s
                self.cont_dir[i, k] = dr

    def _disk(self, c: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
        """Per segment, the parameter interval [lo, hi] in [0, 1] inside the disk (c, r)."""
        f = self.a - c
        qa = self.length ** 2
        qb = 2.0 * np.einsum("ij,ij->i", self.d, f)
        qc = np.einsum("ij,ij->i", f, f) - r * r
        disc = qb * qb - 4.0 * qa * qc
        root = np.sqrt(np.maximum(disc, 0.0))
        lo = np.clip((-qb - root) / (2.0 * qa), 0.0, 1.0)
        hi = np.clip((-qb + root) / (2.0 * qa), 0.0, 1.0)
        hi = np.where(disc > 0.0, np.maximum(hi, lo), lo)
        return lo, hi

    def length_within(self, c: np.ndarray, r: float) -> float:
        """Road length (m) inside the disk; crossing roads count once per road."""
        lo, hi = self._disk(c, r)
        return float(np.sum((hi - lo) * self.length))

    def sample(self, c: np.ndarray, r_in: float, r_out: float,
               rng: np.random.Generator) -> tuple[int, float] | None:
        """A uniform (segment, parameter) on road centrelines in the ring; None if no road."""
        o1, o2 = self._disk(c, r_out)
        i1, i2 = self._disk(c, r_in)
        inner = i2 > i1
        i1 = np.where(inner, np.clip(i1, o1, o2), o2)
        i2 = np.where(inner, np.clip(i2, o1, o2), o2)
        lo = np.concatenate([o1, i2])
        hi = np.concatenate([i1, o2])
        w = np.maximum(hi - lo, 0.0) * np.tile(self.length, 2)
        total = w.sum()
        if total <= 1e-9:
            return None
        k = int(np.searchsorted(np.cumsum(w), rng.random() * total, side="right"))
        k = min(k, len(w) - 1)
        return k % len(self.a), float(lo[k] + (hi[k] - lo[k]) * rng.random())

    def nearest(self, p: np.ndarray) -> int:
        """The segment closest to point ``p``."""
        tau = np.clip(np.einsum("ij,ij->i", p - self.a, self.t), 0.0, self.length)
        return int(np.argmin(np.hypot(*(self.a + self.t * tau[:, None] - p).T)))

    def frame(self, seg: np.ndarray, pos: np.ndarray) -> tuple[np.ndarray, ...]:
        """Tangent, left normal, along-track and lateral coordinates of ``pos`` on ``seg``."""
        t, n = self.t[seg], self.n[seg]
        rel = pos - self.a[seg]
        return t, n, np.einsum("ij,ij->i", rel, t), np.einsum("ij,ij->i", rel, n)

    def advance(self, seg: np.ndarray, direction: np.ndarray, along: np.ndarray,
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(seg, dir) after members past their segment's end take a random continuation.

        At a dead end they turn back rather than vanish in view of the camera.
        """
        seg, direction = seg.copy(), direction.copy()
        past = np.where(direction > 0, along > self.length[seg], along < 0.0)
        for i in np.flatnonzero(past):
            row = 2 * seg[i] + (1 if direction[i] > 0 else 0)
            count = self.cont_count[row]
            if count == 0:
                direction[i] = -direction[i]
                continue
            k = int(rng.integers(count))
            seg[i], direction[i] = self.cont_seg[row, k], self.cont_dir[row, k]
        return seg, direction
