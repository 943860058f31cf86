"""Road recognition stages on synthetic images with known lines (§3.2.1, Eqs. 5-6, Figs. 7-8)."""

import math

import cv2
import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed

from beobot_drake.analysis.road_overlay import draw_road_overlay
from beobot_drake.perception.road.edges import (
    canny_edges,
    compute_edge_map,
    edge_map_from_edges,
)
from beobot_drake.perception.road.line_tracker import LineTracker, TrackerState
from beobot_drake.perception.road.road_config import RoadConfig, validate_road_config
from beobot_drake.perception.road.road_lines import (
    fit_points,
    group_segments,
    line_fitness,
    recognize_road,
    x_at_row,
)
from beobot_drake.perception.road.road_messages import RoadLines
from beobot_drake.perception.road.segment_filter import road_segment_mask
from beobot_drake.perception.road.vanishing_point import refine_vp, vote_vp

W, H = 320, 240
CFG = RoadConfig()
HORIZON = CFG.geometry.horizon_row
SUPPORT = CFG.geometry.support_row


def road_image(vp_x: float, bottoms: tuple[float, float], ss: int = 4) -> np.ndarray:
    """A bright road between two lines from (vp_x, HORIZON) to (x, H - 1), anti-aliased."""
    ys, xs = np.mgrid[0:H * ss, 0:W * ss]
    x = (xs + 0.5) / ss - 0.5
    y = (ys + 0.5) / ss - 0.5
    frac = (y - HORIZON) / (H - 1 - HORIZON)
    left = vp_x + frac * (bottoms[0] - vp_x)
    right = vp_x + frac * (bottoms[1] - vp_x)
    road = (y > HORIZON) & (x > left) & (x < right)
    big = np.where(road, 170, 60).astype(np.uint8)
    gray = cv2.resize(big, (W, H), interpolation=cv2.INTER_AREA)
    return np.repeat(gray[:, :, None], 3, axis=2)


def line_through_vp(vp_x: float, x_bottom: float, y0: float, y1: float) -> np.ndarray:
    """Segment (x1, y1, x2, y2) between rows y0 and y1 of the line from the VP to x_bottom."""
    def x(y: float) -> float:
        return vp_x + (y - HORIZON) / (H - 1 - HORIZON) * (x_bottom - vp_x)
    return np.array([x(y0), y0, x(y1), y1])


def edges_with_lines(lines: list[tuple[float, float]], vp_x: float) -> np.ndarray:
    """uint8 edge image with 1-px lines from the horizon support row to the bottom."""
    img = np.zeros((H, W), dtype=np.uint8)
    for xb, _ in lines:
        s = line_through_vp(vp_x, xb, SUPPORT, H - 1)
        cv2.line(img, (int(round(s[0])), int(round(s[1]))), (int(round(s[2])), int(round(s[3]))),
                 255, 1)
    return img


# ---- VP voting (Eqs. 5-6) -------------------------------------------------------

def test_one_segment_votes_eq5_for_candidates_within_the_window() -> None:
    seg = line_through_vp(185.0, 40.0, 150.0, 200.0)[None, :]
    vote = vote_vp(seg, HORIZON, W, CFG.full.voting)
    length = math.hypot(seg[0, 2] - seg[0, 0], seg[0, 3] - seg[0, 1])
    assert len(vote.candidates) == 25 and vote.candidates[0] == -80 and vote.candidates[-1] == 400
    expected = np.zeros(25)
    expected[list(vote.candidates).index(180.0)] = (1 - 5.0 / 40.0) * length
    np.testing.assert_allclose(vote.votes, expected, atol=1e-9)


def test_segments_through_a_known_vp_win_the_vote_and_refine_to_it() -> None:
    vp = 173.2
    rng = np.random.default_rng(1)
    true = [line_through_vp(vp, xb, y0, y0 + 30) for xb, y0 in
            zip((-60, 20, 280, 390, 330), (150, 170, 160, 200, 145), strict=True)]
    clutter = [np.array([x, y, x + 15, y + 12]) for x, y in rng.uniform((0, 140), (300, 230),
                                                                        (8, 2))]
    segs = np.array(true + clutter)
    vote = vote_vp(segs, HORIZON, W, CFG.full.voting)
    assert vote.x == 180.0
    assert vote.support[:5].all()
    crossings = np.array([s[0] + (HORIZON - s[1]) * (s[2] - s[0]) / (s[3] - s[1])
                          for s in segs[:5]])
    assert refine_vp(crossings, np.ones(5)) == pytest.approx(vp, abs=1e-6)


def test_the_prior_from_the_previous_vp_breaks_a_tie_eq6() -> None:
    a = [line_through_vp(100.0, xb, 150, 200) for xb in (-50, 250)]
    b = [line_through_vp(220.0, xb, 150, 200) for xb in (70, 370)]
    segs = np.array(a + b)
    assert vote_vp(segs, HORIZON, W, CFG.full.voting, prev_x=230.0).x == 220.0
    assert vote_vp(segs, HORIZON, W, CFG.full.voting, prev_x=90.0).x == 100.0


def test_segment_filter_drops_high_vertical_and_horizontal_segments() -> None:
    segs = np.array([[100, 150, 60, 200],    # road-like: kept
                     [100, 100, 60, 150],    # starts above the horizon
                     [100, 125, 90, 135],    # never below the support line
                     [100, 150, 101, 200],   # near vertical
                     [100, 200, 160, 205]],  # near horizontal
                    dtype=float)
    mask = road_segment_mask(segs, HORIZON, SUPPORT, CFG.full.segments)
    assert mask.tolist() == [True, False, False, False, False]


# ---- line extraction and fitness ------------------------------------------------

def test_least_squares_line_is_exact_on_exact_points() -> None:
    y = np.linspace(140, 239, 30)
    m, c = fit_points(np.column_stack([-1.7 * y + 400.0, y]))
    assert m == pytest.approx(-1.7) and c == pytest.approx(400.0)


def test_segments_group_into_lines_by_distance_and_straddling() -> None:
    main = line_through_vp(160.0, 20.0, 150, 239)
    piece = line_through_vp(160.0, 20.0, 140, 148)
    m = (main[2] - main[0]) / (main[3] - main[1])
    nx = 1.0 / math.sqrt(1 + m * m)  # unit column offset -> perpendicular distance
    straddle = np.array([main[0] - 6 / nx, main[1], main[0] + 0.3 * (main[2] - main[0])
                         + 6 / nx, main[1] + 0.3 * (main[3] - main[1])])
    same_side = straddle.copy()
    same_side[2] -= 12 / nx
    other = line_through_vp(160.0, 300.0, 150, 239)
    groups = group_segments(np.array([main, piece, straddle, same_side, other]), CFG.full.lines)
    members = sorted(sorted(g[2].tolist()) for g in groups)
    assert [0, 1, 2] in members and [4] in members and [3] in members


def test_fitness_is_high_on_a_line_and_zero_on_texture_gaps_and_short_lines() -> None:
    edges = edges_with_lines([(30.0, 0)], 160.0)
    em = edge_map_from_edges(edges, 0.0)
    line = np.array([30.0, H - 1, 160 + (SUPPORT - HORIZON) / (H - 1 - HORIZON) * (30 - 160),
                     SUPPORT])
    assert line_fitness(em, line, CFG.full.lines) > 0.95
    dashed = edges.copy()
    dashed[np.arange(H) % 8 < 5] = 0  # runs of 3 rows: shorter than 5 px
    assert line_fitness(edge_map_from_edges(dashed, 0.0), line, CFG.full.lines) < 0.3
    rng = np.random.default_rng(0)
    noise = np.where(rng.random((H, W)) < 0.5, 255, 0).astype(np.uint8)
    assert line_fitness(edge_map_from_edges(noise, 0.0), line, CFG.full.lines) == 0.0
    f = 0.25  # the first quarter of the line: 37 px, not more than 50
    short = np.array([line[2] + f * (line[0] - line[2]), SUPPORT + f * (H - 1 - SUPPORT),
                      line[2], SUPPORT])
    assert math.hypot(short[0] - short[2], short[1] - short[3]) <= 50.0
    assert line_fitness(em, short, CFG.full.lines) == 0.0


@pytest.mark.parametrize("vp_x, bottoms", [(173.3, (10.0, 300.0)), (121.7, (-90.0, 262.0)),
                                           (205.0, (64.0, 420.0))])
def test_full_pipeline_recovers_known_road_edges_and_vp(vp_x: float,
                                                        bottoms: tuple[float, float]) -> None:
    rgb = road_image(vp_x, bottoms)
    road = recognize_road(compute_edge_map(rgb, 1.0, CFG.canny), CFG.geometry, CFG.full,
                          CFG.tracking)
    assert road.stamp == 1.0 and road.has_vp
    assert abs(road.vp[0] - vp_x) <= 2.0
    assert len(road.lines) == 2
    for xb in bottoms:
        want = line_through_vp(vp_x, xb, SUPPORT, H - 1)
        k = int(np.argmin(np.abs(x_at_row(road.lines, H - 1) - want[2])))
        assert x_at_row(road.lines[k], SUPPORT) == pytest.approx(want[0], abs=1.0)
        assert x_at_row(road.lines[k], H - 1) == pytest.approx(want[2], abs=1.0)


def test_a_painted_stripe_gives_a_line_on_one_of_its_edges() -> None:
    """A stripe's two edges group into one least-squares line between them: it must be snapped."""
    vp_x, edges_at_bottom = 160.0, (60.0, 66.0)
    road = recognize_road(compute_edge_map(road_image(vp_x, edges_at_bottom), 0.0, CFG.canny),
                          CFG.geometry, CFG.full, CFG.tracking)
    assert len(road.lines) >= 1
    for line in road.lines:
        assert min(abs(x_at_row(line, H - 1) - xb) for xb in edges_at_bottom) <= 1.5
    assert abs(road.vp[0] - vp_x) <= 2.0


def test_canny_rejects_a_grey_image_with_a_clear_error() -> None:
    with pytest.raises(ValueError, match="uint8 \\(H, W, 3\\)"):
        canny_edges(np.zeros((H, W), dtype=np.uint8), CFG.canny)


# ---- tracking (Fig. 8) and forward projection ----------------------------------

def _full(stamp: float, vp_x: float, bottoms: list[float]) -> RoadLines:
    lines = []
    for xb in bottoms:
        s = line_through_vp(vp_x, xb, SUPPORT, H - 1)
        lines.append([s[2], s[3], s[0], s[1]])
    return RoadLines(stamp=stamp, vp=(vp_x, HORIZON), lines=np.array(lines),
                     scores=np.ones(len(lines)), ids=np.full(len(lines), -1),
                     horizon_row=HORIZON, width=W, height=H)


def test_tracker_follows_a_moving_vp_and_lines_go_live_after_six_good_frames() -> None:
    tracker = LineTracker(CFG.geometry, CFG.tracking, CFG.full.lines)
    state = TrackerState()
    bottoms = [20.0, 290.0]
    for k in range(30):
        vp = 150.0 + 1.5 * k
        em = edge_map_from_edges(edges_with_lines([(b + 1.0 * k, 0) for b in bottoms], vp),
                                 k / 30)
        full = _full(em.stamp, vp, [b + 1.0 * k for b in bottoms]) if k == 0 else None
        state, out = tracker.step(state, em, full)
        if k < 5:
            assert len(out.lines) == 0  # tentative lines are not output ...
            assert out.vp[0] == pytest.approx(150.0)  # ... but the fresh full VP is
        else:
            assert sorted(out.ids.tolist()) == [0, 1]
            assert abs(out.vp[0] - vp) < 1.5


def test_late_full_lines_are_projected_through_the_frames_they_missed() -> None:
    """Lines move 8 px a frame: two frames late they are 16 px off, beyond the +-10 px search."""
    tracker = LineTracker(CFG.geometry, CFG.tracking, CFG.full.lines)
    state = TrackerState()
    frames = []
    for k in range(3):
        bottoms = [40.0 + 8 * k, 260.0 + 8 * k]
        frames.append((edge_map_from_edges(edges_with_lines([(b, 0) for b in bottoms], 160.0),
                                           k / 30), bottoms))
    state, _ = tracker.step(state, frames[0][0], None)
    state, _ = tracker.step(state, frames[1][0], None)
    state, out = tracker.step(state, frames[2][0], _full(0.0, 160.0, frames[0][1]))
    assert len(state.tracks) == 2
    for track in state.tracks:
        assert min(abs(track.points[0] - b) for b in frames[2][1]) <= 1.0
    assert state.full_stamp == 0.0 and out.stamp == frames[2][0].stamp


# ---- overlay (Fig. 16) and config ------------------------------------------------

def test_overlay_draws_vp_lines_and_lateral_stub_on_a_copy() -> None:
    rgb = np.full((H, W, 3), 128, dtype=np.uint8)
    road = _full(0.0, 150.0, [20.0, 300.0])
    out = draw_road_overlay(rgb, road, lateral_px=-40.0)
    assert (rgb == 128).all() and out.shape == rgb.shape
    assert tuple(out[int(HORIZON), 150]) == (0, 220, 0)  # green VP disk
    assert out[H - 5, int(0.5 * (W - 1) - 40), 2] == 255  # blue stub, shifted left
    line_px = out[int(SUPPORT) + 10][:, 0] == 230  # red road lines cross this row twice
    assert 2 <= np.count_nonzero(np.diff(line_px.astype(int)) == 1) <= 3


def test_config_loads_from_yaml_and_bad_values_name_the_key() -> None:
    cfg = yaml_load_typed(schema=RoadConfig, defaults=RoadConfig(),
                          data="geometry: {horizon_row: 130.0}\nheading: {vp_angle_mode: paper}")
    assert cfg.geometry.support_row == 150.0 and cfg.heading.vp_angle_mode == "paper"
    assert cfg.full.timing.busy_policy == "skip" and cfg.full.timing.latency.mean == 0.040
    cfg.canny.aperture = 4
    with pytest.raises(ValueError, match="road.canny.aperture = 4"):
        validate_road_config(cfg)
