"""Salient landmark matching (§3.1, Eqs. 2-3, Fig. 4): similarity, SIFT checks, database, search.

The end-to-end tests build the database from one drive along ATHL (1 m
spacing, route centre, training light, empty campus) and query it with a
second drive: positions 0.5 m further on, lateral and heading jitter, late
afternoon light and a low crowd.
"""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.common.value import Value
from pydrake.systems.analysis import Simulator

from beobot_drake.diagrams.pose_renderer import PoseRenderer
from beobot_drake.messages import (
    LandmarkMatch,
    LocationEstimate,
    Odometry,
    SegmentLikelihood,
    Stamped,
)
from beobot_drake.perception.features_config import FeaturesConfig
from beobot_drake.perception.front_end import compute_visual_features
from beobot_drake.perception.landmark_config import LandmarkConfig, SiftConfig
from beobot_drake.perception.landmark_database import (
    LandmarkDatabase,
    LandmarkDatabaseError,
    build_landmark_database,
    database_from_frames,
)
from beobot_drake.perception.landmark_matcher import match_landmark, search_order
from beobot_drake.perception.region_keypoints import (
    RegionKeypoints,
    affine_alignment,
    align_regions,
    match_descriptors,
)
from beobot_drake.perception.salient_similarity import sf_prox, sf_sim, sf_sim_matrix
from beobot_drake.perception.training_frames import TrainingFrames, render_route_frames
from beobot_drake.systems.landmark_matcher import LandmarkMatcher
from beobot_drake.timing_config import Latency, Timing
from beobot_drake.timing_trace import TimingTrace

ROUTE = "ATHL"
# Measured recall on this drive pair is 0.27 (precision 1.0); the paper reports about 0.20.
RECALL_FLOOR = 0.20


@dataclasses.dataclass
class Drives:
    db: LandmarkDatabase
    queries: list
    truth_s: np.ndarray
    route: object
    train: TrainingFrames
    train_features: list


@pytest.fixture(scope="module")
def drives(world) -> Drives:
    fc = FeaturesConfig()
    train = render_route_frames(world, ROUTE, 1.0, PoseRenderer(world, lighting="training",
                                                                route=ROUTE), seed=0)
    test = render_route_frames(world, ROUTE, 1.0,
                               PoseRenderer(world, lighting="late_afternoon", crowd="low",
                                            route=ROUTE, seed=1),
                               seed=1, offset_m=0.5, jitter_lateral_m=0.3,
                               jitter_heading_rad=0.03)
    train_features = [compute_visual_features(im, 0.0, fc) for im in train.images]
    queries = [compute_visual_features(im, float(i), fc) for i, im in enumerate(test.images)]
    db = build_landmark_database(train, train_features, LandmarkConfig())
    route = world.route(ROUTE)
    truth_s = route.project(test.poses[:, :2])[0]
    return Drives(db, queries, truth_s, route, train, train_features)


def _belief(route, s: float, spread: float) -> LocationEstimate:
    (x, y), _ = route.point_at(s)
    k, frac = route.segment_at(s)
    return LocationEstimate(stamp=0.0, segment=int(k), fraction=float(frac), s=s, x=float(x),
                            y=float(y), spread=spread, valid=True)


def _errors(d: Drives, prior_sigma: float | None, seed: int = 0):
    """(matched-location error incl. the view offset, error of the landmark position alone)."""
    rng = np.random.default_rng(seed)
    corrected, raw = [], []
    for q, s in zip(d.queries, d.truth_s, strict=True):
        belief = None
        if prior_sigma is not None:
            noisy = float(np.clip(s + rng.normal(0.0, prior_sigma), 0.0, d.route.length))
            belief = _belief(d.route, noisy, prior_sigma)
        m = match_landmark(q, d.db, LandmarkConfig(), location=belief)
        if m is not None:
            corrected.append(d.db.s[m.landmark] + m.view_offset_m - s)
            raw.append(d.db.s[m.landmark] - s)
    return np.abs(corrected), np.abs(raw)


# ---- Eqs. 2-3 -------------------------------------------------------------------------------
def test_sf_sim_is_one_minus_rms_difference() -> None:
    rng = np.random.default_rng(0)
    a = rng.uniform(0, 1, 1050)
    assert sf_sim(a, a) == pytest.approx(1.0)
    assert sf_sim(np.zeros(1050), np.full(1050, 0.25)) == pytest.approx(0.75)
    # Half the features differ by 0.5: RMS = sqrt(0.5 * 0.25).
    b = a.copy()
    b[:525] += 0.5
    assert sf_sim(a, b) == pytest.approx(1.0 - math.sqrt(0.125))
    with pytest.raises(ValueError, match="equal length"):
        sf_sim(a, a[:10])


def test_sf_sim_matrix_equals_pairwise() -> None:
    rng = np.random.default_rng(1)
    q, v = rng.uniform(0, 1, (3, 1050)), rng.uniform(0, 1, (5, 1050))
    m = sf_sim_matrix(q, v)
    assert m.shape == (3, 5)
    for i in range(3):
        for j in range(5):
            assert m[i, j] == pytest.approx(sf_sim(q[i], v[j]), abs=1e-5)


def test_sf_prox_is_pixel_distance_over_diagonal() -> None:
    assert sf_prox((10, 20), (10, 20)) == pytest.approx(1.0)
    # η = 200 px for 160x120: 10 px apart is exactly the 0.95 threshold.
    assert sf_prox((10, 20), (16, 28)) == pytest.approx(0.95)
    assert sf_prox((0, 0), (160, 120)) == pytest.approx(0.0)
    with pytest.raises(ValueError, match="points"):
        sf_prox((1, 2, 3), (1, 2))


# ---- SIFT matching and the affine check -------------------------------------------------------
def _keypoints(rng: np.random.Generator, n: int) -> RegionKeypoints:
    return RegionKeypoints(rng.uniform(0, 53, (n, 2)).astype(np.float32),
                           rng.integers(0, 256, (n, 128)).astype(np.uint8))


def test_similarity_transformed_keypoints_align_with_their_scale() -> None:
    rng = np.random.default_rng(2)
    a = _keypoints(rng, 20)
    scale, shift = 1.1, np.array([4.0, -3.0])
    moved = (a.points * scale + shift).astype(np.float32)
    b = RegionKeypoints(moved[::-1].copy(), a.descriptors[::-1].copy())
    found = align_regions(a, b, SiftConfig(), min_inliers=3)
    assert found is not None and found.inliers == 20
    assert found.scale == pytest.approx(scale, rel=1e-3)
    assert found.apply((10.0, 10.0)) == pytest.approx(np.array([10 * scale, 10 * scale]) + shift,
                                                      abs=1e-2)


def test_affine_check_rejects_random_keypoint_sets() -> None:
    rng = np.random.default_rng(3)
    accepted = sum(affine_alignment(rng.uniform(0, 53, (8, 2)), rng.uniform(0, 53, (8, 2)),
                                    SiftConfig(), min_inliers=3) is not None
                   for _ in range(300))
    assert accepted <= 6  # at most 2% chance fits


def test_affine_check_rejects_a_rolled_view_and_too_few_matches() -> None:
    rng = np.random.default_rng(4)
    p = rng.uniform(0, 53, (12, 2))
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    rolled = p @ np.array([[c, s], [-s, c]])
    assert affine_alignment(p, rolled, SiftConfig(), min_inliers=3) is None
    assert affine_alignment(p, p + 1.0, SiftConfig(), min_inliers=3) is not None
    assert affine_alignment(p[:2], p[:2] + 1.0, SiftConfig(), min_inliers=3) is None


def test_ratio_test_keeps_distinct_and_drops_ambiguous_descriptors() -> None:
    rng = np.random.default_rng(5)
    d = rng.integers(0, 256, (10, 128)).astype(np.uint8)
    perm = rng.permutation(10)
    ia, ib = match_descriptors(d, d[perm], ratio=0.8)
    assert len(ia) == 10 and np.array_equal(perm[ib], ia)
    twins = np.concatenate([d[:1], d[:1], d[1:]])  # d[0] twice: its nearest two tie
    ia, ib = match_descriptors(d, twins, ratio=0.8)
    assert 0 not in ia and len(ia) == 9


# ---- database and search --------------------------------------------------------------------
def test_database_has_about_one_landmark_per_metre(drives: Drives) -> None:
    db = drives.db
    assert len(db) >= 0.8 * drives.route.length
    assert np.all(np.diff(db.s) > 0.5)
    assert set(db.segment_ids.tolist()) == set(drives.route.segments)
    assert np.all(1.0 / db.inv_depth <= LandmarkConfig().max_landmark_depth_m)
    counts = np.diff(db.kp_start)
    assert counts.min() >= LandmarkConfig().min_db_keypoints


def test_database_from_frames_computes_the_features(drives: Drives) -> None:
    n = 12
    part = dataclasses.replace(drives.train, images=drives.train.images[:n],
                               segment_ids=drives.train.segment_ids[:n], s=drives.train.s[:n],
                               poses=drives.train.poses[:n])
    calls = []
    db = database_from_frames(part, FeaturesConfig(), LandmarkConfig(),
                              progress=lambda done, total: calls.append((done, total)))
    direct = build_landmark_database(part, drives.train_features[:n], LandmarkConfig())
    assert len(db) == len(direct) >= n // 2
    # Float reductions in the front end may differ in the last bits between runs.
    np.testing.assert_allclose(db.vectors, direct.vectors, atol=1e-4)
    np.testing.assert_array_equal(db.s, direct.s)
    assert calls[-1] == (n, n)


def test_second_drive_precision_recall_and_location_error(drives: Drives) -> None:
    err, raw = _errors(drives, prior_sigma=3.0)
    recall = len(err) / len(drives.queries)
    precision = float(np.mean(err <= 2.0))
    print(f"\nlandmarks: {len(drives.db)}, queries: {len(drives.queries)}, matches: {len(err)}, "
          f"recall {recall:.3f}, precision (within 2 m) {precision:.3f}; matched-location error "
          f"median {np.median(err):.2f} m, p95 {np.percentile(err, 95):.2f} m, max "
          f"{err.max():.2f} m; landmark position alone: median {np.median(raw):.2f} m, max "
          f"{raw.max():.2f} m")
    assert recall >= RECALL_FLOOR
    assert precision >= 0.99
    assert np.percentile(err, 95) <= 2.0
    # The scale-based view offset brings the location closer than the landmark position.
    assert np.median(err) < np.median(raw)


def test_checks_alone_are_precise_without_a_location_prior(drives: Drives) -> None:
    err, _ = _errors(drives, prior_sigma=None)
    precision = float(np.mean(err <= 2.0))
    print(f"\nno prior: {len(err)} matches, precision (within 2 m) {precision:.3f}")
    assert len(err) >= RECALL_FLOOR * len(drives.queries)
    assert precision >= 0.97


def test_search_order_follows_belief_and_segment_output(drives: Drives) -> None:
    db, cfg = drives.db, LandmarkConfig()
    k = len(db) // 2
    order = search_order(db, cfg, location=_belief(drives.route, float(db.s[k]), 1.0))
    assert order[0] == k
    d = np.hypot(*(db.xy[order[:20]] - db.xy[k]).T)
    assert np.all(np.diff(d) >= -1e-9)
    segs = tuple(drives.route.segments)
    probs = np.full(len(segs), 0.01)
    probs[2] = 1.0 - 0.01 * (len(segs) - 1)
    lik = SegmentLikelihood(stamp=0.0, segment_ids=segs, probs=probs)
    first = search_order(db, cfg, segment_likelihood=lik)
    n = int(np.sum(db.segment_ids == segs[2]))
    assert np.all(db.segment_ids[first[:n]] == segs[2])
    # An invalid belief is ignored.
    stale = dataclasses.replace(_belief(drives.route, float(db.s[k]), 1.0), valid=False)
    assert np.array_equal(search_order(db, cfg, location=stale), np.arange(len(db)))


def test_search_stops_at_the_first_match_and_obeys_the_cutoff(drives: Drives) -> None:
    cfg = LandmarkConfig()
    hits = [(q, s) for q, s in zip(drives.queries, drives.truth_s, strict=True)
            if match_landmark(q, drives.db, cfg) is not None][:5]
    assert hits
    for q, s in hits:
        m = match_landmark(q, drives.db, cfg, location=_belief(drives.route, float(s), 1.0))
        assert m is not None and m.comparisons <= 10
        assert m.sf_sim > cfg.sfsim_threshold and m.sf_prox > cfg.sfprox_threshold
        assert m.inliers >= cfg.min_scale_inliers
        assert match_landmark(q, drives.db, dataclasses.replace(cfg, max_sift_checks=0)) is None


def test_database_save_load_round_trip(drives: Drives, tmp_path) -> None:
    path = tmp_path / "landmarks.npz"
    drives.db.save(path)
    loaded = LandmarkDatabase.load(path)
    for name in ("ids", "segment_ids", "routes", "s", "xy", "vectors", "points", "boxes",
                 "inv_depth", "kp_start", "kp_points", "kp_descriptors"):
        assert np.array_equal(getattr(loaded, name), getattr(drives.db, name)), name
    cfg = LandmarkConfig()
    for q in drives.queries[:40]:
        assert match_landmark(q, loaded, cfg) == match_landmark(q, drives.db, cfg)


def test_database_load_errors_name_file_and_field(drives: Drives, tmp_path) -> None:
    path = tmp_path / "landmarks.npz"
    drives.db.save(path)
    with np.load(path) as data:
        arrays = dict(data)
    del arrays["inv_depth"]
    np.savez(tmp_path / "missing.npz", **arrays)
    with pytest.raises(LandmarkDatabaseError, match=r"missing\.npz.*inv_depth"):
        LandmarkDatabase.load(tmp_path / "missing.npz")
    with np.load(path) as data:
        arrays = dict(data)
    arrays["xy"] = arrays["xy"][:, :1]
    np.savez(tmp_path / "shape.npz", **arrays)
    with pytest.raises(LandmarkDatabaseError, match=r"shape\.npz: field xy has shape"):
        LandmarkDatabase.load(tmp_path / "shape.npz")
    with pytest.raises(LandmarkDatabaseError, match="nothing.npz"):
        LandmarkDatabase.load(tmp_path / "nothing.npz")


def test_concatenated_databases_are_renumbered(drives: Drives) -> None:
    both = LandmarkDatabase.concatenate([drives.db, drives.db])
    assert len(both) == 2 * len(drives.db)
    assert np.array_equal(both.ids, np.arange(len(both)))
    k = len(drives.db) + 3
    assert np.array_equal(both.keypoints(k).descriptors, drives.db.keypoints(3).descriptors)


# ---- the Drake module -----------------------------------------------------------------------
def test_module_skips_while_busy_and_carries_the_offset(drives: Drives) -> None:
    cfg = LandmarkConfig()
    query = next(q for q in drives.queries if match_landmark(q, drives.db, cfg) is not None)
    expected = match_landmark(query, drives.db, cfg)
    query = dataclasses.replace(query, stamp=0.0)
    timing = Timing(period=1.0 / 30.0, latency=Latency(kind="normal", mean=3.0, std=0.5,
                                                        min=1.0), busy_policy="skip")
    trace = TimingTrace()
    system = LandmarkMatcher(database=drives.db, config=cfg, timing=timing, trace=trace, seed=0)
    sim = Simulator(system)
    ctx = sim.get_mutable_context()
    speed = 0.5
    system.GetInputPort("visual_features").FixValue(ctx, Value[object](Stamped(query, 0.0)))
    system.GetInputPort("odometry").FixValue(ctx, Value[object](Stamped(
        Odometry(stamp=0.0, heading=0.0, distance=0.0, x=0.0, y=0.0, v=speed, omega=0.0), 0.0)))
    sim.AdvanceTo(7.0)
    out = system.GetOutputPort("landmark_match").Eval(ctx)
    match = out.value
    assert isinstance(match, LandmarkMatch)
    assert match.landmark_id == int(drives.db.ids[expected.landmark])
    released = trace.released("landmark_matcher")
    assert 2 <= len(released) <= 4  # about one search per 3 s
    assert sum(r.status == "dropped" for r in trace.rows) > 100
    # The frame is from t = 0: offset = view offset + speed x (trigger - stamp + mean latency).
    last = released[-1]
    assert match.offset_m == pytest.approx(
        expected.view_offset_m + speed * (last.trigger_t + cfg.timing.latency.mean), abs=1e-6)


def test_module_that_finds_nothing_waits_its_miss_hold(drives: Drives) -> None:
    cfg = LandmarkConfig()
    blank = compute_visual_features(np.full((240, 320, 3), 128, np.uint8), 0.0, FeaturesConfig())
    timing = Timing(period=1.0 / 30.0, latency=Latency(kind="normal", mean=3.0, std=0.5,
                                                        min=1.0), busy_policy="skip")
    system = LandmarkMatcher(database=drives.db, config=cfg, timing=timing)
    calls = []
    original = system.compute

    def counting(t, inputs, memory, rng):
        result, after = original(t, inputs, memory, rng)
        if after != memory:
            calls.append(t)
        return result, after

    system.compute = counting
    sim = Simulator(system)
    system.GetInputPort("visual_features").FixValue(sim.get_mutable_context(),
                                                    Value[object](Stamped(blank, 0.0)))
    sim.AdvanceTo(7.0)
    assert system.GetOutputPort("landmark_match").Eval(sim.get_context()).value is None
    # Searches at 0, 0.5, 1.0, ... s: one per miss_hold_s, not one per frame.
    assert len(calls) == 14 and calls[1] - calls[0] == pytest.approx(cfg.miss_hold_s, abs=0.04)
