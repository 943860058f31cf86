"""Landmark matching speed per query for databases of 500 / 2,000 / 10,000 landmarks.

Issue 5's target on one core: at most 300 ms per query at 2,000 landmarks,
growing sublinearly (the paper: 3 s on 16 cores, Fig. 5). ``run()`` builds the
real database of the ATHL training drive (about 400 landmarks) and renders
query frames from a second drive (other light, low crowd, 0.5 m further on).

Larger databases are the real landmarks plus synthetic ones: each a real
landmark's 1050-d vector with N(0, 0.02) noise, clipped to [0, 1] (so the
sfSim prefilter passes about as often as for real landmarks), carrying the
SIFT keypoints of a different, randomly chosen real landmark with the 128
descriptor dimensions permuted (so they match no real keypoint, like the
landmarks of another place, yet keep their count and value statistics), on
copies of the route 1 km apart. Three cases:

- ``belief``: the MCL estimate within N(0, 3 m) of the truth (normal operation);
- ``no_prior``: no location or segment prior, the synthetic landmarks first
  in database order (the kidnapped robot: the whole database may be scanned);
- ``miss``: query frames that match nothing (a search that runs to the end
  or to ``max_sift_checks``: the worst case).
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from beobot_drake.diagrams.pose_renderer import PoseRenderer
from beobot_drake.messages import LocationEstimate
from beobot_drake.perception.features_config import FeaturesConfig
from beobot_drake.perception.front_end import compute_visual_features
from beobot_drake.perception.landmark_config import LandmarkConfig
from beobot_drake.perception.landmark_database import LandmarkDatabase, build_landmark_database
from beobot_drake.perception.landmark_matcher import match_landmark
from beobot_drake.perception.training_frames import render_route_frames
from beobot_drake.world.loaded_world import load_world

ROUTE = "ATHL"
SIZES = (500, 2000, 10000)
TARGET_MS_AT_2000 = 300.0


def grown(db: LandmarkDatabase, size: int, rng: np.random.Generator) -> LandmarkDatabase:
    """``db`` preceded by ``size - len(db)`` synthetic landmarks (module docstring)."""
    extra = size - len(db)
    if extra <= 0:
        return db
    src = rng.integers(0, len(db), extra)
    kp_src = rng.integers(0, len(db), extra)
    counts = np.diff(db.kp_start)[kp_src]
    kp_rows = np.concatenate([np.arange(db.kp_start[k], db.kp_start[k + 1]) for k in kp_src])
    copy = 1 + np.arange(extra) // len(db)
    synthetic = LandmarkDatabase(
        ids=np.arange(extra, dtype=np.int64), segment_ids=db.segment_ids[src],
        routes=db.routes[src], s=db.s[src], xy=db.xy[src] + 1000.0 * copy[:, None],
        vectors=np.clip(db.vectors[src] + rng.normal(0.0, 0.02, (extra, db.vectors.shape[1])),
                        0.0, 1.0).astype(np.float32),
        points=db.points[src], boxes=db.boxes[src], inv_depth=db.inv_depth[src],
        kp_start=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        kp_points=db.kp_points[kp_rows],
        kp_descriptors=np.ascontiguousarray(db.kp_descriptors[kp_rows][:, rng.permutation(128)]))
    return LandmarkDatabase.concatenate([synthetic, db])


def _time_queries(queries, db, config, beliefs) -> dict:
    times, hits, checks = [], 0, []
    for q, belief in zip(queries, beliefs, strict=True):
        start = time.perf_counter()
        m = match_landmark(q, db, config, location=belief)
        times.append(time.perf_counter() - start)
        if m is not None:
            hits += 1
            checks.append(m.comparisons)
    ms = 1e3 * np.asarray(times)
    return {"median_ms": float(np.median(ms)), "p90_ms": float(np.percentile(ms, 90)),
            "max_ms": float(ms.max()), "queries": len(queries), "matches": hits,
            "median_sift_checks_when_matched": float(np.median(checks)) if checks else None}


def run(query_spacing_m: float = 4.0, seed: int = 0) -> dict:
    """Median / p90 ms per query for each database size and case, with the target."""
    cv2.setNumThreads(1)
    rng = np.random.default_rng(seed)
    world = load_world("models/campus/campus.yaml")
    route = world.route(ROUTE)
    fc, config = FeaturesConfig(), LandmarkConfig()
    train = render_route_frames(world, ROUTE, 1.0, PoseRenderer(world, lighting="training",
                                                                route=ROUTE), seed=0)
    test = render_route_frames(world, ROUTE, query_spacing_m,
                               PoseRenderer(world, lighting="late_afternoon", crowd="low",
                                            route=ROUTE, seed=1),
                               seed=1, offset_m=0.5, jitter_lateral_m=0.3,
                               jitter_heading_rad=0.03)
    start = time.perf_counter()
    real = build_landmark_database(
        train, [compute_visual_features(im, 0.0, fc) for im in train.images], config)
    build_s = time.perf_counter() - start
    queries = [compute_visual_features(im, float(i), fc) for i, im in enumerate(test.images)]
    truth = route.project(test.poses[:, :2])[0]
    beliefs = []
    for s in truth:
        noisy = float(np.clip(s + rng.normal(0.0, 3.0), 0.0, route.length))
        (x, y), _ = route.point_at(noisy)
        beliefs.append(LocationEstimate(stamp=0.0, segment=0, fraction=0.0, s=noisy, x=float(x),
                                        y=float(y), spread=3.0, valid=True))
    matched = [match_landmark(q, real, config, location=b) is not None
               for q, b in zip(queries, beliefs, strict=True)]
    hit_q = [q for q, m in zip(queries, matched, strict=True) if m]
    hit_b = [b for b, m in zip(beliefs, matched, strict=True) if m]
    miss_q = [q for q, m in zip(queries, matched, strict=True) if not m][:len(hit_q)]
    table = []
    for size in SIZES:
        db = grown(real, size, rng)
        table.append({
            "landmarks": len(db),
            "belief": _time_queries(hit_q, db, config, hit_b),
            "no_prior": _time_queries(hit_q, db, config, [None] * len(hit_q)),
            "miss": _time_queries(miss_q, db, config, [None] * len(miss_q)),
        })
    at_2000 = next(row for row in table if row["landmarks"] == 2000)
    worst_2000 = max(at_2000[case]["median_ms"] for case in ("belief", "no_prior", "miss"))
    return {
        "real_landmarks": len(real), "database_build_s": build_s,
        "route": ROUTE, "scaling": table,
        "target_ms_at_2000": TARGET_MS_AT_2000,
        "worst_median_ms_at_2000": worst_2000,
        "meets_target": worst_2000 <= TARGET_MS_AT_2000,
        "note": "databases above the real size add synthetic landmarks: real vectors with "
                "N(0, 0.02) noise carrying another real landmark's SIFT keypoints (descriptor "
                "dimensions permuted), on route copies 1 km apart, first in database order",
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
