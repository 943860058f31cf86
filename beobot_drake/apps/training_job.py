"""``beobot train``: the training drive of §4.1.

"Manually driving the robot through all the paths" becomes a drive along
each route's centre under the training lighting (DESIGN.md "Training"). Its
frames train the gist segment classifier (§3.1, Eq. 1) and give the
landmark database about one landmark per metre (§3.1, Eqs. 2-4). The result
is cached by ``vision_artifacts.artifacts_key``; ``simulate`` calls
``ensure_artifacts`` and trains on first use.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from tqdm import tqdm

from beobot_drake.config import Scenario
from beobot_drake.diagrams.brain import AddBrainToBuilder
from beobot_drake.diagrams.pose_renderer import PoseRenderer
from beobot_drake.perception.front_end import compute_visual_features
from beobot_drake.perception.landmark_database import LandmarkDatabase, build_landmark_database
from beobot_drake.perception.segment_classifier import train
from beobot_drake.perception.training_frames import render_route_frames, route_poses
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.vision_artifacts import (
    VisionArtifacts,
    artifacts_dir,
    build_once,
    load_artifacts,
    save_artifacts,
)
from beobot_drake.world.loaded_world import LoadedWorld


def ensure_artifacts(scenario: Scenario, world: LoadedWorld, *,
                     progress: bool = True) -> VisionArtifacts:
    """The cached artifacts for ``scenario``, training them first if needed.

    Processes asking for the same artifacts at once train them once: the others
    wait for the training and load its result (``vision_artifacts.build_once``).
    """
    return build_once(artifacts_dir(scenario, world), load_artifacts,
                      lambda staging: _train_into(staging, scenario, world, progress=progress))


def train_artifacts(scenario: Scenario, world: LoadedWorld, *,
                    progress: bool = True) -> VisionArtifacts:
    """Train anew and replace the cached artifacts (``beobot train --force``)."""
    return build_once(artifacts_dir(scenario, world), load_artifacts,
                      lambda staging: _train_into(staging, scenario, world, progress=progress),
                      rebuild=True)


def _train_into(directory: Path, scenario: Scenario, world: LoadedWorld, *,
                progress: bool) -> VisionArtifacts:
    """Drive every training route, train the classifier and build the landmark database,
    and save them in ``directory``."""
    cfg = scenario.localization
    tr = cfg.training
    start = time.perf_counter()
    total = sum(len(route_poses(world, r, tr.spacing_m)[0]) for r in tr.routes)
    bar = tqdm(total=total, unit="frame", desc="training drive", disable=not progress,
               dynamic_ncols=True)
    gists, labels, databases = [], [], []
    try:
        for i, route in enumerate(tr.routes):
            bar.set_postfix_str(route)
            renderer = PoseRenderer(world, lighting=tr.lighting, camera=scenario.station.camera,
                                    crowd=tr.crowd or None, route=route, seed=tr.seed + i)
            frames = render_route_frames(world, route, tr.spacing_m, renderer, seed=tr.seed + i,
                                         progress=lambda done, n: bar.update(1))
            features = [compute_visual_features(img, float(k), cfg.features)
                        for k, img in enumerate(frames.images)]
            gists += [f.gist for f in features]
            labels += list(frames.segment_ids)
            databases.append(build_landmark_database(frames, features, cfg.landmarks))
    finally:
        bar.close()
    classifier = train(np.asarray(gists), labels, cfg.segments,
                       np.random.default_rng(tr.seed))
    landmarks = LandmarkDatabase.concatenate(databases)
    manifest = {"routes": list(tr.routes), "frames": len(labels), "landmarks": len(landmarks),
                "segments": list(classifier.segment_ids), "lighting": tr.lighting,
                "spacing_m": tr.spacing_m, "train_wall_s": round(time.perf_counter() - start, 1)}
    return save_artifacts(directory, classifier, landmarks, manifest)


def AddTrainedBrainToBuilder(builder: DiagramBuilder, scenario: Scenario, world: LoadedWorld,
                             trace: TimingTrace | None):
    """The hardware loop's ``BrainFactory``: ``AddBrainToBuilder`` with the vision artifacts
    trained first (once, cached) when vision localization needs them."""
    artifacts = None
    if "location" not in scenario.oracles and scenario.station.camera.enabled:
        artifacts = ensure_artifacts(scenario, world)
    return AddBrainToBuilder(builder, scenario, world, trace, artifacts)
