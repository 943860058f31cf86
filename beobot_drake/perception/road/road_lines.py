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

Speed (issue 15: <= 3 ms a real frame): the search, the refit and the
fitness take all of a frame's lines (or all tracks) in one set of array
operations, their samples end to end (``LineSamples``); the results are
those of one line at a time to the last bit (``tests/test_road_reference.py``).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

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


@functools.lru_cache(maxsize=512)
def _unit_steps(n: int) -> np.ndarray:
    """``np.linspace(0, 1, n)``, cached: lines are sampled at a few hundred lengths only."""
    t = np.linspace(0.0, 1.0, n)
    t.flags.writeable = False  # shared by every call through the cache
    return t


def _moments(pts: np.ndarray) -> list[float]:
    """Edgel moments [n, Sx, Sy, Sxx, Syy, Sxy] of points (K, 2) (x, y)."""
    x, y = pts[:, 0], pts[:, 1]
    add = np.add.reduce  # what ndarray.sum calls
    return [float(len(x)), float(add(x)), float(add(y)), float(np.dot(x, x)),
            float(np.dot(y, y)), float(np.dot(x, y))]


def fit_line(moments: Sequence[float] | np.ndarray) -> tuple[float, float]:
    """Total least-squares line x = m y + c from edgel moments (n, Sx, Sy, Sxx, Syy, Sxy).

    When the principal axis is horizontal (a scatter wider than it is tall
    and uncorrelated), the regression of x on y stands in; edgels all on one
    row have no such line and raise ``ValueError``.
    """
    # Plain floats: the same IEEE arithmetic as NumPy scalars, a fraction of the cost.
    n, sx, sy, sxx, syy, sxy = (float(v) for v in moments)
    mx, my = sx / n, sy / n
    cxx = sxx / n - mx * mx
    cyy = syy / n - my * my
    cxy = sxy / n - mx * my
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


def sample_count(points: np.ndarray) -> int:
    """Samples for scoring a line: one per pixel of its length, at least 2."""
    return max(2, int(math.ceil(math.hypot(points[0] - points[2], points[1] - points[3]))))


@functools.lru_cache(maxsize=512)
def _block_steps(n: int) -> np.ndarray:
    """``_unit_steps(n)`` and one separator sample (0) after it."""
    t = np.append(_unit_steps(n), 0.0)
    t.flags.writeable = False
    return t


@dataclass(frozen=True)
class LineSamples:
    """``sample_count`` samples along each of K lines, from the support to the bottom point.

    The K lines' samples lie end to end in one sequence, each block followed
    by a separator sample that reads the edge map's pad (so no run of hits
    joins two lines): ``t`` (N,) is a sample's position along its line in
    [0, 1], ``line`` (N,) its line, ``sep`` (K,) the separators' positions,
    ``starts`` (K,) where each block begins and ``n`` (K,) its sample count.
    """

    t: np.ndarray
    line: np.ndarray
    sep: np.ndarray
    starts: np.ndarray
    n: np.ndarray

    @staticmethod
    def of(lines: np.ndarray) -> LineSamples:
        """The samples of lines (K, 4) (bottom point, support point), K >= 1."""
        n = np.array([sample_count(p) for p in lines.tolist()], dtype=np.intp)
        t = np.concatenate([_block_steps(int(k)) for k in n])
        ends = np.cumsum(n + 1)
        return LineSamples(t=t, line=np.repeat(np.arange(len(n)), n + 1), sep=ends - 1,
                           starts=ends - (n + 1), n=n)

    def per_line(self, hits: np.ndarray) -> np.ndarray:
        """Counts (..., K) of true ``hits`` (..., N) over each line's samples (separators
        are false); uint16 holds them: an on-screen line has a few hundred samples."""
        return np.add.reduceat(hits, self.starts, axis=-1, dtype=np.uint16)


def _sample_index(edge_map: EdgeMap, lines: np.ndarray, samples: LineSamples,
                  tilts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices (T, N) into ``_shifted(edge_map, shift)`` of the samples of lines (K, 4) with
    their bottom columns moved by each of ``tilts`` (T,), ascending, and which samples lie
    on the image.

    Separators index the left pad of the first row, which stays in the pad
    shifted by less than NEAR_PAD / 2.
    """
    h, w = edge_map.shape
    t = samples.t
    xb, yb, xs, ys = lines.T[:, samples.line]  # rows contiguous
    rows = np.rint(ys + t * (yb - ys)).astype(np.intp)
    # xs (1 - t) + (xb + tilt) t, in place.
    cols = xb[None, :] + tilts[:, None]
    cols *= t
    cols += xs * (1.0 - t)
    # Far-off columns are clamped half a pad out: shifted, they stay in the pad (False).
    # Tilts ascend and t >= 0, so the first and last rows bound all columns.
    margin = NEAR_PAD // 2
    if cols[0].min() < -margin or cols[-1].max() > w - 1 + margin:
        np.clip(cols, -margin, w - 1 + margin, out=cols)
    index = np.rint(cols, out=cols).astype(np.intp)
    index += np.minimum(np.maximum(rows, 0), h - 1) * (w + 2 * NEAR_PAD) + (NEAR_PAD - margin)
    index[:, samples.sep] = 0
    return index, (rows >= 0) & (rows < h)


def _shifted(edge_map: EdgeMap, shift: int) -> np.ndarray:
    """``edge_map.near`` flattened and moved by ``shift`` columns, |shift| < NEAR_PAD / 2:
    element i is flat cell i + NEAR_PAD / 2 + shift (a view, for ``_sample_index``)."""
    return edge_map.near.reshape(-1)[NEAR_PAD // 2 + shift:]


def run_coverage(hits: np.ndarray, run_min: int) -> np.ndarray:
    """Which samples of bool ``hits`` (R, N) lie in runs of at least ``run_min`` along a row
    (uint8 (R, N), 1 on them).

    A morphological opening with a 1 x ``run_min`` line keeps exactly the runs
    that long: the erosion marks where such a run starts, the dilation spreads
    each start over its run.
    """
    kernel = np.ones((1, run_min), np.uint8)
    samples = np.ascontiguousarray(hits, dtype=bool).view(np.uint8)
    starts = cv2.erode(samples, kernel, anchor=(0, 0), borderType=cv2.BORDER_CONSTANT,
                       borderValue=0)
    return cv2.dilate(starts, kernel, anchor=(run_min - 1, 0), borderType=cv2.BORDER_CONSTANT,
                      borderValue=0)


def line_fitnesses(edge_map: EdgeMap, lines: np.ndarray, config: LineExtractionConfig,
                   horizon_row: float = math.nan) -> np.ndarray:
    """DESIGN.md fitness in [0, 1] of each line (K, 4) (bottom point, support point).

    The length of the edge runs of at least ``run_min_px`` along the line
    over its length; 0 for lines of ``min_length_px`` or less and for lines
    whose copies shifted ``shift_px`` sideways hold more than
    ``shift_max_ratio`` as many edge pixels (texture, not a boundary). With
    ``config.fitness_mode = "dashes"`` a line below ``min_fitness`` may still
    pass as a dashed marking (``dash_fitness``, which maps rows to ground
    distance with ``horizon_row``); the default mode ignores it.
    """
    lines = np.asarray(lines, dtype=float).reshape(-1, 4)
    fitness = np.zeros(len(lines))
    long = np.hypot(lines[:, 0] - lines[:, 2], lines[:, 1] - lines[:, 3]) > config.min_length_px
    if not long.any():
        return fitness
    lines = lines[long]
    samples = LineSamples.of(lines)
    d = config.shift_px
    base, on_image = _sample_index(edge_map, lines, samples, np.zeros(1))
    hits = np.empty((3, base.shape[1]), dtype=bool)
    for row, shift in enumerate((0, -d, d)):
        np.take(_shifted(edge_map, shift), base[0], out=hits[row])
    if not on_image.all():
        hits &= on_image
    counts = samples.per_line(hits)
    on_line = counts[0]
    texture = counts[1:].min(axis=0) > config.shift_max_ratio * on_line
    coverage = samples.per_line(run_coverage(hits[:1], config.run_min_px))[0] / samples.n
    coverage[(on_line == 0) | texture] = 0.0
    if config.fitness_mode == "dashes":
        for k in np.flatnonzero((coverage < config.min_fitness) & (on_line > 0) & ~texture):
            xb, yb, xs, ys = lines[k]
            block = slice(samples.starts[k], samples.starts[k] + samples.n[k])
            rows = ys + samples.t[block] * (yb - ys)
            coverage[k] = max(coverage[k], dash_fitness(hits[0, block], rows, horizon_row,
                                                        config.dashes))
    fitness[long] = coverage
    return fitness


def line_fitness(edge_map: EdgeMap, points: np.ndarray, config: LineExtractionConfig,
                 horizon_row: float = math.nan) -> float:
    """``line_fitnesses`` of one line (bottom point, support point)."""
    return float(line_fitnesses(edge_map, points, config, horizon_row)[0])


@functools.lru_cache(maxsize=8)
def _shift_grid(search_px: int,
                step_px: int) -> tuple[np.ndarray, np.ndarray, list[tuple[int, slice]], np.ndarray]:
    """The search hypotheses as (support shift, bottom shift), smallest total shift first.

    A hypothesis is the line from the support point to the bottom point
    moved by (db - ds), shifted sideways by ds: rounding commutes with an
    integer shift, so only the 4 search / step + 1 tilts db - ds need
    columns of their own, and the hypotheses of one sideways shift ds are a
    run of consecutive tilts. Returns the (H, 2) shifts, the tilts, per
    sideways shift ds its run of tilts, and per hypothesis its row when they
    are taken shift by shift, each shift's tilts in order.
    """
    d = np.arange(-search_px, search_px + 1, step_px)
    grid = np.array(np.meshgrid(d, d, indexing="ij")).reshape(2, -1).T
    grid = grid[np.argsort(np.abs(grid).sum(axis=1), kind="stable")]
    tilts = np.arange(-2 * search_px, 2 * search_px + 1, step_px)
    runs = [(int(ds), slice(int(np.searchsorted(tilts, d[0] - ds)),
                            int(np.searchsorted(tilts, d[-1] - ds)) + 1)) for ds in d]
    by_shift = [(ds, tilt) for ds, run in runs for tilt in tilts[run]]
    row = np.array([by_shift.index((ds, db - ds)) for ds, db in grid])
    tilts = tilts.astype(float)
    for a in (grid, tilts, row):
        a.flags.writeable = False  # cached: shared by every call
    return grid, tilts, runs, row


def search_lines(edge_map: EdgeMap, lines: np.ndarray, search_px: int, step_px: int,
                 run_min: int) -> tuple[np.ndarray, np.ndarray]:
    """Best-fitting shift of each line (K, 4) in an edge map (§3.2.1, Fig. 8).

    The horizontal coordinates of the support point and the bottom point are
    shifted by +-``search_px`` every ``step_px`` (121 hypotheses for 10 and
    2); the hypothesis with the most edge-run coverage wins (the smallest
    shift on ties). Returns the shifted lines (K, 4) (bottom point, support
    point) and their coverages (K,) in [0, 1]. All K lines are searched at
    once: their samples lie end to end (``LineSamples``).
    """
    if search_px >= NEAR_PAD // 2:
        raise ValueError(f"road.tracking.search_px = {search_px}: must be < {NEAR_PAD // 2}")
    lines = np.asarray(lines, dtype=float).reshape(-1, 4)
    if len(lines) == 0:
        return lines.copy(), np.zeros(0)
    grid, tilts, runs, row = _shift_grid(search_px, step_px)
    samples = LineSamples.of(lines)
    base, on_image = _sample_index(edge_map, lines, samples, tilts)
    # Only the hypotheses' (tilt, shift) pairs are sampled, not every combination.
    hits = np.empty((len(grid), base.shape[1]), dtype=bool)
    first = 0
    for ds, run in runs:
        count = run.stop - run.start
        np.take(_shifted(edge_map, ds), base[run], out=hits[first:first + count])
        first += count
    if not on_image.all():
        hits &= on_image
    cover = samples.per_line(run_coverage(hits, run_min))[row]
    k = np.argmax(cover, axis=0)
    best = lines.copy()
    best[:, 0] += grid[k, 1]
    best[:, 2] += grid[k, 0]
    return best, cover[k, np.arange(len(lines))] / samples.n


def refine_lines(edges: np.ndarray, lines: np.ndarray, tol_px: int) -> np.ndarray:
    """Least-squares (m, c) (K, 2) through the edgels within ``tol_px`` columns of each line.

    The 2 px search grid leaves a line up to a pixel off at each end, which
    the VP inherits; the edgels along it give the sub-pixel equation. A line
    with edgels on fewer than two rows, or whose refit would move an end by
    more than the search step plus the band, 2 (tol_px + 1) px (stray
    edgels), keeps its own equation.
    """
    lines = np.asarray(lines, dtype=float).reshape(-1, 4)
    samples = LineSamples.of(lines)
    t = samples.t
    xb, yb, xs, ys = lines.T[:, samples.line]  # rows contiguous
    h, w = edges.shape
    rows = np.rint(ys + t * (yb - ys)).astype(np.intp)
    cols = np.rint(xs + t * (xb - xs)).astype(np.intp)
    cc = cols[:, None] + np.arange(-tol_px, tol_px + 1)[None, :]
    row_ok = (rows >= 0) & (rows < h)
    row_ok[samples.sep] = False
    # Cells off the image are masked out: wherever their clamped index points.
    flat = rows[:, None] * w + cc
    on = (cc >= 0) & (cc < w) & row_ok[:, None] & (np.take(edges.ravel(), flat, mode="clip") > 0)
    # Edgel moments (n, Sx, Sy, Sxx, Syy, Sxy) per line: integers, exact in any order;
    # a line's samples and their column offsets are one run of the flattened (N, O) cells.
    x, y = np.where(on, cc, 0).ravel(), np.where(on, rows[:, None], 0).ravel()
    mom = np.add.reduceat(np.stack([on.ravel(), x, y, x * x, y * y, x * y]),
                          samples.starts * cc.shape[1], axis=-1, dtype=np.intp)
    out = np.empty((len(lines), 2))
    for k, (p, moments) in enumerate(zip(lines.tolist(), mom.T.tolist(), strict=True)):
        out[k] = line_equation(p)
        n, _, sy, _, syy, _ = moments
        if n < 2 or n * syy == sy * sy:  # edgels on fewer than two rows
            continue
        m, c = fit_line(moments)
        if max(abs(m * p[3] + c - p[2]), abs(m * p[1] + c - p[0])) <= 2 * (tol_px + 1):
            out[k] = m, c
    return out


def snap_lines(edge_map: EdgeMap, lines: np.ndarray, support_row: float,
               config: LineExtractionConfig, tracking: TrackingConfig) -> list[np.ndarray | None]:
    """The best of each line's shifted hypotheses (``search_lines``), refitted to its edgels.

    Returns per line (K, 4) its (bottom point, support point), or None if it left the image.
    """
    if len(lines) == 0:
        return []
    best, _ = search_lines(edge_map, lines, tracking.search_px, tracking.step_px,
                           config.run_min_px)
    h, w = edge_map.shape
    return [line_points(m, c, support_row, w, h)
            for m, c in refine_lines(edge_map.edges, best, config.refine_px)]


def _segment_moments(segs: np.ndarray) -> list[list[float]]:
    """Edgel moments (n, Sx, Sy, Sxx, Syy, Sxy) of each segment (N, 4): its pixels, every
    pixel along it, both ends included. Summed over the pixels (not in closed form): a
    line through integer Hough end points often crosses an image side at a half row,
    which the last bit of its fit would round one way or the other."""
    counts = [int(math.ceil(math.hypot(x2 - x1, y2 - y1))) + 1
              for x1, y1, x2, y2 in segs.tolist()]
    if not counts:
        return []
    t = np.concatenate([_unit_steps(n) for n in counts])
    x1, y1, x2, y2 = np.repeat(segs, counts, axis=0).T
    pts = np.column_stack([x1 + t * (x2 - x1), y1 + t * (y2 - y1)])
    ends = np.cumsum(counts)
    return [_moments(pts[e - n:e]) for n, e in zip(counts, ends, strict=True)]


def _joins(line: tuple[float, float, float], seg: list[float], merge_px: float,
           straddle_px: float) -> bool:
    """Whether a segment (x1, y1, x2, y2) joins the line x = m y + c, ``line`` (m, c,
    sqrt(1 + m^2)): both ends within ``merge_px`` of it, or within ``straddle_px`` on
    opposite sides of it (perpendicular distances)."""
    m, c, scale = line
    d1, d2 = (seg[0] - (m * seg[1] + c)) / scale, (seg[2] - (m * seg[3] + c)) / scale
    far = max(abs(d1), abs(d2))
    return far <= merge_px or (d1 * d2 < 0 and far <= straddle_px)


def group_segments(segs: np.ndarray,
                   config: LineExtractionConfig) -> list[tuple[float, float, np.ndarray]]:
    """Partition segments (N, 4) into lines, longest first (§3.2.1).

    A line starts at the longest unclaimed segment; the longest unclaimed
    segment that joins it is added and the line refitted, until none joins.
    A segment joins when both its ends lie within ``merge_px`` of the line,
    or within ``straddle_px`` on opposite sides of it. Returns (m, c, member
    indices) per line, the fit over all members' edgels.
    """
    length = np.hypot(segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1])
    order = np.argsort(-length, kind="stable")
    moments = _segment_moments(segs[order])
    ends = segs[order].tolist()
    free = list(range(len(segs)))  # unclaimed, by position in ``order``
    merge, straddle = config.merge_px, config.straddle_px
    groups = []
    while free:
        members = [free.pop(0)]
        mom = moments[members[0]]
        m, c = fit_line(mom)
        while True:
            # The first (longest) free segment that joins, in plain floats: few segments.
            line = (m, float(c), math.sqrt(1.0 + m * m))
            k = next((k for k, j in enumerate(free) if _joins(line, ends[j], merge, straddle)),
                     None)
            if k is None:
                break
            members.append(free.pop(k))
            mom = [a + b for a, b in zip(mom, moments[members[-1]], strict=True)]
            m, c = fit_line(mom)
        groups.append((m, c, order[members]))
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
    (``refine_lines``). Lines below ``config.min_fitness`` are dropped, the
    rest are sorted by fitness. ``horizon_row`` is for the "dashes" fitness.
    """
    found = [pts for m, c, _ in group_segments(segs, config)
             if (pts := line_points(m, c, support_row, edge_map.shape[1],
                                    edge_map.shape[0])) is not None]
    snapped = [pts for pts in snap_lines(edge_map, np.array(found).reshape(-1, 4), support_row,
                                         config, tracking) if pts is not None]
    if not snapped:
        return np.zeros((0, 4)), np.zeros(0)
    lines = np.array(snapped)
    scores = line_fitnesses(edge_map, lines, config, horizon_row)
    keep = np.flatnonzero(scores >= config.min_fitness)
    order = keep[np.argsort(-scores[keep], kind="stable")]
    return lines[order], scores[order]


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
