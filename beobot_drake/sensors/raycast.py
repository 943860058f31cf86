"""Vectorized planar ray cast against world footprints (DESIGN.md "Plant and sensors").

Drake has no lidar query (drake issue #15260), so the simulated LRF (§3.2.2,
§4: planar Hokuyo at 0.60 m) casts its beams in 2-D against the footprints of
whatever stands at scan height: oriented boxes (buildings, benches, vehicles)
and circles (trees, poles, pedestrians).

Speed: a shape can only be hit by the beams inside the cone its bounding
circle subtends from the origin, so one cheap dot-product test per
(shape, beam) pair picks the candidates, and the exact intersection runs on
those pairs only (typically a tenth of all pairs). The caller keeps the shape
lists short by querying only footprints within range (the world's spatial
index).

Origin inside a shape: a beam that starts inside a box or a circle hits at
range 0. The sensor window is in matter, so every beam is blocked; the LRF
model then reports such readings as "too close" (``np.inf``, below
``range_min``), which is what a real scanner pressed against an obstacle does.
"""

from __future__ import annotations

import numpy as np

# Replaces near-zero direction components so the slab test never divides 0/0.
_TINY = 1e-12


def _as_rows(a: np.ndarray, width: int, what: str) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.size == 0:
        return np.zeros((0, width))
    if a.ndim != 2 or a.shape[1] != width:
        raise ValueError(f"raycast: {what} must have shape (n, {width}), got {a.shape}")
    return a


def _candidates(origin: np.ndarray, dx: np.ndarray, dy: np.ndarray, centres: np.ndarray,
                radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(shape index, beam index) pairs whose beam enters the shape's bounding circle cone."""
    rel = centres - origin[None, :]
    dist = np.hypot(rel[:, 0], rel[:, 1])
    inside = dist <= radii
    dist = np.where(inside, 1.0, dist)
    # Beams within asin(r / d) of the centre direction; every beam if the origin is inside.
    cos_half = np.where(inside, -np.inf, np.sqrt(np.maximum(1.0 - (radii / dist) ** 2, 0.0)))
    cos_to_centre = (rel[:, 0:1] / dist[:, None]) * dx[None, :] + \
                    (rel[:, 1:2] / dist[:, None]) * dy[None, :]
    return np.nonzero(cos_to_centre >= cos_half[:, None] - _TINY)


def _box_hits(origin: np.ndarray, dx: np.ndarray, dy: np.ndarray, boxes: np.ndarray,
              out: np.ndarray) -> None:
    """Slab test of candidate (box, beam) pairs; lowers ``out`` to the entry distances."""
    mi, ni = _candidates(origin, dx, dy, boxes[:, 0:2], np.hypot(boxes[:, 3], boxes[:, 4]))
    c, s = np.cos(boxes[:, 2]), np.sin(boxes[:, 2])
    rel = origin[None, :] - boxes[:, 0:2]
    ox = (c * rel[:, 0] + s * rel[:, 1])[mi]                      # origin in the box frame
    oy = (c * rel[:, 1] - s * rel[:, 0])[mi]
    c, s, bdx, bdy = c[mi], s[mi], dx[ni], dy[ni]
    t_near, hit = _slab(ox, oy, c * bdx + s * bdy, c * bdy - s * bdx,  # beam in the box frame
                        boxes[mi, 3], boxes[mi, 4])
    np.minimum.at(out, ni[hit], np.maximum(t_near[hit], 0.0))


def _slab(ox: np.ndarray, oy: np.ndarray, lx: np.ndarray, ly: np.ndarray, hx: np.ndarray,
          hy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Entry distance and hit flag of rays from (ox, oy) along (lx, ly), in a box's frame,
    against the box of half sizes (hx, hy) (all arrays broadcast together)."""
    lx = np.where(np.abs(lx) < _TINY, _TINY, lx)
    ly = np.where(np.abs(ly) < _TINY, _TINY, ly)
    ix = 1.0 / lx
    iy = 1.0 / ly
    # Slab interval per axis: t in [-o/l - h/|l|, -o/l + h/|l|].
    ax, bx = ox * ix, hx * np.abs(ix)
    ay, by = oy * iy, hy * np.abs(iy)
    t_near = np.maximum(-ax - bx, -ay - by)
    t_far = np.minimum(bx - ax, by - ay)
    return t_near, (t_near <= t_far) & (t_far >= 0.0)


def cast_rays_from_many(origins: np.ndarray, angles: np.ndarray, boxes: np.ndarray,
                        max_range: float) -> np.ndarray:
    """Nearest box hit of each beam of each origin: ranges (H, N), ``np.inf`` for none.

    ``origins`` (H, 2), ``angles`` (H, N) absolute beam directions, ``boxes``
    (M, 5) as in ``cast_rays``. Every (origin, beam, box) triple is tested,
    with no cone pruning: for many hypotheses against a few boxes (the map
    lateral's search, ``navigation/map_lateral.py``) one broadcast beats H
    calls of ``cast_rays``.
    """
    o = np.asarray(origins, dtype=float).reshape(-1, 1, 1, 2)
    a = np.asarray(angles, dtype=float)[:, :, None]
    boxes = _as_rows(boxes, 5, "boxes")
    if len(boxes) == 0:
        return np.full(a.shape[:2], np.inf)
    c, s = np.cos(boxes[:, 2]), np.sin(boxes[:, 2])
    rx, ry = o[..., 0] - boxes[:, 0], o[..., 1] - boxes[:, 1]
    dx, dy = np.cos(a), np.sin(a)
    t_near, hit = _slab(c * rx + s * ry, c * ry - s * rx, c * dx + s * dy, c * dy - s * dx,
                        boxes[:, 3], boxes[:, 4])
    t = np.where(hit, np.maximum(t_near, 0.0), np.inf).min(axis=2)
    t[t > max_range] = np.inf
    return t


def _circle_hits(origin: np.ndarray, dx: np.ndarray, dy: np.ndarray, circles: np.ndarray,
                 out: np.ndarray) -> None:
    """Unit-direction ray vs candidate circles; lowers ``out`` to the entry distances."""
    mi, ni = _candidates(origin, dx, dy, circles[:, 0:2], circles[:, 2])
    rel = circles[:, 0:2] - origin[None, :]
    c_term = (rel[:, 0] ** 2 + rel[:, 1] ** 2 - circles[:, 2] ** 2)[mi]  # |o-c|^2 - r^2
    b = rel[mi, 0] * dx[ni] + rel[mi, 1] * dy[ni]                 # centre along the beam
    disc = b * b - c_term
    root = np.sqrt(np.maximum(disc, 0.0))
    # Entry at b - root, exit at b + root; a negative entry means the origin is inside.
    hit = (disc >= 0.0) & (b + root >= 0.0)
    np.minimum.at(out, ni[hit], np.maximum(b[hit] - root[hit], 0.0))


def cast_rays(origin: np.ndarray, angles: np.ndarray, boxes: np.ndarray,
              circles: np.ndarray, max_range: float) -> np.ndarray:
    """Nearest hit distance of each beam from ``origin`` (§3.2.2 LRF, simulated).

    Args:
        origin: (2,) beam origin, world frame (m).
        angles: (N,) absolute beam directions (rad, REP-103, CCW from world x).
        boxes: (M, 5) oriented boxes ``[cx, cy, yaw, half_x, half_y]``.
        circles: (K, 3) circles ``[cx, cy, radius]``.
        max_range: hits farther than this are not returned (m).

    Returns:
        (N,) ranges in metres; ``np.inf`` where a beam hits nothing within
        ``max_range``; 0 for every beam if ``origin`` is inside a shape.
    """
    origin = np.asarray(origin, dtype=float).reshape(2)
    angles = np.asarray(angles, dtype=float).reshape(-1)
    boxes = _as_rows(boxes, 5, "boxes")
    circles = _as_rows(circles, 3, "circles")
    if np.any(boxes[:, 3:5] < 0.0):
        raise ValueError(f"raycast: box half extents must be >= 0, got {boxes[:, 3:5].min()}")
    if np.any(circles[:, 2] < 0.0):
        raise ValueError(f"raycast: circle radius must be >= 0, got {circles[:, 2].min()}")
    dx, dy = np.cos(angles), np.sin(angles)
    ranges = np.full(angles.shape, np.inf)
    if len(boxes):
        _box_hits(origin, dx, dy, boxes, ranges)
    if len(circles):
        _circle_hits(origin, dx, dy, circles, ranges)
    ranges[ranges > max_range] = np.inf
    return ranges
