"""Gist segment classifier on rendered campus frames (§3.1, Eq. 1; §4.1 training drive).

Trained on frames along all three routes under the ``training`` light with a
low crowd (seed 0); tested on frames at other positions along the routes,
with another pedestrian seed, under ``late_afternoon`` light. The paper's
gist classifier reaches about 80% on the USC dataset (§5.2); that is the bar.
"""

import cv2
import numpy as np
import pytest

from beobot_drake.diagrams.pose_renderer import PoseRenderer
from beobot_drake.perception.features_config import FeaturesConfig, SegmentClassifierConfig
from beobot_drake.perception.front_end import compute_visual_features
from beobot_drake.perception.segment_classifier import (
    SegmentClassifier,
    SegmentClassifierFileError,
    train,
)
from beobot_drake.perception.training_frames import render_route_frames, route_poses

ROUTES = ("LIBR", "PROF", "ATHL")
# The crowd walks for spacing / speed between frames; a fast virtual drive keeps the
# crowd simulation (about 30 ms per simulated second) out of the test's budget.
FAST_DRIVE = 10.0


def gists_along_routes(world, spacing, offset, lighting, seed):
    cv2.setNumThreads(1)
    config = FeaturesConfig()
    gists, labels = [], []
    for route in ROUTES:
        renderer = PoseRenderer(world, lighting=lighting, crowd="low", route=route, seed=seed)
        frames = render_route_frames(world, route, spacing, renderer, seed=seed,
                                     offset_m=offset, speed_mps=FAST_DRIVE)
        gists += [compute_visual_features(im, 0.0, config).gist for im in frames.images]
        labels += frames.segment_ids
    return np.array(gists), labels


@pytest.fixture(scope="module")
def data(world):
    train_set = gists_along_routes(world, 3.0, 0.0, "training", seed=0)
    test_set = gists_along_routes(world, 6.0, 1.3, "late_afternoon", seed=1)
    return train_set, test_set


@pytest.fixture(scope="module")
def classifier(data):
    (x, y), _ = data
    return train(x, y, SegmentClassifierConfig(), np.random.default_rng(0))


def test_held_out_accuracy_under_other_light_and_crowd(classifier, data):
    _, (x, y) = data
    assert set(classifier.segment_ids) == {f"{r}_{k}" for r in ROUTES for k in range(1, 5)}
    predicted = classifier.predict(x)
    accuracy = float(np.mean([p == t for p, t in zip(predicted, y, strict=True)]))
    print(f"segment accuracy on {len(y)} held-out late_afternoon frames: {accuracy:.3f}")
    assert accuracy >= 0.80
    probs = classifier.likelihoods(x)
    assert np.allclose(probs.sum(axis=1), 1.0)
    assert probs.min() >= 0.5 * SegmentClassifierConfig().min_probability
    # Likelihoods rank the true segment first on most frames and are not one-hot.
    truth = np.array([classifier.segment_ids.index(t) for t in y])
    assert np.median(probs[np.arange(len(y)), truth]) > 0.5
    assert probs.max() < 1.0


def test_mlp_classifier_also_trains(data):
    (x, y), (xt, yt) = data
    mlp = train(x, y, SegmentClassifierConfig(classifier="mlp", temperature=1.0),
                np.random.default_rng(0))
    accuracy = float(np.mean([p == t for p, t in zip(mlp.predict(xt), yt, strict=True)]))
    print(f"mlp segment accuracy: {accuracy:.3f}")
    assert accuracy >= 0.70
    again = train(x, y, SegmentClassifierConfig(classifier="mlp", temperature=1.0),
                  np.random.default_rng(0))
    assert np.array_equal(mlp.likelihoods(xt), again.likelihoods(xt))


def test_save_load_round_trip(classifier, data, tmp_path):
    _, (x, _) = data
    path = tmp_path / "segments.npz"
    classifier.save(path)
    loaded = SegmentClassifier.load(path)
    assert loaded.segment_ids == classifier.segment_ids
    assert np.array_equal(loaded.likelihoods(x), classifier.likelihoods(x))
    assert np.array_equal(loaded.likelihood(x[0]), classifier.likelihood(x[0]))


def _rewrite(src, dst, **changes):
    with np.load(src) as d:
        fields = {k: d[k] for k in d.files}
    fields.update(changes)
    for k in [k for k, v in changes.items() if v is None]:
        del fields[k]
    np.savez(dst, **fields)


def test_malformed_file_names_file_and_field(classifier, tmp_path):
    good = tmp_path / "good.npz"
    classifier.save(good)
    cases = {
        "weight_0": {"weight_0": None},
        "bias_0": {"bias_0": np.zeros(3)},
        "segment_ids": {"segment_ids": np.array(["A", "A"])},
        "temperature": {"temperature": np.array(-1.0)},
        "format": {"format": np.array("something_else/1")},
    }
    for name, change in cases.items():
        bad = tmp_path / f"bad_{name}.npz"
        _rewrite(good, bad, **change)
        with pytest.raises(SegmentClassifierFileError, match=f"{bad}.*'{name}'"):
            SegmentClassifier.load(bad)
    not_npz = tmp_path / "junk.npz"
    not_npz.write_text("hello")
    with pytest.raises(SegmentClassifierFileError, match="junk.npz"):
        SegmentClassifier.load(not_npz)


def test_train_rejects_bad_input(data):
    (x, y), _ = data
    with pytest.raises(ValueError, match="544"):
        train(x[:, :100], y, SegmentClassifierConfig(), np.random.default_rng(0))
    with pytest.raises(ValueError, match="classifier"):
        train(x, y, SegmentClassifierConfig(classifier="svm"), np.random.default_rng(0))
    with pytest.raises(ValueError, match="labels"):
        train(x, y[:-1], SegmentClassifierConfig(), np.random.default_rng(0))


def test_route_poses_labels_and_jitter(world):
    route = world.route("PROF")
    s, poses, labels = route_poses(world, "PROF", 10.0, offset_m=3.0)
    assert s[0] == 3.0 and np.allclose(np.diff(s), 10.0) and s[-1] < route.length
    for si, (x, y, yaw), label in zip(s, poses, labels, strict=True):
        s_proj, lateral, k, _ = route.project(np.array([x, y]))
        assert abs(s_proj - si) < 1e-6 and abs(lateral) < 1e-6
        assert yaw == route.point_at(si)[1]
        assert label == route.segments[k]
    j1 = route_poses(world, "PROF", 10.0, rng=np.random.default_rng(7), jitter_lateral_m=0.5,
                     jitter_heading_rad=0.1)[1]
    j2 = route_poses(world, "PROF", 10.0, rng=np.random.default_rng(7), jitter_lateral_m=0.5,
                     jitter_heading_rad=0.1)[1]
    assert np.array_equal(j1, j2)
    lateral = route.project(j1[:, :2])[1]
    centre = route_poses(world, "PROF", 10.0)[1]
    assert np.allclose(np.hypot(*(j1[:, :2] - centre[:, :2]).T), np.abs(lateral), atol=1e-6)
    assert 0.3 < np.std(lateral) < 0.7 and 0.06 < np.std(j1[:, 2] - centre[:, 2]) < 0.14
    with pytest.raises(ValueError, match="rng"):
        route_poses(world, "PROF", 10.0, jitter_lateral_m=0.5)


class _PoseStamps:
    """A ``FrameRenderer`` without Drake: each frame holds the index of its call and its time."""

    image_shape = (2, 3, 3)

    def __init__(self) -> None:
        self.calls: list[tuple[float, float, float, float | None]] = []

    def render(self, x: float, y: float, yaw: float, t: float | None = None) -> np.ndarray:
        self.calls.append((x, y, yaw, t))
        return np.full(self.image_shape, len(self.calls), np.uint8)


def test_render_route_frames_renders_each_pose_with_the_given_renderer(world):
    renderer = _PoseStamps()
    progress: list[tuple[int, int]] = []
    frames = render_route_frames(world, "PROF", 10.0, renderer, seed=0, offset_m=3.0,
                                 speed_mps=2.0, progress=lambda done, n: progress.append((done, n)))
    s, poses, labels = route_poses(world, "PROF", 10.0, offset_m=3.0)
    n = len(s)
    assert frames.images.shape == (n, 2, 3, 3)
    assert [int(im[0, 0, 0]) for im in frames.images] == list(range(1, n + 1))
    assert np.array_equal(np.array([c[:3] for c in renderer.calls]), poses)
    assert [c[3] for c in renderer.calls] == pytest.approx((s - 3.0) / 2.0)
    assert frames.segment_ids == labels and progress[-1] == (n, n)
