"""Road lines: least-squares extraction from VP-supporting segments, and line fitness (§3.2.1).

§3.2.1: the segments supporting the winning VP are sorted by length; a line
is fitted through the longest by least squares, and the remaining nearby
segments (all edgels within 5 px) are added one by one, refitting after each
addition; unclaimed segments then start new lines. Lines with too little
edge support are dropped. DESIGN.md "Defaults where the paper is silent"
gives the original rules used here: a segment also joins when it straddles
the line within 7 px; fitness is the length of edge runs of at least 5 px
along the line over the line's length, zero for lines of 50 px or less and
for lines whose +-4 px shifted copies hold more than half as many edge pixels
(texture, not a boundary); lines are kept at fitness >= 0.5.

``recognize_road`` is the whole full pipeline (Fig. 6 top): Hough segments,
segment filter, VP voting, line extraction and VP refinement.

A line is x = m y + c (road lines are never horizontal after the segment
filter). Its two defining points (Fig. 8) are the horizon support point, on
the support row, and the road bottom point, where it leaves the image through
the bottom or a side.
"""

from __future__ import annotations

import functools
import math

import cv2
import numpy as np

from beobot_drake.perception.road.dash_fitness import dash_fitness
from beobot_drake.perception.road.hough_segments import hough_segments
from beobot_drake.perception.road.road_config import (
    FullPipelineConfig,
    LineExtractionConfig,
    RoadGeometryConfig,
    TrackingConfig,
)
from beobot_drake.perception.road.road_messages import NEAR_PAD, EdgeMap, RoadLines
from beobot_drake.perception.road.segment_filter import filter_road_segments
from beobot_drake.perception.road.vanishing_point import refine_vp, vote_vp

# Per line: n, sum x, sum y, sum xx, sum yy, sum xy of its edgels.
_N, _SX, _SY, _SXX, _SYY, _SXY = range(6)


@functools.lru_cache(maxsize=512)
def _unit_steps(n: int) -> np.ndarray:
    """``np.linspace(0, 1, n)``, cached: lines are sampled at a few hundred lengths only."""
    t = np.linspace(0.0, 1.0, n)
    t.flags.writeable = False  # shared by every call through the cache
    return t


def segment_pixels(seg: np.ndarray) -> np.ndarray:
    """(K, 2) points (x, y) every pixel along a segment (x1, y1, x2, y2), both ends included."""
    n = int(math.ceil(math.hypot(seg[2] - seg[0], seg[3] - seg[1]))) + 1
    t = _unit_steps(n)
    return np.column_stack([seg[0] + t * (seg[2] - seg[0]), seg[1] + t * (seg[3] - seg[1])])


def _moments(pts: np.ndarray) -> np.ndarray:
    x, y = pts[:, 0], pts[:, 1]
    return np.array([len(x), x.sum(), y.sum(), x @ x, y @ y, x @ y])


def fit_line(moments: np.ndarray) -> tuple[float, float]:
    """Total least-squares line x = m y + c from edgel moments (n, Sx, Sy, Sxx, Syy, Sxy).

    When the principal axis is horizontal (a scatter wider than it is tall
    and uncorrelated), the regression of x on y stands in; edgels all on one
    row have no such line and raise ``ValueError``.
    """
    n = moments[_N]
    mx, my = moments[_SX] / n, moments[_SY] / n
    cxx = moments[_SXX] / n - mx * mx
    cyy = moments[_SYY] / n - my * my
    cxy = moments[_SXY] / n - mx * my
    if not cyy > 1e-12:
        raise ValueError("fit_line: all edgels lie on one row; a road line is never horizontal")
    # Principal axis of the scatter: the direction (dx, dy) of largest variance.
    theta = 0.5 * math.atan2(2.0 * cxy, cxx - cyy)
    dx, dy = math.cos(theta), math.sin(theta)
    m = dx / dy if abs(dy) > 1e-6 else cxy / cyy
    return m, mx - m * my


def fit_points(pts: np.ndarray) -> tuple[float, float]:
    """Total least-squares line x = m y + c through points (K, 2) (x, y)."""
    return fit_line(_moments(np.asarray(pts, dtype=float)))


def signed_distance(m: float, c: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Perpendicular signed distance (px) of points from x = m y + c."""
    return (np.asarray(x) - (m * np.asarray(y) + c)) / math.sqrt(1.0 + m * m)


def line_points(m: float, c: float, support_row: float, width: int,
                height: int) -> np.ndarray | None:
    """(x_bottom, y_bottom, x_support, y_support) of x = m y + c, or None if not on screen.

    The bottom point is the crossing of the image bottom, or of the side the
    line leaves through first (Fig. 8); None when that lies above the support row.
    """
    yb = float(height - 1)
    xb = m * yb + c
    if not 0.0 <= xb <= width - 1:
        if m == 0.0:
            return None
        side = 0.0 if xb < 0.0 else float(width - 1)
        yb, xb = (side - c) / m, side
    if yb <= support_row:
        return None
    return np.array([xb, yb, m * support_row + c, support_row])


def line_equation(points: np.ndarray) -> tuple[float, float]:
    """(m, c) of x = m y + c through a line's (x_bottom, y_bottom, x_support, y_support)."""
    xb, yb, xs, ys = points
    m = (xb - xs) / (yb - ys)
    return m, xs - m * ys


def x_at_row(points: np.ndarray, row: float) -> np.ndarray:
    """Column where lines (..., 4) (bottom point, support point) cross image row ``row``."""
    p = np.asarray(points, dtype=float)
    xb, yb, xs, ys = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    return xs + (row - ys) * (xb - xs) / (yb - ys)


def _sample_index(edge_map: EdgeMap, x_support: np.ndarray, x_bottom: np.ndarray,
                  y_support: float, y_bottom: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices (K, n) into ``edge_map.near`` of n samples along each of K lines, and
    which of the n (shared) sample rows lie on the image; see ``sample_hits``."""
    h, w = edge_map.shape
    t = _unit_steps(n)
    rows = np.rint(y_support + t * (y_bottom - y_support)).astype(np.intp)
    cols = (np.asarray(x_support, dtype=float)[:, None] * (1.0 - t)
            + np.asarray(x_bottom, dtype=float)[:, None] * t)
    # Far-off columns are clamped half a pad out: shifted, they stay in the pad (False).
    margin = NEAR_PAD // 2
    cols = np.rint(np.clip(cols, -margin, w - 1 + margin)).astype(np.intp)
    stride = w + 2 * NEAR_PAD
    return np.clip(rows, 0, h - 1) * stride + NEAR_PAD + cols, (rows >= 0) & (rows < h)


def sample_hits(edge_map: EdgeMap, x_support: np.ndarray, x_bottom: np.ndarray,
                y_support: float, y_bottom: float, n: int,
                shifts: np.ndarray) -> np.ndarray:
    """(S, K, n) edge hits at n points from the support to the bottom point of K lines.

    Each of the K lines is also shifted sideways by every integer column
    shift in ``shifts`` (S,), |shift| < NEAR_PAD / 2. All lines share the
    two end rows (tracking shifts columns only, Fig. 8), so the sample rows
    are common; samples off the image miss.
    """
    base, row_ok = _sample_index(edge_map, x_support, x_bottom, y_support, y_bottom, n)
    hits = np.take(edge_map.near.ravel(), base[None, :, :] + shifts[:, None, None])
    return hits if row_ok.all() else hits & row_ok


def run_coverage(hits: np.ndarray, run_min: int) -> np.ndarray:
    """Per row of ``hits`` (K, n), the number of samples in runs of at least ``run_min``.

    A morphological opening with a 1 x ``run_min`` line keeps exactly the runs
    that long: the erosion marks where such a run starts, the dilation spreads
    each start over its run.
    """
    kernel = np.ones((1, run_min), np.uint8)
    starts = cv2.erode(np.ascontiguousarray(hits, dtype=np.uint8), kernel, anchor=(0, 0),
                       borderType=cv2.BORDER_CONSTANT, borderValue=0)
    runs = cv2.dilate(starts, kernel, anchor=(run_min - 1, 0),
                      borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return cv2.reduce(runs, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S)[:, 0].astype(np.float64)


def sample_count(points: np.ndarray) -> int:
    """Samples for scoring a line: one per pixel of its length, at least 2."""
    return max(2, int(math.ceil(math.hypot(points[0] - points[2], points[1] - points[3]))))


def line_fitness(edge_map: EdgeMap, points: np.ndarray, config: LineExtractionConfig,
                 horizon_row: float = math.nan) -> float:
    """DESIGN.md fitness of a line (bottom point, support point) in an edge map, in [0, 1].

    With ``config.fitness_mode = "dashes"`` a line below ``min_fitness`` may
    still pass as a dashed marking (``dash_fitness``, which maps rows to
    ground distance with ``horizon_row``); the default mode ignores it.
    """
    xb, yb, xs, ys = points
    if math.hypot(xb - xs, yb - ys) <= config.min_length_px:
        return 0.0
    n = sample_count(points)
    d = config.shift_px
    hits = sample_hits(edge_map, np.array([xs]), np.array([xb]), ys, yb, n,
                       np.array([0, -d, d]))[:, 0, :]
    on_line = hits[0].sum()
    # Texture, not a boundary: edgels on both sides as dense as on the line.
    if on_line == 0 or hits[1:].sum(axis=1).min() > config.shift_max_ratio * on_line:
        return 0.0
    coverage = float(run_coverage(hits[:1], config.run_min_px)[0]) / n
    if config.fitness_mode == "dashes" and coverage < config.min_fitness:
        rows = ys + _unit_steps(n) * (yb - ys)
        return max(coverage, dash_fitness(hits[0], rows, horizon_row, config.dashes))
    return coverage


@functools.lru_cache(maxsize=8)
def _shift_grid(search_px: int, step_px: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The search hypotheses as (support shift, bottom shift), smallest total shift first.

    A hypothesis is the line from the support point to the bottom point
    moved by (db - ds), shifted sideways by ds: rounding commutes with an
    integer shift, so only the 4 search / step + 1 tilts need columns of
    their own. Returns the (K, 2) shifts and, per hypothesis, its tilt index
    and its sideways shift index.
    """
    d = np.arange(-search_px, search_px + 1, step_px)
    grid = np.array(np.meshgrid(d, d, indexing="ij")).reshape(2, -1).T
    grid = grid[np.argsort(np.abs(grid).sum(axis=1), kind="stable")]
    tilts = np.arange(-2 * search_px, 2 * search_px + 1, step_px)
    out = (grid, np.searchsorted(tilts, grid[:, 1] - grid[:, 0]), np.searchsorted(d, grid[:, 0]))
    for a in out:
        a.flags.writeable = False  # cached: shared by every call
    return out


def search_line(edge_map: EdgeMap, points: np.ndarray, search_px: int, step_px: int,
                run_min: int) -> tuple[np.ndarray, float]:
    """Best-fitting shift of a line in an edge map (§3.2.1, Fig. 8).

    The horizontal coordinates of the support point and the bottom point are
    shifted by +-``search_px`` every ``step_px`` (121 hypotheses for 10 and
    2); the hypothesis with the most edge-run coverage wins (the smallest
    shift on ties). Returns the shifted line (bottom point, support point)
    and its coverage in [0, 1].
    """
    if search_px >= NEAR_PAD // 2:
        raise ValueError(f"road.tracking.search_px = {search_px}: must be < {NEAR_PAD // 2}")
    xb, yb, xs, ys = points
    grid, tilt_k, shift_k = _shift_grid(search_px, step_px)
    n = sample_count(points)
    tilts = np.arange(-2 * search_px, 2 * search_px + 1, step_px, dtype=float)
    shifts = np.arange(-search_px, search_px + 1, step_px)
    # Only the hypotheses' (tilt, shift) pairs are sampled, not every combination.
    base, row_ok = _sample_index(edge_map, np.full(len(tilts), xs), xb + tilts, ys, yb, n)
    hits = np.take(edge_map.near.ravel(), base[tilt_k] + shifts[shift_k][:, None])
    cover = run_coverage(hits if row_ok.all() else hits & row_ok, run_min)
    k = int(np.argmax(cover))
    return np.array([xb + grid[k, 1], yb, xs + grid[k, 0], ys]), float(cover[k]) / n


def refine_line(edges: np.ndarray, points: np.ndarray, tol_px: int) -> tuple[float, float]:
    """Least-squares (m, c) through the edgels within ``tol_px`` columns of a line.

    The 2 px search grid leaves a line up to a pixel off at each end, which
    the VP inherits; the edgels along it give the sub-pixel equation. A line
    with edgels on fewer than two rows, or whose refit would move an end by
    more than the search step plus the band, 2 (tol_px + 1) px (stray
    edgels), keeps its own equation.
    """
    xb, yb, xs, ys = points
    n = sample_count(points)
    t = _unit_steps(n)
    rows = np.rint(ys + t * (yb - ys)).astype(np.intp)
    cols = np.rint(xs + t * (xb - xs)).astype(np.intp)
    offsets = np.arange(-tol_px, tol_px + 1)
    rr = np.repeat(rows, len(offsets))
    cc = (cols[:, None] + offsets[None, :]).ravel()
    h, w = edges.shape
    ok = (cc >= 0) & (cc < w) & (rr >= 0) & (rr < h)
    rr, cc = rr[ok], cc[ok]
    on = edges[rr, cc] > 0
    own = line_equation(points)
    if on.sum() < 2 or np.ptp(rr[on]) == 0:
        return own
    m, c = fit_points(np.column_stack([cc[on], rr[on]]).astype(float))
    moved = max(abs(m * ys + c - xs), abs(m * yb + c - xb))
    return (m, c) if moved <= 2 * (tol_px + 1) else own


def snap_line(edge_map: EdgeMap, points: np.ndarray, support_row: float,
              config: LineExtractionConfig, tracking: TrackingConfig) -> np.ndarray | None:
    """The best of the shifted hypotheses (``search_line``), refitted to its edgels.

    Returns the line's (bottom point, support point), or None if it left the image.
    """
    best, _ = search_line(edge_map, points, tracking.search_px, tracking.step_px,
                          config.run_min_px)
    m, c = refine_line(edge_map.edges, best, config.refine_px)
    return line_points(m, c, support_row, edge_map.shape[1], edge_map.shape[0])


def _joining(m: float, c: float, segs: np.ndarray, config: LineExtractionConfig) -> np.ndarray:
    """Mask of segments (N, 4) close enough to x = m y + c to join its line."""
    d1 = signed_distance(m, c, segs[:, 0], segs[:, 1])
    d2 = signed_distance(m, c, segs[:, 2], segs[:, 3])
    far = np.maximum(np.abs(d1), np.abs(d2))
    return (far <= config.merge_px) | ((d1 * d2 < 0) & (far <= config.straddle_px))


def group_segments(segs: np.ndarray,
                   config: LineExtractionConfig) -> list[tuple[float, float, np.ndarray]]:
    """Partition segments (N, 4) into lines, longest first (§3.2.1).

    A line starts at the longest unclaimed segment; the longest unclaimed
    segment that joins it is added and the line refitted, until none joins.
    Returns (m, c, member indices) per line, the fit over all members' edgels.
    """
    length = np.hypot(segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1])
    order = np.argsort(-length, kind="stable")
    claimed = np.zeros(len(segs), dtype=bool)
    groups = []
    for i in order:
        if claimed[i]:
            continue
        claimed[i] = True
        members, mom = [i], _moments(segment_pixels(segs[i]))
        m, c = fit_line(mom)
        while True:
            free = order[~claimed[order]]
            joins = _joining(m, c, segs[free], config)
            if not joins.any():
                break
            j = free[int(np.argmax(joins))]
            claimed[j] = True
            members.append(j)
            mom = mom + _moments(segment_pixels(segs[j]))
            m, c = fit_line(mom)
        groups.append((m, c, np.array(members)))
    return groups


def extract_road_lines(segs: np.ndarray, edge_map: EdgeMap, support_row: float,
                       config: LineExtractionConfig, tracking: TrackingConfig,
                       horizon_row: float = math.nan) -> tuple[np.ndarray, np.ndarray]:
    """Road lines (K, 4) (bottom point, support point) and their fitnesses (K,).

    ``segs`` are the segments supporting the winning VP. Each least-squares
    line is snapped onto the edge map with the tracker's search (§3.2.1: the
    top pipeline "also uses the same tracking mechanism"): the two edges of
    a painted stripe merge into one group whose fit runs between them, on no
    edge at all. The snapped line is then refitted to its edgels
    (``refine_line``). Lines below ``config.min_fitness`` are dropped, the
    rest are sorted by fitness. ``horizon_row`` is for the "dashes" fitness.
    """
    lines, scores = [], []
    for m, c, _ in group_segments(segs, config):
        pts = line_points(m, c, support_row, edge_map.shape[1], edge_map.shape[0])
        if pts is None:
            continue
        pts = snap_line(edge_map, pts, support_row, config, tracking)
        if pts is None:
            continue
        f = line_fitness(edge_map, pts, config, horizon_row)
        if f >= config.min_fitness:
            lines.append(pts)
            scores.append(f)
    if not lines:
        return np.zeros((0, 4)), np.zeros(0)
    order = np.argsort(-np.array(scores), kind="stable")
    return np.array(lines)[order], np.array(scores)[order]


def recognize_road(edge_map: EdgeMap, geometry: RoadGeometryConfig, config: FullPipelineConfig,
                   tracking: TrackingConfig, prev_vp_x: float = math.nan) -> RoadLines:
    """The full recognition pipeline on one edge map (§3.2.1, Fig. 6 top, Eqs. 5-6).

    ``prev_vp_x`` is the previous VP column for the Eq. 6 prior (NaN: none).
    The VP is the lines' refined one, or the voted candidate without lines,
    or NaN when no segment votes.
    """
    horizon, support = geometry.horizon_row, geometry.support_row
    segs = hough_segments(edge_map.edges, config.hough, top_row=int(math.floor(horizon)))
    segs = filter_road_segments(segs, horizon, support, config.segments)
    vote = vote_vp(segs, horizon, edge_map.shape[1], config.voting, prev_vp_x)
    height, width = edge_map.shape
    if vote is None:
        return RoadLines.empty(edge_map.stamp, horizon, width, height)
    lines, scores = extract_road_lines(segs[vote.support], edge_map, support, config.lines,
                                       tracking, horizon)
    vp_x = refine_vp(x_at_row(lines, horizon), scores) if len(lines) else vote.x
    return RoadLines(stamp=edge_map.stamp, vp=(vp_x, horizon), lines=lines, scores=scores,
                     ids=np.full(len(lines), -1), horizon_row=horizon, width=width,
                     height=height)
