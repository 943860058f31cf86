"""Road line tracking, the real-time pipeline (§3.2.1, Fig. 6 bottom, Fig. 8).

Every frame, each tracked line is searched for in the new edge map by
shifting the columns of its bottom point and horizon support point by
+-10 px at 2 px spacing (121 hypotheses, ``road_lines.search_lines``). Lines
found by the full pipeline arrive late (40 ms, Fig. 10): they are projected
forward through the frames that arrived while it ran (the edge maps kept in
the tracker state, newer than the result's stamp) before they join the
tracks (§3.2.1, "help the recognition pipeline catch up to the current frame").

DESIGN.md "Defaults where the paper is silent": a new line goes live after
more than 5 scores >= 0.5 and is dropped if that has not happened within 7
frames; a live line is dropped when 5 of its last 7 scores are below 0.3; a
detector line whose end points lie within 7 px (sum of both distances) of a
tracked line merges into it, and tracked lines within 3 px are duplicates
(the older one stays). The VP is the score-weighted mean of the live lines'
horizon crossings; with no live line, the latest full-pipeline VP is passed
on while it is recent.

With ``road.geometry.vp_row = "estimate"`` (not the paper's, see
``vp_row_filter``) the VP row follows the live lines' crossings, filtered
over time, and the VP column is the lines' weighted crossing of that row.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field, replace

import numpy as np

from beobot_drake.messages import Immutable
from beobot_drake.perception.road.edges import compute_edge_map
from beobot_drake.perception.road.road_config import (
    LineExtractionConfig,
    RoadConfig,
    RoadGeometryConfig,
    TrackingConfig,
)
from beobot_drake.perception.road.road_lines import (
    line_fitness,
    line_fitnesses,
    recognize_road,
    snap_lines,
    x_at_row,
)
from beobot_drake.perception.road.road_messages import EdgeMap, RoadLines
from beobot_drake.perception.road.vanishing_point import refine_vp
from beobot_drake.perception.road.vp_row_filter import VpRowState, update_vp_row


@dataclass(frozen=True)
class Track(Immutable):
    """One tracked road line: geometry (bottom point, support point) and its score record."""

    id: int
    points: np.ndarray = field(repr=False)
    scores: tuple[float, ...]
    good: int
    age: int
    live: bool


@dataclass(frozen=True)
class TrackerState(Immutable):
    """Tracker memory: tracks, recent edge maps (oldest first) and the last full result."""

    tracks: tuple[Track, ...] = ()
    next_id: int = 0
    edge_maps: tuple[EdgeMap, ...] = ()
    full_stamp: float = -math.inf
    full_vp: tuple[float, float] = (math.nan, math.nan)
    # Only for road.geometry.vp_row = "estimate".
    vp_row: VpRowState = field(default_factory=VpRowState)


def _endpoint_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Sum of the bottom-point and support-point distances of two lines (px)."""
    return float(math.hypot(a[0] - b[0], a[1] - b[1]) + math.hypot(a[2] - b[2], a[3] - b[3]))


class LineTracker:
    """Pure tracking step: ``step(state, edge_map, full) -> (state, RoadLines)``."""

    def __init__(self, geometry: RoadGeometryConfig, tracking: TrackingConfig,
                 lines: LineExtractionConfig) -> None:
        self._geo = geometry
        self._cfg = tracking
        self._lines = lines

    def follow(self, edge_map: EdgeMap,
               lines: np.ndarray) -> list[tuple[np.ndarray, float] | None]:
        """Lines (K, 4) searched for in one edge map, all at once: per line (new points,
        fitness), None if it left the image."""
        found = snap_lines(edge_map, lines, self._geo.support_row, self._lines, self._cfg)
        kept = [p for p in found if p is not None]
        scores = iter(line_fitnesses(edge_map, np.array(kept).reshape(-1, 4), self._lines,
                                     self._geo.horizon_row))
        return [None if p is None else (p, float(next(scores))) for p in found]

    def _update(self, track: Track, found: tuple[np.ndarray, float] | None) -> Track | None:
        cfg = self._cfg
        if found is None:
            return None
        points, score = found
        scores = (track.scores + (score,))[-cfg.drop_window:]
        good = track.good + (score >= cfg.live_score)
        live = track.live or good > cfg.live_after
        age = track.age + 1
        if not live and age >= cfg.tentative_frames:
            return None
        if live and sum(s < cfg.drop_score for s in scores) >= cfg.drop_count:
            return None
        return Track(id=track.id, points=points, scores=scores, good=good, age=age, live=live)

    def _project(self, points: np.ndarray, newer: tuple[EdgeMap, ...],
                 current: EdgeMap) -> tuple[np.ndarray, float] | None:
        """A full-pipeline line carried through the newer edge maps: (points, fitness) or None.

        Without newer maps the line comes from the current frame and is only scored.
        """
        if not newer:
            return points, line_fitness(current, points, self._lines, self._geo.horizon_row)
        found = None
        for em in newer:
            found = self.follow(em, points[None, :])[0]
            if found is None:
                return None
            points = found[0]
        return found

    def _add_detections(self, tracks: list[Track], next_id: int, full: RoadLines,
                        maps: tuple[EdgeMap, ...]) -> int:
        cfg = self._cfg
        newer = tuple(em for em in maps if em.stamp > full.stamp)
        for line in full.lines:
            # Lines move a few px per frame: one already tracked needs no projection.
            if any(_endpoint_gap(line, t.points) < cfg.merge_px for t in tracks):
                continue
            found = self._project(line, newer, maps[-1])
            if found is None:
                continue
            points, score = found
            if any(_endpoint_gap(points, t.points) < cfg.merge_px for t in tracks):
                continue
            tracks.append(Track(id=next_id, points=points, scores=(score,),
                                good=int(score >= cfg.live_score), age=1, live=False))
            next_id += 1
        return next_id

    def _without_duplicates(self, tracks: list[Track]) -> list[Track]:
        kept: list[Track] = []
        for t in sorted(tracks, key=lambda t: t.id):
            if all(_endpoint_gap(t.points, k.points) >= self._cfg.duplicate_px for k in kept):
                kept.append(t)
        return kept

    def step(self, state: TrackerState, edge_map: EdgeMap,
             full: RoadLines | None) -> tuple[TrackerState, RoadLines]:
        """Track lines into ``edge_map``, merge a new full-pipeline result, output live lines."""
        cfg = self._cfg
        maps = state.edge_maps
        if not maps or edge_map.stamp > maps[-1].stamp:  # a repeated frame is kept once
            maps = (maps + (edge_map,))[-cfg.edge_buffer:]
        followed = self.follow(edge_map, np.array([t.points for t in state.tracks]).reshape(-1, 4))
        tracks = [u for t, found in zip(state.tracks, followed, strict=True)
                  if (u := self._update(t, found)) is not None]
        next_id, full_stamp, full_vp = state.next_id, state.full_stamp, state.full_vp
        if full is not None and full.stamp > state.full_stamp:
            next_id = self._add_detections(tracks, next_id, full, maps)
            full_stamp, full_vp = full.stamp, full.vp
        tracks = self._without_duplicates(tracks)
        vp_row_state, vp_row = state.vp_row, self._geo.horizon_row
        if self._geo.vp_row == "estimate":
            live = np.array([t.points for t in tracks if t.live]).reshape(-1, 4)
            vp_row_state, vp_row = update_vp_row(state.vp_row, edge_map.stamp, live, self._geo)
        new_state = TrackerState(tracks=tuple(tracks), next_id=next_id, edge_maps=maps,
                                 full_stamp=full_stamp, full_vp=full_vp, vp_row=vp_row_state)
        return new_state, self._output(edge_map, tracks, full_stamp, full_vp, vp_row)

    def _output(self, edge_map: EdgeMap, tracks: list[Track], full_stamp: float,
                full_vp: tuple[float, float], vp_row: float) -> RoadLines:
        horizon = self._geo.horizon_row
        stamp = edge_map.stamp
        height, width = edge_map.shape
        live = [t for t in tracks if t.live]
        if not live:
            recent = stamp - full_stamp <= self._cfg.full_vp_max_age_s
            empty = RoadLines.empty(stamp, horizon, width, height)
            return replace(empty, vp=full_vp) if recent else empty
        lines = np.array([t.points for t in live])
        scores = np.array([t.scores[-1] for t in live])
        vp_x = refine_vp(x_at_row(lines, vp_row), scores)
        if not math.isfinite(vp_x):  # every live line scored 0 on this frame
            vp_x = float(np.mean(x_at_row(lines, vp_row)))
        return RoadLines(stamp=stamp, vp=(vp_x, vp_row), lines=lines, scores=scores,
                         ids=np.array([t.id for t in live]), horizon_row=horizon,
                         width=width, height=height)


def track_sequence(frames: Iterable[tuple[float, np.ndarray]], config: RoadConfig,
                   full_every: int = 2,
                   stage_s: dict[str, list[float]] | None = None) -> Iterator[RoadLines]:
    """The tracker's output on a recorded sequence of (stamp, rgb), with Fig. 10's timing.

    Without a simulator: the full pipeline runs on every ``full_every``-th
    frame (40 ms, skipped when busy, is every other 30 Hz frame) and its
    result reaches the tracker ``full_every`` frames later, as in the diagram.
    ``stage_s``, if given, collects the wall time (s) of every "canny",
    "full" and "tracking" call (for benchmarks).
    """
    times = stage_s if stage_s is not None else {}
    for key in ("canny", "full", "tracking"):
        times.setdefault(key, [])
    tracker = LineTracker(config.geometry, config.tracking, config.full.lines)
    state, pending, prev_vp = TrackerState(), {}, math.nan
    for k, (stamp, rgb) in enumerate(frames):
        t0 = time.perf_counter()
        em = compute_edge_map(rgb, stamp, config.canny)
        t1 = time.perf_counter()
        state, out = tracker.step(state, em, pending.pop(k - full_every, None))
        t2 = time.perf_counter()
        times["canny"].append(t1 - t0)
        times["tracking"].append(t2 - t1)
        if k % full_every == 0:
            full = recognize_road(em, config.geometry, config.full, config.tracking, prev_vp)
            times["full"].append(time.perf_counter() - t2)
            prev_vp = full.vp[0] if full.has_vp else prev_vp
            pending[k] = full
        yield out
