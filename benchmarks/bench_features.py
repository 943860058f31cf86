"""Vision front end speed: features + gist + saliency per frame, segment classification.

Issue 5's targets on one core: at most 15 ms per 320x240 frame for the low-level
features, gist and salient regions (the paper's 16-core machine: 25 ms, Fig. 5)
and at most 0.2 ms per segment classification (paper: under 1 ms). ``run()``
renders campus frames along the three routes (training light, low crowd),
times each stage with OpenCV on one thread, and times the classifier trained
on those frames.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from beobot_drake.diagrams.pose_renderer import PoseRenderer
from beobot_drake.perception.feature_maps import compute_feature_maps, small_image
from beobot_drake.perception.features_config import FeaturesConfig, SegmentClassifierConfig
from beobot_drake.perception.front_end import compute_visual_features
from beobot_drake.perception.gist import compute_gist
from beobot_drake.perception.saliency import compute_saliency, salient_regions
from beobot_drake.perception.segment_classifier import train
from beobot_drake.perception.training_frames import render_route_frames
from beobot_drake.world.loaded_world import load_world

TARGET_FRAME_MS = 15.0
TARGET_CLASSIFY_MS = 0.2


def _median_ms(fn, items, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        for item in items:
            start = time.perf_counter()
            fn(item)
            times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def run(spacing_m: float = 8.0, repeats: int = 3) -> dict:
    """Median ms per frame (total and per stage) and per classification, with the targets."""
    cv2.setNumThreads(1)
    world = load_world("models/campus/campus.yaml")
    config = FeaturesConfig()
    images, labels = [], []
    for route in ("LIBR", "PROF", "ATHL"):
        renderer = PoseRenderer(world, lighting="training", crowd="low", route=route, seed=0)
        frames = render_route_frames(world, route, spacing_m, renderer, seed=0, speed_mps=10.0)
        images += list(frames.images)
        labels += frames.segment_ids
    small = [small_image(im, config) for im in images]
    maps = [compute_feature_maps(s, config) for s in small]
    saliency = [compute_saliency(m, config) for m in maps]
    total = _median_ms(lambda im: compute_visual_features(im, 0.0, config), images, repeats)
    gists = np.array([compute_visual_features(im, 0.0, config).gist for im in images])
    classifier = train(gists, labels, SegmentClassifierConfig(), np.random.default_rng(0))
    classify = _median_ms(classifier.likelihood, gists, 20 * repeats)
    return {
        "frames": len(images),
        "features_gist_saliency_ms_per_frame": total,
        "target_ms_per_frame": TARGET_FRAME_MS,
        "stages_ms": {
            "scale_to_160x120": _median_ms(lambda im: small_image(im, config), images, repeats),
            "feature_maps": _median_ms(lambda s: compute_feature_maps(s, config), small,
                                       repeats),
            "gist": _median_ms(lambda m: compute_gist(m, config), maps, repeats),
            "saliency_map": _median_ms(lambda m: compute_saliency(m, config), maps, repeats),
            "salient_regions": _median_ms(lambda s: salient_regions(s, config), saliency,
                                          repeats),
        },
        "segment_classification_ms": classify,
        "target_classification_ms": TARGET_CLASSIFY_MS,
        "segments": len(classifier.segment_ids),
        "meets_targets": bool(total <= TARGET_FRAME_MS and classify <= TARGET_CLASSIFY_MS),
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
