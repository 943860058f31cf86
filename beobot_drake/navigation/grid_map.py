"""The discrete grid occupancy map D of §3.2.2 (Fig. 11, left), in plain numpy.

The map is robot-centric in position and road-aligned in heading. Its frame
conventions are those of ``local_map.py``: row 0 is the far end, "up" points
along the map heading, and the robot stays in cell (``robot_row``,
``robot_col``).

* ``update``: the ray update. Each cell a beam passes through becomes free
  (0.0) and each cell holding a beam endpoint becomes occupied (1.0). Hits
  are written last, so they win within one scan. A no-return beam clears
  its cells out to the map edge and marks no hit. Cells no beam reaches
  keep their value (-1 unknown at first).
* ``move``: adds the robot displacement in the map frame to the sub-cell
  ``offset`` and shifts the grid by whole cells. In the paper's words, "the
  grid values are shifted down one row at a time, keeping the robot location
  as is". Vacated cells become unknown.
* ``rotate``: the map heading changed, after a turn (§3.2.3, end). The
  content is resampled about the robot, nearest cell.
* ``snapshot``: the ``LocalMap`` message with B from ``blur.py`` (Eq. 8).

A second layer ``low`` holds what the low planar laser sees (issue 17: §4.2,
before Fig. 27, the 0.60 m LRF misses bench seats and other short objects).
It gets its own ray update (``update(..., low=True)``), so neither laser
clears what only the other sees; it shifts and turns with D. The published
D is the cellwise maximum of the two (occupied over free over unknown): the
high plane still sees what the robot could drive under, the low plane what
it would drive into.

Ray tracing is done per cell rather than per ray sample, which keeps it
under 1 ms for 1081 beams (Fig. 12). Beams are binned by direction (0.25
degree bins) into a profile of the longest range per bin. A sparse
max-table over the bins then gives, for each of the 64 x 64 cells, the
longest beam whose direction crosses the cell's bounding circle as seen
from the LRF. The cell is free if that beam reaches past the cell centre.
This marks every cell a drawn ray line would cross: a ray through a cell
crosses its bounding circle, and a point of it more than half a cell
diagonal short of the endpoint lies in a cell whose centre the beam passes.
The only extra cells are ones whose bounding circle (widened to whole bins)
a beam only grazes.
"""

from __future__ import annotations

import math

import numpy as np

from beobot_drake.messages import Odometry
from beobot_drake.navigation.blur import blur_map
from beobot_drake.navigation.grid_config import GridMapConfig
from beobot_drake.navigation.local_map import OCCUPIED, UNKNOWN, LocalMap

_TWO_PI = 2.0 * math.pi
# Angular bins of the beam profile: the 0.25 degree step of the paper's LRF (§4),
# well under the 1 degree a cell spans at the far map corner.
_NBINS = 1440
_BIN = _TWO_PI / _NBINS
_PAD = _NBINS // 4 + 2


def _check_config(cfg: GridMapConfig) -> None:
    checks = [
        ("size", cfg.size, cfg.size >= 1, ">= 1"),
        ("cell", cfg.cell, math.isfinite(cfg.cell) and cfg.cell > 0.0, "finite and > 0"),
        ("robot_row", cfg.robot_row, 0 <= cfg.robot_row < cfg.size, "in [0, size)"),
        ("robot_col", cfg.robot_col, 0 <= cfg.robot_col < cfg.size, "in [0, size)"),
        ("nsize", cfg.nsize, cfg.nsize >= 0, ">= 0"),
        ("border_goal_width", cfg.border_goal_width, cfg.border_goal_width >= 0, ">= 0"),
        ("lrf_mount_x", cfg.lrf_mount_x, math.isfinite(cfg.lrf_mount_x), "finite"),
        ("low_lrf_mount_x", cfg.low_lrf_mount_x, math.isfinite(cfg.low_lrf_mount_x), "finite"),
        ("max_valid_range", cfg.max_valid_range, cfg.max_valid_range >= 0.0, ">= 0"),
        ("expected_beams", cfg.expected_beams, cfg.expected_beams >= 0, ">= 0"),
        ("low_expected_beams", cfg.low_expected_beams, cfg.low_expected_beams >= 0, ">= 0"),
    ]
    for name, value, ok, rule in checks:
        if not ok:
            raise ValueError(f"grid_map.{name}: must be {rule}, got {value!r}")


def map_motion(prev: Odometry | None, cur: Odometry,
               map_heading: float) -> tuple[float, float, float]:
    """(df, dl, robot heading in the map) from two fused odometry readings (§3.1, §3.2.2).

    The odometry position is dead-reckoned with the absolute heading, so its
    axes are the world's. The displacement is projected onto the map's
    forward and left axes at ``map_heading``. With no previous reading there
    is no displacement.
    """
    dx = 0.0 if prev is None else cur.x - prev.x
    dy = 0.0 if prev is None else cur.y - prev.y
    c, s = math.cos(map_heading), math.sin(map_heading)
    return (c * dx + s * dy, -s * dx + c * dy,
            math.remainder(cur.heading - map_heading, _TWO_PI))


def _shifted(d: np.ndarray, dr: int, dc: int) -> np.ndarray:
    """``d`` with content moved by (dr, dc) cells; vacated cells unknown."""
    out = np.full_like(d, UNKNOWN)
    n, m = d.shape
    if abs(dr) >= n or abs(dc) >= m:
        return out
    out[max(dr, 0):n + min(dr, 0), max(dc, 0):m + min(dc, 0)] = \
        d[max(-dr, 0):n + min(-dr, 0), max(-dc, 0):m + min(-dc, 0)]
    return out


def _fill_range_max_table(table: np.ndarray) -> None:
    """Turn row 0 into a sparse table: T[k, i] = max(T[0, i : i + 2^k]), cut at the end."""
    step = 1
    for k in range(1, len(table)):
        np.maximum(table[k - 1, :-step], table[k - 1, step:], out=table[k, :-step])
        table[k, -step:] = table[k - 1, -step:]
        step *= 2


class GridMapper:
    """Holds D (float32, ``size`` x ``size``), the low-laser layer and the sub-cell offset (m)
    of §3.2.2."""

    def __init__(self, config: GridMapConfig, occupancy: np.ndarray | None = None,
                 offset: tuple[float, float] = (0.0, 0.0), low: np.ndarray | None = None) -> None:
        _check_config(config)
        self.config = config
        self.set_state(occupancy, offset, low)
        idx = np.arange(config.size, dtype=float)
        # Cell-centre metric coordinates at zero offset (local_map.py convention).
        self._f0 = ((config.robot_row - idx) * config.cell)[:, None]
        self._l0 = ((config.robot_col - idx) * config.cell)[None, :]
        self._half_diag = config.cell * math.sqrt(0.5)
        width = _NBINS + 2 * _PAD
        # Reused sparse-table buffer: a fresh 100 kB array per scan costs page faults.
        levels = (_NBINS // 2 + 2).bit_length()  # windows span at most a half turn
        self._table = np.empty((levels, width), dtype=np.float32)

    def set_state(self, occupancy: np.ndarray | None, offset: tuple[float, float],
                  low: np.ndarray | None = None) -> None:
        """Load D and the low layer (copied, so the caller's arrays are never modified; None
        is all unknown) and the offset (m)."""
        self.occupancy = self._layer(occupancy, "occupancy")
        self.low = self._layer(low, "low")
        self.offset = (float(offset[0]), float(offset[1]))

    def _layer(self, values: np.ndarray | None, name: str) -> np.ndarray:
        n = self.config.size
        if values is None:
            return np.full((n, n), UNKNOWN, dtype=np.float32)
        d = np.array(values, dtype=np.float32)
        if d.shape != (n, n):
            raise ValueError(f"GridMapper: {name} must be ({n}, {n}), got {d.shape}")
        return d

    # ---- cells ---------------------------------------------------------
    def cells_of(self, fl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Integer (rows, cols) of map-frame points (N, 2); -1 or ``size`` outside the grid."""
        cfg = self.config
        r = np.rint(cfg.robot_row - (fl[:, 0] + self.offset[0]) / cfg.cell)
        c = np.rint(cfg.robot_col - (fl[:, 1] + self.offset[1]) / cfg.cell)
        # Clipped to one cell past the border so far points cannot overflow the cast.
        lim = (-1, cfg.size)
        return np.clip(r, *lim).astype(np.int64), np.clip(c, *lim).astype(np.int64)

    def _in_map(self, r: np.ndarray, c: np.ndarray) -> np.ndarray:
        n = self.config.size
        return (r >= 0) & (r < n) & (c >= 0) & (c < n)

    # ---- updates ---------------------------------------------------------
    def update(self, points_robot: np.ndarray, clear_dirs_robot: np.ndarray,
               lrf_origin_robot: tuple[float, float], robot_heading_in_map: float, *,
               low: bool = False) -> np.ndarray:
        """Ray update from one scan; returns the endpoints in the map frame (N, 2).

        ``points_robot`` (N, 2) are beam endpoints and ``clear_dirs_robot``
        (M, 2) the unit directions of no-return beams, both in the robot
        frame. The rays start at ``lrf_origin_robot``. The robot frame is
        rotated by ``robot_heading_in_map`` from the map frame. ``low``
        updates the low-laser layer instead of D.
        """
        layer = self.low if low else self.occupancy
        c, s = math.cos(robot_heading_in_map), math.sin(robot_heading_in_map)
        rot = np.array([[c, -s], [s, c]])
        pts = np.asarray(points_robot, dtype=float).reshape(-1, 2)
        pts = pts[np.isfinite(pts).all(axis=1)] @ rot.T
        dirs = np.asarray(clear_dirs_robot, dtype=float).reshape(-1, 2) @ rot.T
        origin = rot @ np.asarray(lrf_origin_robot, dtype=float)
        rel = pts - origin
        angles = np.concatenate([np.arctan2(rel[:, 1], rel[:, 0]),
                                 np.arctan2(dirs[:, 1], dirs[:, 0])])
        ranges = np.concatenate([np.hypot(rel[:, 0], rel[:, 1]), np.full(len(dirs), np.inf)])
        self._clear(angles[np.isfinite(angles)], ranges[np.isfinite(angles)], origin, layer)
        r, col = self.cells_of(pts)
        ok = self._in_map(r, col)
        layer[r[ok], col[ok]] = OCCUPIED
        return pts

    def _clear(self, angles: np.ndarray, ranges: np.ndarray, origin: np.ndarray,
               layer: np.ndarray) -> None:
        """Free every cell some beam crosses before its end (see the module docstring)."""
        if len(angles) == 0:
            return
        # Longest beam per angular bin, padded with a quarter turn each side
        # so that no window (at most a half turn wide) needs wrapping.
        table = self._table
        bins = table[0, _PAD:_PAD + _NBINS]
        bins.fill(-np.inf)
        idx = (np.mod(angles + math.pi, _TWO_PI) / _BIN).astype(np.int64)
        # Any range past the map is as good as infinite (and must not overflow float32).
        np.maximum.at(bins, np.minimum(idx, _NBINS - 1),
                      np.minimum(ranges, 1e9).astype(np.float32))
        table[0, :_PAD] = bins[-_PAD:]
        table[0, -_PAD:] = bins[:_PAD]
        _fill_range_max_table(table)
        df = self._f0 - self.offset[0] - origin[0]
        dl = self._l0 - self.offset[1] - origin[1]
        dist = np.sqrt(df * df + dl * dl)
        theta = np.arctan2(dl, df) + (math.pi + _PAD * _BIN)
        ratio = np.divide(self._half_diag, dist, out=np.ones_like(dist), where=dist > 0)
        # A cell holding the LRF gets the half turn of beams facing it.
        half = np.arcsin(np.minimum(ratio, 1.0))
        lo = ((theta - half) / _BIN).astype(np.int64)
        hi = ((theta + half) / _BIN).astype(np.int64)
        k = np.frexp(hi - lo + 1)[1] - 1
        row = k * table.shape[1]
        flat = table.ravel()
        longest = np.maximum(flat[row + lo], flat[row + hi - (1 << k) + 1])
        layer[longest > dist] = 0.0

    def move(self, df: float, dl: float) -> None:
        """Add a robot displacement (m, map frame) and shift D by whole cells."""
        if not (math.isfinite(df) and math.isfinite(dl)):
            raise ValueError(f"GridMapper.move: displacement must be finite, got ({df!r}, {dl!r})")
        cell = self.config.cell
        of, ol = self.offset[0] + df, self.offset[1] + dl
        kf, kl = round(of / cell), round(ol / cell)
        if kf or kl:
            self.occupancy = _shifted(self.occupancy, kf, kl)
            self.low = _shifted(self.low, kf, kl)
        self.offset = (of - kf * cell, ol - kl * cell)

    def rotate(self, delta_heading: float) -> None:
        """Turn the map's up axis by ``delta_heading`` (rad, CCW) about the robot."""
        if not math.isfinite(delta_heading):
            raise ValueError(f"GridMapper.rotate: delta_heading must be finite, "
                             f"got {delta_heading!r}")
        if delta_heading == 0.0:
            return
        c, s = math.cos(delta_heading), math.sin(delta_heading)
        n = self.config.size
        f_new = np.broadcast_to(self._f0, (n, n))
        l_new = np.broadcast_to(self._l0, (n, n))
        old = np.stack([(f_new * c - l_new * s).ravel(), (f_new * s + l_new * c).ravel()], 1)
        r, col = self.cells_of(old)
        ok = self._in_map(r, col)

        def resampled(layer: np.ndarray) -> np.ndarray:
            out = np.full(n * n, UNKNOWN, dtype=np.float32)
            out[ok] = layer[r[ok], col[ok]]
            return out.reshape(n, n)

        self.occupancy, self.low = resampled(self.occupancy), resampled(self.low)
        self.offset = (0.0, 0.0)

    def snapshot(self, stamp: float, frame_heading: float, robot_heading: float,
                 obstacles: np.ndarray) -> LocalMap:
        """The ``LocalMap`` message: D merged with the low layer, B (Eq. 8) of it, and the scan
        endpoints (map frame)."""
        cfg = self.config
        merged = np.maximum(self.occupancy, self.low)
        return LocalMap(stamp=float(stamp), occupancy=merged,
                        cost=blur_map(merged, cfg.nsize), cell=cfg.cell,
                        robot_row=cfg.robot_row, robot_col=cfg.robot_col,
                        frame_heading=float(frame_heading), robot_heading=float(robot_heading),
                        offset=self.offset,
                        obstacles=np.array(obstacles, dtype=float).reshape(-1, 2))
