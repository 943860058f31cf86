"""Road recognition's cost per real 320x240 frame against a minimal Canny + Hough baseline
(§3.2.1, Fig. 10: Canny 3 ms, full recognition 40 ms on the paper's robot).

Issue 15's goal: the full pipeline at or below 3 ms a frame on real footage.
``run()`` reads the 221-frame udacity_lanelines video and the six
photographs (960x540, resized to 320x240 by area averaging), and on every
frame, in one process on one OpenCV thread, interleaves:

- the full recognition pipeline (``recognize_road``: Canny edge map, Hough
  segments, segment filter and VP voting, road lines) timed as a whole, and
  again stage by stage for the split;
- the tracker step after it (``LineTracker.step``), with the VP row fixed
  and estimated (``road.geometry.vp_row``), and the full pipeline with the
  dashed-marking fitness (``road.full.lines.fitness_mode = dashes``);
- a 40-line baseline: Canny (50, 150) on the luminance, OpenCV's
  probabilistic Hough below 55% of the height, slanted segments split left
  and right by slope, one length-weighted least-squares line per side, their
  crossing as VP.

Interleaving puts both under the same cache and load conditions; each
frame's block runs ``REPEATS`` times and each method keeps its fastest run
(a run preempted by another process says nothing about the method). On a
busy machine even the fastest of a few runs of a 6 ms method is often
preempted while a 1 ms one escapes, so each time is taken on two clocks:
wall (``*_ms``) and the thread's CPU time (``*_cpu_ms``, which a preempted
run does not accrue; OpenCV runs on the calling thread here). Reports
median ms per frame of each, the full pipeline's stage split, the share of
frames with a VP, and how far apart the two VPs are (no ground truth here).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import cv2
import numpy as np

from beobot_drake.datasets.footage import open_footage, to_working_rgb
from beobot_drake.datasets.shared_data import shared_data_dir
from beobot_drake.perception.road.edges import compute_edge_map
from beobot_drake.perception.road.hough_segments import hough_segments
from beobot_drake.perception.road.line_tracker import LineTracker, TrackerState
from beobot_drake.perception.road.road_config import RoadConfig
from beobot_drake.perception.road.road_lines import extract_road_lines, recognize_road
from beobot_drake.perception.road.segment_filter import filter_road_segments
from beobot_drake.perception.road.vanishing_point import vote_vp

DATA = shared_data_dir() / "images" / "udacity_lanelines"
# beobot calibrate-camera on the video (README "Deploy on a robot").
UDACITY_HORIZON_ROW = 135.5
TARGET_FULL_MS = 3.0
REPEATS = 4


def baseline_vp(rgb: np.ndarray) -> tuple[float, float]:
    """A minimal lane VP: Canny + HoughLinesP, one least-squares line per side, their crossing."""
    h = rgb.shape[0]
    edges = cv2.Canny(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), 50, 150)
    top = int(0.55 * h)  # the road, below a dashcam's horizon
    found = cv2.HoughLinesP(edges[top:], 1, np.pi / 180, 15, minLineLength=10, maxLineGap=4)
    if found is None:
        return math.nan, math.nan
    s = found.reshape(-1, 4).astype(float)
    s[:, [1, 3]] += top
    dx, dy = s[:, 2] - s[:, 0], s[:, 3] - s[:, 1]
    angle = np.degrees(np.arctan2(np.abs(dy), np.abs(dx)))
    slanted = (angle > 15.0) & (angle < 75.0)
    fits = []
    for side in (dx * dy < 0, dx * dy > 0):  # left lines rise to the right, right ones fall
        pick = s[slanted & side]
        if len(pick) == 0:
            return math.nan, math.nan
        ys = np.concatenate([pick[:, 1], pick[:, 3]])
        xs = np.concatenate([pick[:, 0], pick[:, 2]])
        length = np.tile(np.hypot(pick[:, 2] - pick[:, 0], pick[:, 3] - pick[:, 1]), 2)
        fits.append(np.polyfit(ys, xs, 1, w=np.sqrt(length)))  # x = m y + c
    (m1, c1), (m2, c2) = fits
    if abs(m1 - m2) < 1e-6:
        return math.nan, math.nan
    v = (c2 - c1) / (m1 - m2)
    return float(m1 * v + c1), float(v)


def _frames() -> list[np.ndarray]:
    video = DATA / "test_videos" / "solidWhiteRight.mp4"
    if not video.is_file():
        raise FileNotFoundError(f"{video}: missing (the shared data set is required)")
    return ([to_working_rgb(f.bgr) for f in open_footage(str(video))]
            + [to_working_rgb(f.bgr) for f in open_footage(str(DATA / "test_images"))])


def _clocks() -> np.ndarray:
    """(wall, thread CPU) seconds now."""
    return np.array([time.perf_counter(), time.thread_time()])


def _stages(rgb: np.ndarray, cfg: RoadConfig, prev: float) -> dict[str, np.ndarray]:
    """The full pipeline's stages one by one (the work ``recognize_road`` does):
    (wall, CPU) seconds per stage."""
    g, full = cfg.geometry, cfg.full
    t0 = _clocks()
    em = compute_edge_map(rgb, 0.0, cfg.canny)
    t1 = _clocks()
    segs = hough_segments(em.edges, full.hough, top_row=int(math.floor(g.horizon_row)))
    t2 = _clocks()
    segs = filter_road_segments(segs, g.horizon_row, g.support_row, full.segments)
    vote = vote_vp(segs, g.horizon_row, em.shape[1], full.voting, prev)
    t3 = _clocks()
    if vote is not None:
        extract_road_lines(segs[vote.support], em, g.support_row, full.lines, cfg.tracking,
                           g.horizon_row)
    t4 = _clocks()
    return {"canny": t1 - t0, "hough": t2 - t1, "voting": t3 - t2, "lines": t4 - t3}


def _ms(values: list[float]) -> float:
    return round(1e3 * float(np.median(values)), 3)


def _keep(best: dict[str, np.ndarray], key: str, seconds: np.ndarray) -> None:
    """Keep the fastest (wall, CPU) of ``key``'s runs, each clock on its own."""
    best[key] = np.minimum(best.get(key, np.full(2, math.inf)), seconds)


def run() -> dict:
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        return _run(_frames())
    finally:
        cv2.setNumThreads(threads)


def _time_frame(rgb: np.ndarray, stamp: float, cfg: RoadConfig, dashed: RoadConfig,
                prev: float, prev_d: float) -> tuple[dict[str, np.ndarray], dict]:
    """Each method's fastest of ``REPEATS`` interleaved runs on one frame ((wall, CPU)
    seconds), and the results of the last run."""
    best: dict[str, np.ndarray] = {}
    out: dict = {}

    def full() -> None:
        em = compute_edge_map(rgb, stamp, cfg.canny)
        out["em"] = em
        out["road"] = recognize_road(em, cfg.geometry, cfg.full, cfg.tracking, prev)

    def full_dashes() -> None:
        em = compute_edge_map(rgb, stamp, dashed.canny)
        out["dashed"] = recognize_road(em, dashed.geometry, dashed.full, dashed.tracking,
                                       prev_d)

    def baseline() -> None:
        out["base"] = baseline_vp(rgb)

    def stages() -> None:
        for key, value in _stages(rgb, cfg, prev).items():
            _keep(best, key, value)

    methods = [("full", full), ("baseline", baseline), ("full_dashes", full_dashes),
               ("stages", stages)]
    for r in range(REPEATS):
        # Rotate the order: no method always runs first, or after the same one.
        for name, method in methods[r % 4:] + methods[:r % 4]:
            s0 = _clocks()
            method()
            if name != "stages":
                _keep(best, name, _clocks() - s0)
    return best, out


def _run(frames: list[np.ndarray]) -> dict:
    cfg = RoadConfig()
    cfg.geometry.horizon_row = UDACITY_HORIZON_ROW
    dashed = RoadConfig()
    dashed.geometry.horizon_row = UDACITY_HORIZON_ROW
    dashed.full.lines.fitness_mode = "dashes"
    trackers = {mode: LineTracker(replace(cfg.geometry, vp_row=mode), cfg.tracking,
                                  cfg.full.lines) for mode in ("fixed", "estimate")}
    states = {mode: TrackerState() for mode in trackers}
    t: dict[str, list[np.ndarray]] = {k: [] for k in (
        "full", "full_dashes", "baseline", "track_fixed", "track_estimate",
        "canny", "hough", "voting", "lines")}
    vp_full, vp_base, prev, prev_d = [], [], math.nan, math.nan
    for k, rgb in enumerate(frames):
        best, out = _time_frame(rgb, k / 25.0, cfg, dashed, prev, prev_d)
        # The tracker has state: one step per frame, the two modes in alternating order.
        for mode in (("fixed", "estimate") if k % 2 else ("estimate", "fixed")):
            s0 = _clocks()
            states[mode], _ = trackers[mode].step(states[mode], out["em"], out["road"])
            best[f"track_{mode}"] = _clocks() - s0
        for key, value in best.items():
            t[key].append(value)
        road, road_d = out["road"], out["dashed"]
        prev = road.vp[0] if road.has_vp else prev
        prev_d = road_d.vp[0] if road_d.has_vp else prev_d
        vp_full.append(road.vp)
        vp_base.append(out["base"])
    full_u = np.array([v[0] for v in vp_full])
    base = np.array(vp_base)
    both = np.isfinite(full_u) & np.isfinite(base[:, 0])
    res = {f"{k}_ms": _ms([x[0] for x in v]) for k, v in t.items()}
    res.update({f"{k}_cpu_ms": _ms([x[1] for x in v]) for k, v in t.items()})
    res.update({
        "frames": len(frames), "repeats": REPEATS, "full_target_ms": TARGET_FULL_MS,
        "full_over_baseline": round(res["full_ms"] / res["baseline_ms"], 2),
        "full_over_baseline_cpu": round(res["full_cpu_ms"] / res["baseline_cpu_ms"], 2),
        "vp_row_estimate_extra_cpu_ms": round(
            res["track_estimate_cpu_ms"] - res["track_fixed_cpu_ms"], 3),
        "full_vp_rate": round(float(np.isfinite(full_u).mean()), 4),
        "baseline_vp_rate": round(float(np.isfinite(base[:, 0]).mean()), 4),
        "median_vp_u_gap_px": round(float(np.median(np.abs(full_u[both] - base[both, 0]))), 2)
        if both.any() else None,
        "baseline_vp_row_median": round(float(np.nanmedian(base[:, 1])), 2),
    })
    return res


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
