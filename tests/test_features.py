"""Low-level features, gist and salient regions on synthetic images (§3.1, Figs. 3-4)."""

import cv2
import numpy as np
import pytest
from pydrake.common.value import Value
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from beobot_drake.messages import Image, Stamped
from beobot_drake.perception.feature_maps import (
    INTENSITY,
    SUBCHANNELS,
    compute_feature_maps,
    opponent_channels,
)
from beobot_drake.perception.features_config import FeaturesConfig, SegmentClassifierConfig
from beobot_drake.perception.front_end import compute_visual_features
from beobot_drake.perception.gist import GIST_DIM, compute_gist, grid_average_matrix
from beobot_drake.perception.segment_classifier import train
from beobot_drake.systems.features import FeatureExtractor
from beobot_drake.systems.segment_classifier import SegmentClassifierSystem
from beobot_drake.timing_config import periodic

CONFIG = FeaturesConfig()
YY, XX = np.mgrid[0:120, 0:160]


def gray(v: np.ndarray) -> np.ndarray:
    return np.repeat(np.clip(v, 0, 255)[..., None], 3, axis=2).astype(np.uint8)


def stripes(angle_deg: float, period: float = 4.0) -> np.ndarray:
    """Bars at ``angle_deg`` (0 horizontal, 90 vertical, 45 rising to the right on screen)."""
    th = np.deg2rad(angle_deg)
    return gray(127.5 + 127.5 * np.cos(2 * np.pi * (XX * np.sin(th) + YY * np.cos(th)) / period))


def disk(img: np.ndarray, center: tuple[int, int], radius: int, color) -> np.ndarray:
    mask = cv2.circle(np.zeros(img.shape[:2], np.uint8), center, radius, 1, -1) > 0
    out = img.copy()
    out[mask] = color
    return out


def textured_background(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    noise = cv2.GaussianBlur(rng.normal(0, 12, (120, 160)), (0, 0), 2.0)
    return gray(110 + noise)


@pytest.mark.parametrize("angle", [0.0, 45.0, 90.0, 135.0])
def test_orientation_channel_prefers_its_orientation(angle):
    maps = compute_feature_maps(stripes(angle), CONFIG)
    energy = maps.levels[0][20:-20, 20:-20, 3:].mean(axis=(0, 1))
    best = int(np.argmax(energy))
    assert SUBCHANNELS[3 + best] == f"O{int(angle)}"
    # The orthogonal orientation barely responds.
    assert energy[(best + 2) % 4] < 0.05 * energy[best]


def test_colour_opponency_signs():
    def patch(rgb):
        return opponent_channels(np.full((120, 160, 3), rgb, np.uint8), CONFIG)[60, 80]

    rg, by = 0, 1
    assert patch((200, 20, 20))[rg] > 0.5
    assert patch((20, 200, 20))[rg] < -0.5
    assert patch((20, 20, 200))[by] > 0.5
    assert patch((200, 200, 20))[by] < -0.5
    # Grey has no hue; black is below the intensity floor.
    assert np.allclose(patch((120, 120, 120))[:2], 0.0, atol=1e-6)
    assert np.allclose(patch((0, 0, 0)), 0.0)


def test_center_surround_peaks_on_a_blob():
    img = disk(gray(np.full((120, 160), 30.0)), (50, 70), 8, (230, 230, 230))
    maps = compute_feature_maps(img, CONFIG)
    assert maps.pairs == ((2, 5), (2, 6), (3, 6), (3, 7), (4, 7), (4, 8))
    for (c, _), m in zip(maps.pairs, maps.center_surround, strict=True):
        assert m.shape == maps.levels[c].shape
        cs = m[..., INTENSITY]
        row, col = np.unravel_index(np.argmax(cs), cs.shape)
        scale = 2 ** c
        # The peak lies on the blob (within one cell of level c) and far corners are quiet.
        assert np.hypot((col + 0.5) * scale - 50, (row + 0.5) * scale - 70) <= 8 + scale
        assert cs[0, -1] < 0.1 * cs.max()


def test_grid_average_matrix_is_an_area_average():
    w = grid_average_matrix(4, 10)
    assert np.allclose(w.sum(axis=1), 1.0)
    assert np.allclose(w @ np.arange(10.0), [0.8, 3.2, 5.8, 8.2])


def test_gist_is_544_d_deterministic_and_laid_out_as_documented():
    horizontal = compute_feature_maps(stripes(0.0), CONFIG)
    g = compute_gist(horizontal, CONFIG)
    assert g.shape == (GIST_DIM,) and g.dtype == np.float32
    assert np.array_equal(g, compute_gist(compute_feature_maps(stripes(0.0), CONFIG), CONFIG))
    # Level 0 orientation maps come first: 0 deg bars light up the 0 deg block only.
    blocks = g[:64].reshape(4, 16).mean(axis=1)
    assert np.argmax(blocks) == 0 and blocks[2] < 0.05 * blocks[0]
    vertical = compute_gist(compute_feature_maps(stripes(90.0), CONFIG), CONFIG)
    assert vertical[:64].reshape(4, 16).mean(axis=1).argmax() == 2
    # A grey image has no colour, so its 12 colour maps (after 16 orientation maps) are zero.
    flat = compute_gist(compute_feature_maps(gray(np.full((120, 160), 90.0)), CONFIG), CONFIG)
    assert np.allclose(flat[16 * 16:28 * 16], 0.0)


@pytest.mark.parametrize("center", [(120, 30), (35, 85), (80, 60)])
def test_salient_point_lands_on_the_salient_blob(center):
    img = disk(textured_background(1), center, 9, (220, 30, 30))
    regions = compute_visual_features(img, 0.0, CONFIG).regions
    assert len(regions) >= 1
    x, y = regions[0].point
    assert np.hypot(x - center[0], y - center[1]) <= 9 + 4  # disk radius + one saliency cell
    assert regions[0].saliency == max(r.saliency for r in regions)


def test_regions_are_a_third_of_the_image_and_inhibition_of_return_spreads_them():
    img = textured_background(2)
    for center, color in (((30, 30), (220, 30, 30)), ((130, 90), (30, 30, 220)),
                          ((130, 25), (230, 230, 30)), ((30, 95), (30, 200, 30))):
        img = disk(img, center, 8, color)
    regions = compute_visual_features(img, 0.0, CONFIG).regions
    assert len(regions) == CONFIG.num_regions
    for r in regions:
        x0, y0, x1, y1 = r.box
        assert 0 <= x0 < x1 <= 160 and 0 <= y0 < y1 <= 120
        assert abs((x1 - x0) - 160 / 3) <= 1 and abs((y1 - y0) - 120 / 3) <= 1
        assert x0 <= r.point[0] < x1 and y0 <= r.point[1] < y1
    ior = CONFIG.ior_radius_fraction * 160
    points = np.array([r.point for r in regions], float)
    d = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    assert d[np.triu_indices(len(points), 1)].min() > ior - 4
    # The four coloured blobs are the four winners.
    centers = np.array([(30, 30), (130, 90), (130, 25), (30, 95)], float)
    nearest = np.hypot(*(points[:, None, :] - centers[None]).transpose(2, 0, 1)).min(axis=1)
    assert np.all(nearest <= 8 + 4)


def test_salient_feature_vector_is_1050_d_and_local():
    img = disk(textured_background(3), (40, 40), 9, (220, 30, 30))
    f = compute_visual_features(img, 0.0, CONFIG)
    v = f.regions[0].feature_vector
    assert v.shape == (1050,) and np.all(np.isfinite(v))
    assert v.min() >= 0.0 and v.max() <= 1.0 + 1e-6
    # RG block (first 6 x 25 values) is strong at a red blob; the same blob moved gives
    # the same vector (the vector describes the region, not where it is).
    assert v[:150].max() > 0.5
    moved = compute_visual_features(disk(textured_background(3), (120, 80), 9, (220, 30, 30)),
                                    0.0, CONFIG).regions[0].feature_vector
    other = compute_visual_features(disk(textured_background(3), (120, 80), 9, (30, 30, 220)),
                                    0.0, CONFIG).regions[0].feature_vector
    assert np.linalg.norm(v - moved) < 0.5 * np.linalg.norm(v - other)


def test_front_end_scales_the_camera_frame_and_keeps_the_stamp():
    frame = cv2.resize(disk(textured_background(4), (80, 60), 9, (220, 30, 30)), (320, 240))
    f = compute_visual_features(frame, 12.5, CONFIG)
    assert f.stamp == 12.5
    assert f.image_small.shape == (120, 160, 3) and f.image_small.dtype == np.uint8
    assert f.gist.shape == (GIST_DIM,)
    with pytest.raises(ValueError, match="uint8"):
        compute_visual_features(frame.astype(np.float32), 0.0, CONFIG)


def test_feature_and_classifier_systems_publish_stamped_outputs():
    frames = [disk(textured_background(5), (40 + 40 * k, 60), 9, (220, 30, 30))
              for k in range(3)]
    gists = [compute_visual_features(f, 0.0, CONFIG).gist for f in frames]
    rng = np.random.default_rng(0)
    x = np.concatenate([g + rng.normal(0, 1e-3, (5, GIST_DIM)) for g in gists])
    labels = [s for s in ("A", "B", "C") for _ in range(5)]
    classifier = train(x, labels, SegmentClassifierConfig(pca_dims=5), rng)

    b = DiagramBuilder()
    image = Image(stamp=0.0, rgb=cv2.resize(frames[1], (320, 240)))
    src = b.AddSystem(ConstantValueSource(Value[object](image)))
    feat = b.AddSystem(FeatureExtractor(config=CONFIG, timing=periodic(30.0, 0.025)))
    seg = b.AddSystem(SegmentClassifierSystem(classifier=classifier,
                                              timing=periodic(30.0, 0.0005, offset=0.027)))
    b.Connect(src.get_output_port(), feat.GetInputPort("camera_image"))
    b.Connect(feat.GetOutputPort("visual_features"), seg.GetInputPort("visual_features"))
    sim = Simulator(b.Build())
    sim.AdvanceTo(0.05)
    ctx = sim.get_context()
    out = seg.GetOutputPort("segment_likelihood").Eval(seg.GetMyContextFromRoot(ctx))
    assert isinstance(out, Stamped) and out.stamp == 0.0
    assert out.value.segment_ids == ("A", "B", "C")
    assert np.isclose(out.value.probs.sum(), 1.0) and np.argmax(out.value.probs) == 1
    vf = feat.GetOutputPort("visual_features").Eval(feat.GetMyContextFromRoot(ctx))
    assert vf.value.gist.shape == (GIST_DIM,) and len(vf.value.regions) >= 1
